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
from .sweep import CSV_COLUMNS as SWEEP_CSV
from .sweep import DEFAULT_KEEP, DEFAULT_TRANSIENT, DEFAULT_TRANSIENT_CONT, sweep, truncate_points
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


def run_tasks(fmu: str, tasks: Sequence[Record], workers: int | None = None,
              scheduler: Any = None, progress: bool = True, desc: str = "points",
              points: Sequence[Mapping[str, Any]] = ()) -> list[Record]:
    """Heterogeneous single points in parallel; results in task order, then those of
    :func:`analyse_point` for each of ``points`` (its keyword arguments), in their order.
    Each point is a unit of its own; they are the longest, so they go first."""
    if not tasks and not points:
        return []
    n = max(1, parallel.n_workers(workers) * 4)
    size = max(1, math.ceil(len(tasks) / n))
    units = [parallel.unit(fmu, "gearpair.point:analyse_points", [p]) for p in points]
    units += [parallel.unit(fmu, "gearpair.sweep:tasks_unit", tasks[i:i + size])
              for i in range(0, len(tasks), size)]
    res = parallel.execute(units, workers, scheduler, progress, desc)
    analysed = [chunk[0] for chunk in res[:len(points)]]
    return [r for chunk in res[len(points):] for r in chunk] + analysed


