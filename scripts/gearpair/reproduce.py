"""The main job: both sweeps of the paper, the spot points with their evidence runs, the figures
and REPRODUCTION.md, all in one results directory.

Everything written here is measured; report.py turns it into the claims table."""

from __future__ import annotations

import math
import os
import platform
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

import numpy as np

from . import figures, output, parallel
from .driver import LOADS
from .output import Record, Result
from .point import spectral_peaks
from .report import ZOOMS
from .stages import Stage, run_stages
from .sweep import CSV_COLUMNS as SWEEP_CSV
from .sweep import (
    DEFAULT_KEEP,
    DEFAULT_TRANSIENT,
    DEFAULT_TRANSIENT_CONT,
    Branch,
    branch_units,
    sweep_result,
    sweep_units,
    truncate_points,
    unit_records,
)
from .sweep import csv_rows as sweep_csv_rows

SPOTS = {"light": [0.05, 0.11, 0.113, 0.16], "heavy": [0.01, 0.021, 0.032, 0.16]}
SPOT_ICS = [(float(x), float(v)) for x in np.linspace(-2, 2, 5) for v in np.linspace(-2, 2, 5)]
SWEEP_ICS = [(float(x), float(v)) for x in (-1.5, 0.0, 1.5) for v in (-1.5, 0.0, 1.5)]
PHASES = [k * math.pi / 4 for k in range(8)]
SWEEP_PHASES = [math.pi / 2, math.pi, 3 * math.pi / 2]
LONG_TRANSIENT = 10000
SHORT_TRANSIENTS = [100, 300]
FINE_STEPS = 800
EXTRA_POINTS = 64             # Poincaré points stored per record of the extra sweeps
SHORT_SWEEP = (100, 128)      # (transient, keep) of the short-transient sweeps
SPOT_KEEP = 1024              # kept periods of a spot point's default run (figure and table)
FIXED = "Fm = 0.1, eps = 0.1, b = 0.5, omega = 1"


def write_json(path: str, data: Result) -> None:
    """The JSON file (an envelope), and for a sweep a CSV next to it (one row per record)."""
    output.write_json(path, data)
    if os.path.basename(path).startswith("sweep-"):
        output.write_csv(path[:-5] + ".csv", sweep_csv_rows(data), SWEEP_CSV)


def _task(params: Mapping[str, Any], x0: float = 0.0, v0: float = 0.0,
          transient: int = DEFAULT_TRANSIENT, keep: int = DEFAULT_KEEP, tag: str = "",
          settle: bool = True) -> Record:
    return {"params": params, "x0": x0, "v0": v0, "transient": transient, "keep": keep,
            "tag": tag, "settle": settle}


def spot_tasks(load: str, xi: float, transient: int) -> list[Record]:
    base = dict(LOADS[load], xi=xi)
    # the "default" run is the four-panel figure's run (analyse_point), not a task
    t = [_task(base, x0, v0, transient, tag="ic") for x0, v0 in SPOT_ICS]
    t += [_task(dict(base, phi=phi), transient=transient, tag="phase") for phi in PHASES]
    # the long- and short-transient evidence runs all of it (stopping when settled would defeat
    # its point: the report names each by its length)
    t += [_task(base, transient=LONG_TRANSIENT, tag="long", settle=False)]
    t += [_task(base, transient=tr, tag="short", settle=False) for tr in SHORT_TRANSIENTS]
    t += [_task(dict(base, stepsPerPeriod=FINE_STEPS), transient=transient, tag="fine")]
    t += [_task(dict(base, locateContacts=False), transient=transient, tag="plain_rk4")]
    t += [_task(dict(base, locateContacts=False, stepsPerPeriod=FINE_STEPS),
                transient=transient, tag="plain_rk4_fine")]
    return t


