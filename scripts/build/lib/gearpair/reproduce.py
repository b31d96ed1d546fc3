"""The main job: both sweeps of the paper, the spot points with their evidence runs, the figures
and REPRODUCTION.md, all in one results directory.

Everything written here is measured; report.py turns it into the claims table."""

from __future__ import annotations

import json
import math
import os
import platform
import time

import numpy as np

from . import figures
from .driver import LOADS
from .point import analyse_point, spectral_peaks
from .sweep import (DEFAULT_KEEP, DEFAULT_TRANSIENT, DEFAULT_TRANSIENT_CONT, _execute, sweep,
                    truncate_points)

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


def write_json(path, data):
    tmp = path + ".part"
    with open(tmp, "w") as f:
        json.dump(data, f, separators=(",", ":"), allow_nan=True)
    os.replace(tmp, path)


def _task(params, x0=0.0, v0=0.0, transient=DEFAULT_TRANSIENT, keep=DEFAULT_KEEP, tag=""):
    return {"params": params, "x0": x0, "v0": v0, "transient": transient, "keep": keep,
            "tag": tag}


def spot_tasks(load: str, xi: float, transient: int) -> list[dict]:
    base = dict(LOADS[load], xi=xi)
    t = [_task(base, transient=transient, tag="default")]
    t += [_task(base, x0, v0, transient, tag="ic") for x0, v0 in SPOT_ICS]
    t += [_task(dict(base, phi=phi), transient=transient, tag="phase") for phi in PHASES]
    t += [_task(base, transient=LONG_TRANSIENT, tag="long")]
    t += [_task(base, transient=tr, tag="short") for tr in SHORT_TRANSIENTS]
    t += [_task(dict(base, stepsPerPeriod=FINE_STEPS), transient=transient, tag="fine")]
    t += [_task(dict(base, locateContacts=False), transient=transient, tag="plain_rk4")]
    t += [_task(dict(base, locateContacts=False, stepsPerPeriod=FINE_STEPS),
                transient=transient, tag="plain_rk4_fine")]
    return t


def _extra_spot_figures(fmu, out, load, params, xi, pt, runs, transient):
    """Four panels of what a short transient shows, and of a coexisting attractor, where these
    differ from the default run (evidence for the report)."""
    made = []
    short = [r for r in runs if r["tag"] == "short" and r["class"] != pt["class"]]
    if short:
        tr = short[0]["transient"]
        q = analyse_point(fmu, dict(params, xi=xi), transient=tr, poincare=256)
        fn = f"point-{load}-xi{xi:g}-transient{tr}.png"
        figures.four_panels(q, os.path.join(out, fn),
                            title=f"{load} load, xi = {xi:g}, IC (0, 0), only {tr} transient "
                                  f"periods (256 kept)")
        made.append({"file": fn, "what": f"short transient {tr}", "class": q["class"]})
    other = [r for r in runs if r["tag"] == "ic" and r["class"] != pt["class"]]
    if other:
        x0, v0 = other[0]["initial_condition"]
        q = analyse_point(fmu, dict(params, xi=xi), x0, v0, transient=transient)
        fn = f"point-{load}-xi{xi:g}-ic{x0:g}_{v0:g}.png"
        figures.four_panels(q, os.path.join(out, fn),
                            title=f"{load} load, xi = {xi:g}, coexisting attractor from IC "
                                  f"({x0:g}, {v0:g}), after {transient} periods")
        made.append({"file": fn, "what": f"initial condition ({x0:g}, {v0:g})",
                     "class": q["class"]})
    return made


def run_tasks(fmu, tasks, workers=None, scheduler=None, progress=True, desc="points"):
    """Heterogeneous single points in parallel; results in task order."""
    n = max(1, (workers or os.cpu_count() or 1) * 4)
    size = math.ceil(len(tasks) / n)
    units = [("tasks", os.path.abspath(fmu), None, None, tasks[i:i + size])
             for i in range(0, len(tasks), size)]
    res = _execute(units, workers, scheduler, progress, desc)
    return [r for chunk in res for r in chunk]