class _Writer:
    """Runs the figure and JSON writers one after another on a background thread, so the main
    thread goes on to the next study (and waits on the worker processes) meanwhile. The
    arguments must not change after they are handed over; the studies build new objects."""

    def __init__(self) -> None:
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="gearpair-writer")
        self._pending: list[Future[Any]] = []

    def __call__(self, fn: Callable[..., object], *args: Any, **kwargs: Any) -> None:
        self._pending.append(self._pool.submit(fn, *args, **kwargs))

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
    """The sweeps and spot points of :func:`reproduce`; figures and JSON go to ``write``.
    Returns the seconds per stage."""
    timing: dict[str, float] = {}
    xis = np.linspace(0.01, 0.2, n_xi)
    xis_extra = np.linspace(0.01, 0.2, n_xi_extra)
    kw: dict[str, Any] = dict(transient=transient, keep=keep, workers=workers,
                              scheduler=scheduler, progress=progress, settle=settle)
    kx: dict[str, Any] = dict(kw, store_points=EXTRA_POINTS)   # extra sweeps: fewer points
    for load in loads:
        params = dict(LOADS[load])
        t0 = time.time()
        s = sweep(fmu, params, "xi", xis, mode="fixed", **kw)
        s["meta"]["load"] = load
        write(write_json, os.path.join(out, f"sweep-{load}.json"), s)
        note = (f"Fixed: Fh = {params['Fh']:g}, {FIXED}, phi = 0; each xi from IC (0, 0) at "
                f"t = 0, {transient} transient + {keep} kept periods; {n_xi} xi values.")
        write(figures.bifurcation, s["records"], os.path.join(out, f"bifurcation-{load}.png"),
              title=f"{load} load (Fh = {params['Fh']}): Poincaré x and largest "
                    f"Lyapunov exponent over xi (cf. the paper's Fig. "
                    f"{8 if load == 'heavy' else 3})", note=note)
        lo, hi = ZOOMS[load]
        if any(lo <= r["value"] <= hi for r in s["records"]):
            write(figures.bifurcation, s["records"],
                  os.path.join(out, f"bifurcation-{load}-zoom.png"),
                  title=f"{load} load: zoom on xi in [{lo:g}, {hi:g}] (same run)",
                  note=note, xlim=(lo, hi))
        timing[f"sweep-{load}"] = round(time.time() - t0, 1)
        if extra:
            t0 = time.time()
            c = sweep(fmu, params, "xi", xis, mode="updown", transient_cont=transient_cont,
                      **kx)
            c["meta"]["load"] = load
            write(write_json, os.path.join(out, f"sweep-{load}-continuation.json"), c)
            up = [r for r in c["records"] if r["mode"] == "up"]
            down = [r for r in c["records"] if r["mode"] == "down"]
            write(figures.bifurcation_compare,
                  {"fixed IC (0,0)": s["records"], "continuation up": up,
                   "continuation down": down},
                  os.path.join(out, f"bifurcation-{load}-continuation.png"),
                  title=f"{load} load: fixed IC vs continuation (state carried)",
                  note=f"Fh = {params['Fh']:g}, {FIXED}, phi = 0. Continuation: xi changed "
                       f"between two steps, state carried, {transient_cont} periods dropped "
                       f"after each step ({transient} at the first), {keep} kept, "
                       f"{EXTRA_POINTS} drawn.")
            timing[f"continuation-{load}"] = round(time.time() - t0, 1)

            t0 = time.time()
            m = sweep(fmu, params, "xi", xis_extra, mode="ics", ics=SWEEP_ICS, **kx)
            m["meta"]["load"] = load
            write(write_json, os.path.join(out, f"sweep-{load}-ics.json"), m)
            write(figures.bifurcation, m["records"],
                  os.path.join(out, f"bifurcation-{load}-ics.png"),
                  title=f"{load} load: {len(SWEEP_ICS)} initial conditions "
                        f"(x0, v0 in -1.5, 0, 1.5)",
                  note=f"Fh = {params['Fh']:g}, {FIXED}, phi = 0; "
                       f"{n_xi_extra} xi values, {transient} transient + {keep} "
                       f"kept periods per run, {EXTRA_POINTS} drawn.")
            timing[f"ics-{load}"] = round(time.time() - t0, 1)

            t0 = time.time()
            tr_s, keep_s = SHORT_SWEEP
            short: dict[str, Any] = dict(kx, transient=tr_s, keep=keep_s)
            q = sweep(fmu, params, "xi", xis, mode="fixed", **short)
            q["meta"]["load"] = load
            write(write_json, os.path.join(out, f"sweep-{load}-short.json"), q)
            write(figures.bifurcation, q["records"],
                  os.path.join(out, f"bifurcation-{load}-short.png"),
                  title=f"{load} load: SHORT transient ({tr_s} periods, "
                        f"{keep_s} kept) — for comparison only",
                  note=f"Fh = {params['Fh']:g}, {FIXED}, phi = 0, IC (0, 0); "
                       "what a too-short transient shows.")
            timing[f"short-{load}"] = round(time.time() - t0, 1)

            t0 = time.time()
            phase_sweeps = {"phi = 0": s["records"]}
            allp = []
            for phi in SWEEP_PHASES:
                p = sweep(fmu, dict(params, phi=phi), "xi", xis_extra, mode="fixed", **kx)
                for r in p["records"]:
                    r["phi"] = phi
                allp += p["records"]
                phase_sweeps[f"phi = {phi:.4g}"] = p["records"]
            write(write_json, os.path.join(out, f"sweep-{load}-phases.json"),
                  output.envelope(dict(p["meta"], phases=SWEEP_PHASES, load=load), allp))
            write(figures.bifurcation_compare, phase_sweeps,
                  os.path.join(out, f"bifurcation-{load}-phases.png"),
                  title=f"{load} load: error phase phi",
                  note=f"Fh = {params['Fh']:g}, {FIXED}, IC (0, 0); "
                       f"{transient} transient + {keep} kept periods.")
            timing[f"phases-{load}"] = round(time.time() - t0, 1)

        # spot points: detailed four-panel figure and evidence runs
        t0 = time.time()
        spots = {}
        tasks, owners = [], []
        for xi in SPOTS[load]:
            ts = spot_tasks(load, xi, transient)
            tasks += ts
            owners += [xi] * len(ts)
        if not settle:
            tasks = [dict(t, settle=False) for t in tasks]
        # The four-panel runs are work units too: with the tasks, then the extra figures' runs.
        defaults = [{"params": dict(params, xi=xi), "transient": transient,
                     "poincare": SPOT_KEEP} for xi in SPOTS[load]]
        work = run_tasks(fmu, tasks, workers, scheduler, progress, desc=f"spots {load}",
                         points=defaults)
        results, points = work[:len(tasks)], work[len(tasks):]
        extras = {}
        for xi, pt in zip(SPOTS[load], points):
            pt["spectral_peaks"] = spectral_peaks(pt["spectrum"]["f_over_omega"],
                                                  pt["spectrum"]["amplitude"])
            fig = {("light", 0.05): 4, ("light", 0.11): 5, ("light", 0.113): 6,
                   ("light", 0.16): 7, ("heavy", 0.01): 9, ("heavy", 0.021): 10,
                   ("heavy", 0.032): 11, ("heavy", 0.16): 12}.get((load, xi))
            write(figures.four_panels, pt, os.path.join(out, f"point-{load}-xi{xi:g}.png"),
                  title=f"{load} load (Fh = {params['Fh']}), xi = {xi:g}, "
                        f"IC (0, 0), after {transient} periods"
                        + (f" (cf. the paper's Fig. {fig})" if fig else ""),
                  note=f"{FIXED}, phi = 0; all four panels and the report's "
                       f"'default' entry from the same {SPOT_KEEP} kept periods.")
            ev: Record = {"point": {k: pt[k] for k in ("class", "period", "curves", "lyapunov",
                                               "lyapunov_stderr", "clusters", "settle_periods",
                                               "spectral_peaks", "residual", "size")}}
            default = {k: v for k, v in pt.items() if k not in ("dense", "spectrum")}
            default.update({"tag": "default", "param": "xi", "value": float(xi), "xi": float(xi),
                            "mode": "fixed"})
            ev["runs"] = [truncate_points(default, EXTRA_POINTS)]
            ev["runs"] += [truncate_points(dict(rec, tag=task["tag"]), EXTRA_POINTS)
                           for task, rec, o in zip(tasks, results, owners) if o == xi]
            extras[xi] = _extra_spot_points(load, params, xi, pt, ev["runs"], transient)
            spots[f"{xi:g}"] = ev
        wanted = [w for xi in SPOTS[load] for w in extras[xi]]
        analysed = iter(run_tasks(fmu, [], workers, scheduler, progress,
                                  desc=f"spot figures {load}",
                                  points=[w["run"] for w in wanted]))
        for xi in SPOTS[load]:
            made = []
            for w in extras[xi]:
                q = next(analysed)
                write(figures.four_panels, q, os.path.join(out, w["file"]), title=w["title"],
                      note=w["note"])
                made.append({"file": w["file"], "what": w["what"], "class": q["class"]})
            spots[f"{xi:g}"]["extra_figures"] = made
        meta = output.study_meta("reproduce: spot points", fmu, params, load=load,
                                 xi=SPOTS[load], transient=transient, spot_keep=SPOT_KEEP,
                                 spot_ics=SPOT_ICS, phases=PHASES)
        write(write_json, os.path.join(out, f"spots-{load}.json"),
              output.envelope(meta, [dict(spots[f"{xi:g}"], xi=float(xi))
                                     for xi in SPOTS[load]]))
        timing[f"spots-{load}"] = round(time.time() - t0, 1)
    return timing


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

    write_report(out)
    return info