def _extra_spot_points(load: str, params: Mapping[str, Any], xi: float, pt: Record,
                       runs: Sequence[Record], transient: int) -> list[Record]:
    """The four-panel figures of what a short transient shows, and of a coexisting attractor,
    where these differ from the default run (evidence for the report): for each, its
    :func:`analyse_point` arguments (``run``) and its file, title and note."""
    wanted: list[Record] = []
    short = [r for r in runs if r["tag"] == "short" and r["class"] != pt["class"]]
    if short:
        tr = short[0]["transient"]
        wanted.append({
            "run": {"params": dict(params, xi=xi), "transient": tr, "poincare": DEFAULT_KEEP},
            "file": f"point-{load}-xi{xi:g}-transient{tr}.png",
            "what": f"short transient {tr}",
            "title": f"{load} load, xi = {xi:g}, IC (0, 0), only {tr} transient "
                     f"periods ({DEFAULT_KEEP} kept)",
            "note": f"Fh = {params['Fh']:g}, {FIXED}, phi = 0. The same run as the "
                    f"table's 'short transient {tr}' entry."})
    other = [r for r in runs if r["tag"] == "ic" and r["class"] != pt["class"]]
    if other:
        x0, v0 = other[0]["initial_condition"]
        wanted.append({
            "run": {"params": dict(params, xi=xi), "x0": x0, "v0": v0, "transient": transient,
                    "poincare": DEFAULT_KEEP},
            "file": f"point-{load}-xi{xi:g}-ic{x0:g}_{v0:g}.png",
            "what": f"initial condition ({x0:g}, {v0:g})",
            "title": f"{load} load, xi = {xi:g}, coexisting attractor from IC "
                     f"({x0:g}, {v0:g}), after {transient} periods",
            "note": f"Fh = {params['Fh']:g}, {FIXED}, phi = 0; {DEFAULT_KEEP} kept "
                    "periods. The same run as the table's entry for this initial "
                    "condition."})
    return wanted


def task_units(fmu: str, tasks: Sequence[Record], n_chunks: int) -> list[parallel.Unit]:
    """Heterogeneous single points (``sweep.tasks_unit``) in at most ``n_chunks`` units."""
    return [parallel.unit(fmu, "gearpair.sweep:tasks_unit", chunk)
            for chunk in parallel.chunks(list(tasks), n_chunks)] if tasks else []


#: the dense outputs of the spot points' four-panel runs: what the figure and the spectrum use
#: (the records keep no dense samples)
SPOT_CHANNELS = ("x", "v")


def point_units(fmu: str, points: Sequence[Mapping[str, Any]]) -> list[parallel.Unit]:
    """The units of :func:`~gearpair.point.analyse_point` runs (their keyword arguments but
    fmu), sampling :data:`SPOT_CHANNELS`: one per point on a single FMU, all in one on the
    ensemble FMU (as lanes of one start whose FMU records every sample)."""
    items = [dict(p, channels=SPOT_CHANNELS) for p in points]
    if not items:
        return []
    groups = [items] if parallel.has_ensemble(fmu) else [[item] for item in items]
    return [parallel.unit(fmu, "gearpair.point:analyse_points", g) for g in groups]


#: the estimated transient used by a run stopped when settled, as a share of its maximum (the
#: paper sweeps use about a quarter to a half: docs/PERFORMANCE.md); only orders the work
SETTLED_SHARE = 0.4


def unit_cost(u: parallel.Unit) -> float:
    """A unit's estimated work in mesh periods of 200 sub-steps (dense samples counted as half a
    period each: one FMU call), to send the longest first."""
    kw = u.kwargs

    def periods(transient: int, keep: int, settle: bool) -> float:
        return transient * (SETTLED_SHARE if settle else 1.0) + keep

    name = u.target.rpartition(":")[2]
    if name == "points_unit":
        return len(u.items) * periods(kw["transient"], kw["keep"], kw["settle"])
    if name == "tasks_unit":
        return sum(periods(t["transient"], t["keep"], t.get("settle", True))
                   * int(t["params"].get("stepsPerPeriod", 200)) / 200 for t in u.items)
    if name == "branches_unit":
        return sum(kw["transient"] + len(b.values) * (kw["transient_cont"] + kw["keep"])
                   for b in u.items)
    if name == "analyse_points":
        return sum(p["transient"] + p["poincare"] * (1 + p.get("samples_per_period", 64) / 2)
                   for p in u.items)
    return float(len(u))


