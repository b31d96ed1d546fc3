"""Several studies in one execution: the work units of all of them go to the workers together,
and each study is finished (its result assembled, its files handed to a writer) as soon as its
own units are done, while the others still run.

A :class:`Stage` is one study's units and what to do with their results (``finish``), after the
stages it ``needs`` (e.g. a figure that compares two sweeps), and the stages that follow from
its value (work that depends on its results). :func:`run_stages` sends the units of all stages
to one :func:`gearpair.parallel.execute`, stage by stage in the order given (so that studies are
done one after the other and their figures are drawn while the workers go on; put the stages
with the longest units first and those with many short ones last, so that no worker waits long
at the end), and calls each ``finish`` in this thread. Compared with one ``execute`` per study,
no worker idles at the end of a study while the next one has work.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from . import parallel


@dataclass
class Stage:
    """One study: ``units``, and ``finish(results, done)`` called with their results (in unit
    order) and the values of the finished stages by name, once every stage named in ``needs``
    is finished; its return value is the stage's value. ``follow(value, done)``, if given,
    returns more stages that depend on this one's value (their units go out before the units
    not yet sent)."""
    name: str
    units: list[parallel.Unit]
    finish: Callable[[list[list[Any]], Mapping[str, Any]], Any]
    needs: tuple[str, ...] = ()
    #: estimated cost of each unit (to send a stage's longest units first); None: their sizes
    costs: list[float] | None = None
    follow: Callable[[Any, Mapping[str, Any]], list[Stage]] | None = None
    results: dict[int, list[Any]] = field(default_factory=dict)


def run_stages(stages: Sequence[Stage], workers: int | None = None, scheduler: Any = None,
               progress: bool = True, desc: str = "reproduce") -> tuple[dict[str, Any],
                                                                        dict[str, float]]:
    """Execute every stage's units together, stage by stage in the given order (each stage's
    longest units first); returns the stages' values by name and the seconds after which each
    stage was finished."""
    stages = list(stages)
    values: dict[str, Any] = {}
    finished_at: dict[str, float] = {}
    #: (stage, index of the unit in it) of every unit sent out, by its index in execute
    where: list[tuple[Stage, int]] = []
    start = time.time()

    def units_of(new: Sequence[Stage]) -> list[parallel.Unit]:
        names = [s.name for s in stages]
        if len(set(names)) != len(names):
            raise ValueError(f"stage names repeat: {names}")
        for s in new:
            missing = set(s.needs) - set(names)
            if missing:
                raise ValueError(f"stage {s.name} needs unknown stages {sorted(missing)}")
        out = []
        for s in new:
            costs = s.costs if s.costs is not None else [float(len(u)) for u in s.units]
            for i in sorted(range(len(s.units)), key=lambda k: -costs[k]):
                where.append((s, i))
                out.append(s.units[i])
        return out

    def finish_ready() -> list[parallel.Unit]:
        """Finish every stage that can be; the units of the stages they are followed by."""
        added: list[parallel.Unit] = []
        progressed = True
        while progressed:
            progressed = False
            for s in list(stages):
                if s.name in values or len(s.results) < len(s.units):
                    continue
                if all(n in values for n in s.needs):
                    values[s.name] = s.finish([s.results[i] for i in range(len(s.units))],
                                              values)
                    finished_at[s.name] = round(time.time() - start, 1)
                    progressed = True
                    if s.follow is not None:
                        new = s.follow(values[s.name], values)
                        stages.extend(new)
                        added += units_of(new)
        return added

    def done(k: int, result: list[Any]) -> list[parallel.Unit]:
        stage, i = where[k]
        stage.results[i] = result
        return finish_ready()

    units = units_of(stages)
    units += finish_ready()             # stages without units
    if units:
        parallel.execute(units, workers, scheduler, progress, desc, done=done)
    unfinished = [s.name for s in stages if s.name not in values]
    if unfinished:
        raise RuntimeError(f"stages never finished (circular needs?): {unfinished}")
    return values, finished_at