def reproduce(fmu, out="results", n_xi=401, n_xi_extra=201, transient=DEFAULT_TRANSIENT,
              keep=DEFAULT_KEEP, transient_cont=DEFAULT_TRANSIENT_CONT, workers=None,
              scheduler=None, progress=True, loads=("light", "heavy"), extra=True) -> dict:
    """Run everything and write ``out``/; returns the timing summary."""
    os.makedirs(out, exist_ok=True)
    timing = {}
    t_all = time.time()
    xis = np.linspace(0.01, 0.2, n_xi)
    xis_extra = np.linspace(0.01, 0.2, n_xi_extra)
    kw = dict(transient=transient, keep=keep, workers=workers, scheduler=scheduler,
              progress=progress)
    kx = dict(kw, store_points=EXTRA_POINTS)   # the extra sweeps store fewer points
    for load in loads:
        params = dict(LOADS[load])
        t0 = time.time()
        s = sweep(fmu, params, "xi", xis, mode="fixed", **kw)
        s["meta"]["load"] = load
        write_json(os.path.join(out, f"sweep-{load}.json"), s)
        figures.bifurcation(s["records"], os.path.join(out, f"bifurcation-{load}.png"),
                            title=f"{load} load (Fh = {params['Fh']}): fixed initial condition "
                                  f"(0, 0), {transient} transient + {keep} kept periods")
        timing[f"sweep-{load}"] = round(time.time() - t0, 1)
        if extra:
            t0 = time.time()
            c = sweep(fmu, params, "xi", xis, mode="updown", transient_cont=transient_cont,
                      **kx)
            c["meta"]["load"] = load
            write_json(os.path.join(out, f"sweep-{load}-continuation.json"), c)
            up = [r for r in c["records"] if r["mode"] == "up"]
            down = [r for r in c["records"] if r["mode"] == "down"]
            figures.bifurcation_compare(
                {"fixed IC (0,0)": s["records"], "continuation up": up,
                 "continuation down": down},
                os.path.join(out, f"bifurcation-{load}-continuation.png"),
                title=f"{load} load: fixed IC vs continuation (state carried)")
            timing[f"continuation-{load}"] = round(time.time() - t0, 1)

            t0 = time.time()
            m = sweep(fmu, params, "xi", xis_extra, mode="ics", ics=SWEEP_ICS, **kx)
            m["meta"]["load"] = load
            write_json(os.path.join(out, f"sweep-{load}-ics.json"), m)
            figures.bifurcation(m["records"], os.path.join(out, f"bifurcation-{load}-ics.png"),
                                title=f"{load} load: {len(SWEEP_ICS)} initial conditions "
                                      f"(x0, v0 in -1.5, 0, 1.5)")
            timing[f"ics-{load}"] = round(time.time() - t0, 1)

            t0 = time.time()
            tr_s, keep_s = SHORT_SWEEP
            q = sweep(fmu, params, "xi", xis, mode="fixed",
                      **dict(kx, transient=tr_s, keep=keep_s))
            q["meta"]["load"] = load
            write_json(os.path.join(out, f"sweep-{load}-short.json"), q)
            figures.bifurcation(q["records"], os.path.join(out, f"bifurcation-{load}-short.png"),
                                title=f"{load} load: SHORT transient ({tr_s} periods, "
                                      f"{keep_s} kept) — for comparison only")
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
            write_json(os.path.join(out, f"sweep-{load}-phases.json"),
                       {"meta": dict(p["meta"], phases=SWEEP_PHASES, load=load),
                        "records": allp})
            figures.bifurcation_compare(phase_sweeps,
                                        os.path.join(out, f"bifurcation-{load}-phases.png"),
                                        title=f"{load} load: error phase phi")
            timing[f"phases-{load}"] = round(time.time() - t0, 1)

        # spot points: detailed four-panel figure and evidence runs
        t0 = time.time()
        spots = {}
        tasks, owners = [], []
        for xi in SPOTS[load]:
            ts = spot_tasks(load, xi, transient)
            tasks += ts
            owners += [xi] * len(ts)
        results = run_tasks(fmu, tasks, workers, scheduler, progress, desc=f"spots {load}")
        for xi in SPOTS[load]:
            pt = analyse_point(fmu, dict(params, xi=xi), transient=transient)
            pt["spectral_peaks"] = spectral_peaks(pt["spectrum"]["f_over_omega"],
                                                  pt["spectrum"]["amplitude"])
            figures.four_panels(pt, os.path.join(out, f"point-{load}-xi{xi:g}.png"),
                                title=f"{load} load (Fh = {params['Fh']}), xi = {xi:g}, "
                                      f"IC (0, 0), after {transient} periods")
            ev = {"point": {k: pt[k] for k in ("class", "period", "lyapunov", "lyapunov_stderr",
                                               "clusters", "settle_periods", "spectral_peaks",
                                               "residual", "size")}}
            ev["runs"] = [truncate_points(dict(rec, tag=task["tag"]), EXTRA_POINTS)
                          for task, rec, o in
                          zip(tasks, results, owners) if o == xi]
            ev["extra_figures"] = _extra_spot_figures(fmu, out, load, params, xi, pt, ev["runs"],
                                                      transient)
            spots[f"{xi:g}"] = ev
        write_json(os.path.join(out, f"spots-{load}.json"), {"load": load, "spots": spots})
        timing[f"spots-{load}"] = round(time.time() - t0, 1)
    timing["total"] = round(time.time() - t_all, 1)
    info = {"timing_seconds": timing, "n_xi": n_xi, "n_xi_extra": n_xi_extra,
            "transient": transient, "keep": keep, "transient_cont": transient_cont,
            "workers": workers or os.cpu_count(), "scheduler": str(scheduler) if scheduler
            else None, "machine": f"{platform.machine()} {os.cpu_count()} cores",
            "python": platform.python_version(), "fmu": os.path.abspath(fmu),
            "fmu_mtime": os.path.getmtime(fmu), "created": time.strftime("%Y-%m-%d %H:%M:%S"),
            "spot_ics": SPOT_ICS, "sweep_ics": SWEEP_ICS, "phases": PHASES,
            "sweep_phases": SWEEP_PHASES, "long_transient": LONG_TRANSIENT,
            "short_transients": SHORT_TRANSIENTS, "fine_steps": FINE_STEPS,
            "short_sweep": SHORT_SWEEP}
    write_json(os.path.join(out, "run-info.json"), info)
    from .report import write_report

    write_report(out)
    return info