def _with_reused(records: list[Record], values: Sequence[float], mode: str,
                 ics: Sequence[Sequence[float]], skip: Mapping[tuple[float, float, float], float],
                 known: Sequence[Record]) -> list[Record]:
    """The records of every point of a sweep in its order (``sweep.sweep_units``' items):
    ``records`` of the points it ran, and for the ``skip`` ped ones a copy of the record of
    the same value in ``known`` (a fixed-mode sweep from the same initial condition), marked
    ``mode``."""
    by_value = {float(r["value"]): r for r in known}
    ran = iter(records)
    out: list[Record] = []
    use = ics[:1] if mode == "fixed" else ics
    for v in values:
        for x0, v0 in use:
            item = (float(v), float(x0), float(v0))
            if item in skip:
                rec = dict(by_value[item[0]], mode=mode)
                if rec["initial_condition"] != [item[1], item[2]]:
                    raise ValueError(f"the record reused for xi = {v} starts from "
                                     f"{rec['initial_condition']}, not {item[1:]}")
                out.append(rec)
            else:
                out.append(next(ran))
    if next(ran, None) is not None:
        raise ValueError("more records than points")
    return out


class _Writer:
    """Runs the figure and JSON writers one after another on a background thread, so the main
    thread goes on to the next study (and waits on the worker processes) meanwhile. The
    arguments must not change after they are handed over; the studies build new objects."""

    def __init__(self) -> None:
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="gearpair-writer")
        self._pending: list[Future[Any]] = []
        #: file name -> the envelope each :meth:`json` call wrote, as the report reads it
        self.written: dict[str, Result] = {}

    def __call__(self, fn: Callable[..., object], *args: Any, **kwargs: Any) -> None:
        self._pending.append(self._pool.submit(fn, *args, **kwargs))

    def json(self, path: str, data: Result) -> None:
        """:func:`write_json`, keeping for the report what it reads of the file (``report.Data``):
        reading the 32 MB back, Poincaré points and all, was the report's longest part."""
        def job() -> None:
            write_json(path, data)
            self.written[os.path.basename(path)] = output.plain(data, without=("poincare",))

        self(job)

    def __enter__(self) -> _Writer:
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            for job in self._pending:
                job.result()
        finally:
            self._pool.shutdown(wait=True)


def _studies(write: _Writer, fmu: str, out: str, n_xi: int, n_xi_extra: int, transient: int,
             keep: int, transient_cont: int, workers: int | None, scheduler: Any,
             progress: bool, loads: Sequence[str], extra: bool, settle: bool
             ) -> dict[str, float]:
    """The sweeps and spot points of :func:`reproduce`, all executed together
    (:func:`gearpair.stages.run_stages`); figures and JSON go to ``write`` as each study is
    done. Returns the seconds after which each study was done."""
    xis = [float(x) for x in np.linspace(0.01, 0.2, n_xi)]
    xis_extra = [float(x) for x in np.linspace(0.01, 0.2, n_xi_extra)]
    n_chunks = parallel.n_workers(workers) * 8
    plan = _Plan(write, fmu, out, transient, keep, transient_cont, settle, n_chunks, workers,
                 scheduler)
    # the longest units first (the continuation branches, the spot points' dense runs), the
    # many short ones last
    if extra:
        plan.continuation(loads, xis)
    for load in loads:
        plan.spot_points(load)
    for load in loads:
        plan.paper_sweep(load, xis)
    if extra:
        for load in loads:
            plan.ics_sweep(load, xis_extra)
        for load in loads:
            plan.phase_sweeps(load, xis_extra)
        for load in loads:
            plan.short_sweep(load, xis)
    _, timing = run_stages(plan.stages, workers, scheduler, progress)
    return timing


