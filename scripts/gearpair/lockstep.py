"""Lane programs: what one parameter point does, run on a single-point driver or as one lane of
an ensemble among many (the same results bit for bit).

A *lane program* is a generator that yields how many mesh periods it wants next, receives their
Poincaré record (a :class:`~gearpair.driver.Run`) and finally returns its result::

    def settled(transient, keep):
        run = yield transient       # the Poincaré record of the transient periods
        ...
        kept = yield keep
        return run, kept

:func:`drive` runs one program on a :class:`~gearpair.driver.Driver` (one ``periods`` call per
request). :func:`drive_lanes` runs one program per lane of an
:class:`~gearpair.ensemble.EnsembleDriver` in lockstep: each step takes the periods that the
active lane wanting the fewest still wants, every active lane gets its part, a lane whose
program has returned is set inactive (it stops costing work). Because the FMU's Poincaré points
do not depend on how a run is cut into steps, every lane's records are those a single driver
would have given its program.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Generator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import parallel
from .driver import Driver, InputError, Run
from .ensemble import MAX_LANES, EnsembleDriver
from .output import Record
from .parallel import FMU, Progress

#: a lane program: yields periods wanted, is sent their record, returns its result
Program = Generator[int, Run, Any]


def drive(gp: Driver, program: Program) -> Any:
    """Run ``program`` on a single-point driver (started by the caller); returns its result."""
    try:
        wanted = next(program)
        while True:
            wanted = program.send(gp.periods(wanted))
    except StopIteration as done:
        return done.value


class _Lane:
    """Where one lane's program is: the periods it still wants and the parts received."""

    def __init__(self, program: Program | None, empty: Callable[[], Run]) -> None:
        self.program = program
        self.empty = empty          # the record of no periods of this lane, now
        self.wanted = 0
        self.parts: list[Run] = []
        self.done = False
        self.result: Any = None

    def give(self, run: Run | None) -> None:
        """Hand the program its record (None: start it), until it wants periods or returns."""
        if self.program is None:
            self.done = True
            return
        try:
            wanted = next(self.program) if run is None else self.program.send(run)
            while wanted == 0:      # a request of no periods: an empty record, at once
                wanted = self.program.send(self.empty())
        except StopIteration as stop:
            self.done, self.result = True, stop.value
            return
        if wanted < 0:
            raise ValueError(f"a lane program asked for {wanted} periods")
        self.wanted = int(wanted)


def drive_lanes(ens: EnsembleDriver, programs: Sequence[Program | None],
                progress: Callable[[int], Any] | None = None) -> list[Any]:
    """Run one program per lane of ``ens`` (started by the caller with ``len(programs)``
    lanes; None: the lane waits, its result is None) in lockstep from where the lanes are;
    returns their results in lane order. ``progress(1)`` is called for every program that
    returns. At the end every lane is inactive, at the end of its own program (its state waits
    there, e.g. for :meth:`EnsembleDriver.floquet`)."""
    if len(programs) != ens.lanes:
        raise ValueError(f"{len(programs)} programs for {ens.lanes} lanes")
    lanes = [_Lane(p, functools.partial(ens.empty_run, i)) for i, p in enumerate(programs)]
    for lane in lanes:
        lane.give(None)
        if lane.done and lane.program is not None and progress is not None:
            progress(1)
    while True:
        running = [i for i, lane in enumerate(lanes) if not lane.done]
        mask = np.zeros(ens.lanes, bool)
        mask[running] = True
        ens.set_active(mask)
        if not running:
            break
        step = min(lanes[i].wanted for i in running)
        runs = ens.periods(step)
        for i in running:
            lane = lanes[i]
            got = runs[i]
            assert got is not None, "an active lane has a record"
            lane.parts.append(got)
            lane.wanted -= step
            if lane.wanted:
                continue
            record, lane.parts = Run.concat(lane.parts), []
            lane.give(record)
            if lane.done and progress is not None:
                progress(1)
    return [lane.result for lane in lanes]


# ------------------------------------------------------------------------------------------
# points on the ensemble or on a single-point driver
@dataclass(frozen=True)
class Start:
    """How one point starts: all its parameters given (the others take the model's start
    values) and its initial condition."""
    params: Mapping[str, Any]
    x0: float = 0.0
    v0: float = 0.0