class _Plan:
    """The stages of the reproduction (:class:`gearpair.stages.Stage`), each with what it
    writes when it is done."""

    def __init__(self, write: _Writer, fmu: str, out: str, transient: int, keep: int,
                 transient_cont: int, settle: bool, n_chunks: int, workers: int | None,
                 scheduler: Any) -> None:
        self.write, self.fmu, self.out = write, fmu, out
        self.workers, self.scheduler = workers, scheduler
        self.transient, self.keep, self.transient_cont = transient, keep, transient_cont
        self.settle, self.n_chunks = settle, n_chunks
        self.stages: list[Stage] = []
        #: the evidence of every spot point by load (filled when its stage is done)
        self.spot_evidence: dict[str, dict[str, Record]] = {}
        #: the xi values of each load's paper sweep (from IC (0, 0))
        self.paper_values: dict[str, set[float]] = {}

    def add(self, name: str, units: list[parallel.Unit],
            finish: Callable[[list[list[Any]], Mapping[str, Any]], Any],
            needs: tuple[str, ...] = (),
            follow: Callable[[Any, Mapping[str, Any]], list[Stage]] | None = None) -> None:
        self.stages.append(Stage(name, units, finish, needs, [unit_cost(u) for u in units],
                                 follow))

    def sweep_stage(self, name: str, params: Mapping[str, Any], values: Sequence[float],
                    then: Callable[[Result, Mapping[str, Any]], Any], mode: str = "fixed",
                    ics: Sequence[Sequence[float]] = ((0.0, 0.0),),
                    transient: int | None = None, keep: int | None = None,
                    store_points: int | None = None, needs: tuple[str, ...] = (),
                    reuse: tuple[str, tuple[float, float], Sequence[float]] | None = None
                    ) -> None:
        """A sweep (``sweep.sweep``'s units and result); ``then(result, done)`` writes it and
        returns the stage's value. ``reuse`` = (stage, (x0, v0), values): the points from
        (x0, v0) at these values are not run; their records are those of the (fixed mode)
        sweep of that stage, which must run them with the same parameters, transient, kept
        periods and settling, marked with this sweep's mode."""
        tr = self.transient if transient is None else transient
        kp = self.keep if keep is None else keep
        skip: dict[tuple[float, float, float], float] = {}
        if reuse is not None:
            needs = needs + (reuse[0],)
            skip = {(float(v), *reuse[1]): float(v) for v in reuse[2]}
        units = sweep_units(self.fmu, params, "xi", values, mode, ics, tr, kp,
                            self.transient_cont, self.settle, self.n_chunks, skip=skip,
                            store_points=store_points)
        start = time.time()

        def finish(results: list[list[Any]], done: Mapping[str, Any]) -> Any:
            records = unit_records(units, results)
            if reuse is not None:
                records = _with_reused(records, values, mode, ics, skip,
                                       done[reuse[0]]["records"])
            result = sweep_result(records, self.fmu, params, "xi", mode,
                                  ics, tr, kp, self.transient_cont, self.settle, len(values),
                                  time.time() - start, self.workers, self.scheduler,
                                  store_points)
            return then(result, done)

        self.add(name, units, finish, needs)

    def paper_sweep(self, load: str, xis: Sequence[float]) -> None:
        params = dict(LOADS[load])
        self.paper_values[load] = {float(v) for v in xis}
        note = (f"Fixed: Fh = {params['Fh']:g}, {FIXED}, phi = 0; each xi from IC (0, 0) at "
                f"t = 0, {self.transient} transient + {self.keep} kept periods; {len(xis)} xi "
                "values.")

        def then(s: Result, done: Mapping[str, Any]) -> Result:
            s["meta"]["load"] = load
            self.write.json(os.path.join(self.out, f"sweep-{load}.json"), s)
            self.write(figures.bifurcation, s["records"],
                       os.path.join(self.out, f"bifurcation-{load}.png"),
                       title=f"{load} load (Fh = {params['Fh']}): Poincaré x and largest "
                             f"Lyapunov exponent over xi (cf. the paper's Fig. "
                             f"{8 if load == 'heavy' else 3})", note=note)
            lo, hi = ZOOMS[load]
            if any(lo <= r["value"] <= hi for r in s["records"]):
                self.write(figures.bifurcation, s["records"],
                           os.path.join(self.out, f"bifurcation-{load}-zoom.png"),
                           title=f"{load} load: zoom on xi in [{lo:g}, {hi:g}] (same run)",
                           note=note, xlim=(lo, hi))
            return s

        self.sweep_stage(f"sweep-{load}", params, xis, then)

    def ics_sweep(self, load: str, xis_extra: Sequence[float]) -> None:
        """The sweep from several initial conditions. Its points from IC (0, 0) at the xi
        values of the paper sweep (every one of them: its xi are every other of the paper's, the
        same floats) are points of the paper sweep, run the same way: their records are taken
        from there (marked mode "ics") rather than run again."""
        params = dict(LOADS[load])
        out, write = self.out, self.write
        paper = f"sweep-{load}"
        shared = [float(v) for v in xis_extra if float(v) in self.paper_values.get(load, ())]

        def ics(m: Result, done: Mapping[str, Any]) -> None:
            m["meta"]["load"] = load
            write.json(os.path.join(out, f"sweep-{load}-ics.json"), m)
            write(figures.bifurcation, m["records"],
                  os.path.join(out, f"bifurcation-{load}-ics.png"),
                  title=f"{load} load: {len(SWEEP_ICS)} initial conditions "
                        f"(x0, v0 in -1.5, 0, 1.5)",
                  note=f"Fh = {params['Fh']:g}, {FIXED}, phi = 0; {len(xis_extra)} xi "
                       f"values, {self.transient} transient + {self.keep} kept periods per "
                       f"run, {EXTRA_POINTS} drawn.")

        self.sweep_stage(f"ics-{load}", params, xis_extra, ics, mode="ics", ics=SWEEP_ICS,
                         store_points=EXTRA_POINTS, reuse=(paper, (0.0, 0.0), shared))

    def short_sweep(self, load: str, xis: Sequence[float]) -> None:
        """The sweep with a too-short transient, for comparison."""
        params = dict(LOADS[load])
        out, write = self.out, self.write
        tr_s, keep_s = SHORT_SWEEP

        def short(q: Result, done: Mapping[str, Any]) -> None:
            q["meta"]["load"] = load
            write.json(os.path.join(out, f"sweep-{load}-short.json"), q)
            write(figures.bifurcation, q["records"],
                  os.path.join(out, f"bifurcation-{load}-short.png"),
                  title=f"{load} load: SHORT transient ({tr_s} periods, {keep_s} kept) — for "
                        "comparison only",
                  note=f"Fh = {params['Fh']:g}, {FIXED}, phi = 0, IC (0, 0); what a too-short "
                       "transient shows.")

        self.sweep_stage(f"short-{load}", params, xis, short, transient=tr_s, keep=keep_s,
                         store_points=EXTRA_POINTS)

    def phase_sweeps(self, load: str, xis_extra: Sequence[float]) -> None:
        """The sweeps at other error phases phi, drawn with the paper sweep."""
        params = dict(LOADS[load])
        out, write = self.out, self.write
        for phi in SWEEP_PHASES:
            self.sweep_stage(f"phase-{load}-{phi:.4g}", dict(params, phi=phi), xis_extra,
                             lambda p, done: p, store_points=EXTRA_POINTS)

        def phases(results: list[list[Any]], done: Mapping[str, Any]) -> None:
            phase_sweeps = {"phi = 0": done[f"sweep-{load}"]["records"]}
            allp: list[Record] = []
            p: Result = {}
            for phi in SWEEP_PHASES:
                p = done[f"phase-{load}-{phi:.4g}"]
                for r in p["records"]:
                    r["phi"] = phi
                allp += p["records"]
                phase_sweeps[f"phi = {phi:.4g}"] = p["records"]
            write.json(os.path.join(out, f"sweep-{load}-phases.json"),
                       output.envelope(dict(p["meta"], phases=SWEEP_PHASES, load=load), allp))
            write(figures.bifurcation_compare, phase_sweeps,
                  os.path.join(out, f"bifurcation-{load}-phases.png"),
                  title=f"{load} load: error phase phi",
                  note=f"Fh = {params['Fh']:g}, {FIXED}, IC (0, 0); {self.transient} transient"
                       f" + {self.keep} kept periods.")

        self.add(f"phases-{load}", [], phases,
                 needs=(f"sweep-{load}",) + tuple(f"phase-{load}-{phi:.4g}"
                                                 for phi in SWEEP_PHASES))

    def continuation(self, loads: Sequence[str], xis: Sequence[float]) -> None:
        """Continuation up and down for every load: on the ensemble all branches are lanes of
        one unit, on a single FMU one unit each."""
        srt = sorted(xis)
        branches = [Branch(dict(LOADS[load]), srt if d == "up" else srt[::-1], 0.0, 0.0, d)
                    for load in loads for d in ("up", "down")]
        per_unit = len(branches) if parallel.has_ensemble(self.fmu) else 1
        units = branch_units(self.fmu, branches, "xi", self.transient, self.keep,
                             self.transient_cont, per_unit, EXTRA_POINTS)
        start = time.time()

        def finish(results: list[list[Any]], done: Mapping[str, Any]) -> None:
            per_branch = [branch for res in results for branch in res]
            for k, load in enumerate(loads):
                params = dict(LOADS[load])
                up, down = per_branch[2 * k], per_branch[2 * k + 1]
                c = sweep_result(up + down, self.fmu, params, "xi", "updown", ((0.0, 0.0),),
                                 self.transient, self.keep, self.transient_cont, self.settle,
                                 len(xis), time.time() - start, self.workers, self.scheduler,
                                 EXTRA_POINTS)
                c["meta"]["load"] = load
                self.write.json(os.path.join(self.out, f"sweep-{load}-continuation.json"), c)
                self.write(figures.bifurcation_compare,
                           {"fixed IC (0,0)": done[f"sweep-{load}"]["records"],
                            "continuation up": up, "continuation down": down},
                           os.path.join(self.out, f"bifurcation-{load}-continuation.png"),
                           title=f"{load} load: fixed IC vs continuation (state carried)",
                           note=f"Fh = {params['Fh']:g}, {FIXED}, phi = 0. Continuation: xi "
                                f"changed between two steps, state carried, "
                                f"{self.transient_cont} periods dropped after each step "
                                f"({self.transient} at the first), {self.keep} kept, "
                                f"{EXTRA_POINTS} drawn.")

        self.add("continuation", units, finish,
                 needs=tuple(f"sweep-{load}" for load in loads))

    def spot_points(self, load: str) -> None:
        """The spot points of one load: their four-panel runs and evidence runs. The stage's
        value: the extra four-panel runs wanted per spot xi (``_extra_spot_points``)."""
        params = dict(LOADS[load])
        tasks, owners = [], []
        for xi in SPOTS[load]:
            ts = spot_tasks(load, xi, self.transient)
            tasks += ts
            owners += [xi] * len(ts)
        if not self.settle:
            tasks = [dict(t, settle=False) for t in tasks]
        defaults = [{"params": dict(params, xi=xi), "transient": self.transient,
                     "poincare": SPOT_KEEP} for xi in SPOTS[load]]
        panels = point_units(self.fmu, defaults)
        units = panels + task_units(self.fmu, tasks, self.n_chunks // 2)

        def finish(res: list[list[Any]], done: Mapping[str, Any]) -> dict[float, list[Record]]:
            points = [r for unit in res[:len(panels)] for r in unit]
            results = [r for chunk in res[len(panels):] for r in chunk]
            spots: dict[str, Record] = {}
            extras: dict[float, list[Record]] = {}
            for xi, pt in zip(SPOTS[load], points):
                pt["spectral_peaks"] = spectral_peaks(pt["spectrum"]["f_over_omega"],
                                                      pt["spectrum"]["amplitude"])
                fig = {("light", 0.05): 4, ("light", 0.11): 5, ("light", 0.113): 6,
                       ("light", 0.16): 7, ("heavy", 0.01): 9, ("heavy", 0.021): 10,
                       ("heavy", 0.032): 11, ("heavy", 0.16): 12}.get((load, xi))
                self.write(figures.four_panels, pt,
                           os.path.join(self.out, f"point-{load}-xi{xi:g}.png"),
                           title=f"{load} load (Fh = {params['Fh']}), xi = {xi:g}, IC (0, 0), "
                                 f"after {self.transient} periods"
                                 + (f" (cf. the paper's Fig. {fig})" if fig else ""),
                           note=f"{FIXED}, phi = 0; all four panels and the report's "
                                f"'default' entry from the same {SPOT_KEEP} kept periods.")
                ev: Record = {"point": {k: pt[k] for k in (
                    "class", "period", "curves", "lyapunov", "lyapunov_stderr", "clusters",
                    "settle_periods", "spectral_peaks", "residual", "size")}}
                default = {k: v for k, v in pt.items() if k not in ("dense", "spectrum")}
                default.update({"tag": "default", "param": "xi", "value": float(xi),
                                "xi": float(xi), "mode": "fixed"})
                ev["runs"] = [truncate_points(default, EXTRA_POINTS)]
                ev["runs"] += [truncate_points(dict(rec, tag=task["tag"]), EXTRA_POINTS)
                               for task, rec, o in zip(tasks, results, owners) if o == xi]
                extras[xi] = _extra_spot_points(load, params, xi, pt, ev["runs"],
                                                self.transient)
                spots[f"{xi:g}"] = ev
            self.spot_evidence[load] = spots
            return extras

        def follow(extras: dict[float, list[Record]], done: Mapping[str, Any]) -> list[Stage]:
            return [self.spot_figures(load, extras)]

        self.add(f"spots-{load}", units, finish, follow=follow)

    def spot_figures(self, load: str, extras: Mapping[float, list[Record]]) -> Stage:
        """The extra four-panel figures of one load's spot points, then their JSON file."""
        wanted = [(xi, w) for xi in SPOTS[load] for w in extras[xi]]
        units = point_units(self.fmu, [w["run"] for _, w in wanted])

        def finish(res: list[list[Any]], done: Mapping[str, Any]) -> None:
            spots = self.spot_evidence[load]
            made: dict[float, list[Record]] = {xi: [] for xi in SPOTS[load]}
            made_points = [r for unit in res for r in unit]
            for (xi, w), q in zip(wanted, made_points):
                self.write(figures.four_panels, q, os.path.join(self.out, w["file"]),
                           title=w["title"], note=w["note"])
                made[xi].append({"file": w["file"], "what": w["what"], "class": q["class"]})
            for xi in SPOTS[load]:
                spots[f"{xi:g}"]["extra_figures"] = made[xi]
            meta = output.study_meta("reproduce: spot points", self.fmu, LOADS[load],
                                     load=load, xi=SPOTS[load], transient=self.transient,
                                     spot_keep=SPOT_KEEP, spot_ics=SPOT_ICS, phases=PHASES)
            self.write.json(os.path.join(self.out, f"spots-{load}.json"),
                            output.envelope(meta, [dict(spots[f"{xi:g}"], xi=float(xi))
                                                   for xi in SPOTS[load]]))

        return Stage(f"spot-figures-{load}", units, finish,
                     costs=[unit_cost(u) for u in units])


def reproduce(fmu: str, out: str = "results", n_xi: int = 401, n_xi_extra: int = 201,
              transient: int = DEFAULT_TRANSIENT, keep: int = DEFAULT_KEEP,
              transient_cont: int = DEFAULT_TRANSIENT_CONT, workers: int | None = None,
              scheduler: Any = None, progress: bool = True,
              loads: Sequence[str] = ("light", "heavy"), extra: bool = True,
              settle: bool = True) -> dict[str, Any]:
    """Run everything and write ``out``/; returns the timing summary. ``settle``: transients
    end early once settled (``sweep.run_settled``)."""
    os.makedirs(out, exist_ok=True)
    t_all = time.time()
    # Figures and JSON files are written by one background thread while the next study runs;
    # leaving the block waits for them (and raises what failed there).
    with _Writer() as write:
        timing = _studies(write, fmu, out, n_xi, n_xi_extra, transient, keep, transient_cont,
                          workers, scheduler, progress, loads, extra, settle)
    timing["total"] = round(time.time() - t_all, 1)
    info = output.study_meta(
        "reproduce", fmu, {}, timing_seconds=timing, n_xi=n_xi, n_xi_extra=n_xi_extra,
        transient=transient, keep=keep, transient_cont=transient_cont, settle=settle,
        workers=workers or os.cpu_count(), scheduler=str(scheduler) if scheduler else None,
        machine=f"{platform.machine()} {os.cpu_count()} cores",
        python=platform.python_version(), fmu_mtime=os.path.getmtime(fmu), spot_ics=SPOT_ICS,
        sweep_ics=SWEEP_ICS, phases=PHASES, sweep_phases=SWEEP_PHASES,
        long_transient=LONG_TRANSIENT, short_transients=SHORT_TRANSIENTS, fine_steps=FINE_STEPS,
        short_sweep=SHORT_SWEEP, spot_keep=SPOT_KEEP)
    write_json(os.path.join(out, "run-info.json"), output.envelope(info, []))
    from .report import write_report

    write_report(out, write.written)
    return info