#: makes the lane program of start i from its typed parameters (all of them)
MakeProgram = Callable[[int, dict[str, Any]], Program]


def run_programs(fmu: FMU, starts: Sequence[Start], program: MakeProgram,
                 progress: Progress | None = None, floquet: bool = False) -> list[Any]:
    """Run one program per start, in order, at t = 0: on the lanes of the ensemble FMU (starts
    of one grid together, up to ``MAX_LANES`` per instance start) or, for a single GearPair
    FMU, one after the other on its driver. The results are the same either way.

    ``floquet``: the results are records, and a periodic one (``period`` n) gets the Floquet
    exponent of its orbit (:func:`put_floquet`), taken at the end of its program."""
    if not parallel.has_ensemble(fmu):
        gp = parallel.get_driver(fmu)
        out = []
        for i, s in enumerate(starts):
            gp.start(s.params, s.x0, s.v0)
            result = drive(gp, program(i, gp.params))
            if floquet and result.get("period"):
                put_floquet(result, *gp.floquet(int(result["period"])))
            out.append(result)
            if progress is not None:
                progress(1)
        return out
    ens = parallel.get_ensemble(fmu)
    results: list[Any] = [None] * len(starts)
    for lanes in lane_groups(ens, [s.params for s in starts]):
        group = [starts[i] for i in lanes]
        ens.start([s.params for s in group], [s.x0 for s in group], [s.v0 for s in group])
        got = drive_lanes(ens, [program(i, ens.params[k]) for k, i in enumerate(lanes)],
                          progress)
        if floquet:
            floquet_on_lanes(ens, got)
        for i, result in zip(lanes, got):
            results[i] = result
    return results


def lanes_per_start() -> int:
    """The most lanes one instance start takes: ``$GEARPAIR_LANES`` (1 runs the points one at
    a time on the ensemble, as a single FMU would: for comparisons), else ``MAX_LANES``."""
    text = os.environ.get("GEARPAIR_LANES", "")
    try:
        n = int(text) if text else MAX_LANES
    except ValueError:
        raise InputError(f"GEARPAIR_LANES must be a whole number, not {text!r}") from None
    if not 1 <= n <= MAX_LANES:
        raise InputError(f"GEARPAIR_LANES must be between 1 and {MAX_LANES}, not {n}")
    return n


def lane_groups(ens: EnsembleDriver, params: Sequence[Mapping[str, Any]],
                size: int | None = None) -> list[list[int]]:
    """Indices of ``params`` in groups that can be lanes of one start: the same grid (omega,
    stepsPerPeriod), at most ``size`` (default :func:`lanes_per_start`) each, in their
    order."""
    size = size or lanes_per_start()
    by_grid: dict[tuple[Any, ...], list[int]] = {}
    for i, p in enumerate(params):
        by_grid.setdefault(ens.grid_of(p), []).append(i)
    return [ids[k:k + size] for ids in by_grid.values() for k in range(0, len(ids), size)]


def put_floquet(rec: Record, lam: float, log_moduli: np.ndarray) -> Record:
    """A record's exponent replaced by the Floquet exponent ``lam`` of its orbit, the
    finite-window estimate kept as ``lyapunov_window`` (see ``sweep.with_floquet``)."""
    rec["lyapunov_window"] = rec["lyapunov"]
    rec["lyapunov"] = round(lam, 12)
    rec["floquet_log_moduli"] = [round(float(m), 12) for m in log_moduli]
    rec["lyapunov_method"] = "floquet"
    return rec


def floquet_on_lanes(ens: EnsembleDriver, records: Sequence[Record | None]) -> None:
    """:func:`put_floquet` for every periodic record of a lane of ``ens`` (record i of lane i,
    None: none), each lane at the end of its program."""
    wanted = {i: int(r["period"]) for i, r in enumerate(records) if r is not None and
              r.get("period")}
    for lane, (lam, log_moduli) in ens.floquet(wanted).items():
        rec = records[lane]
        assert rec is not None
        put_floquet(rec, lam, log_moduli)
