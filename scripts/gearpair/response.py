"""Frequency response: the mesh frequency ratio omega swept up and down with continuation.

Per omega point the record holds the dynamic transmission error (DTE) x — peak-to-peak and RMS
over the kept periods —, the mesh force (mean, minimum, maximum, and the dynamic factor
max / Fm, Fm being the static mesh force in these units), the motion class of the Poincaré
points (``classify``), and the impact type from the FMU's ``contact`` output:

- ``no impact``: the teeth stay in contact on one flank (``contact`` never 0);
- ``single-sided``: they separate and re-contact on one flank only (0 and +1, or 0 and -1);
- ``double-sided``: back-flank impacts too (+1 and -1 both occur);
- ``no contact``: free flight over the whole window (0 only).

The statistics come from dense samples, ``samples_per_period`` per period on the FMU's sub-step
grid; a contact episode shorter than one sample interval can be missed (at the default 100
samples per period, T/100).

**Continuation in omega.** ``omega`` is a *fixed* parameter of the FMU (settable only before
initialisation), so every omega point re-initialises the instance: ``fmi2Reset``, set the new
omega, set the start values of x and v to the state carried from the previous omega, start time
0. The carried state is taken at the end of the previous point, a Poincaré section
t = k·T_prev (T_prev = 2π/omega_prev), where the forcing phase is omega_prev·t = 2πk ≡ 0; the
new run starts at t = 0, where the phase omega·t is 0 as well. So the excitation
Fh·omega²·sin(omega·t + phi) and the stiffness 1 + eps·cos(omega·t) continue with the same phase
across the change: only their frequency (and the amplitude Fh·omega²) changes, as in a slowly
swept experiment, and the state is never paired with a forcing phase it did not have. (Restarting
at the carried *time* instead would give a phase omega·k·T_prev ≠ 0 mod 2π.) The tangent vector of
the Lyapunov estimate restarts with each point; ``transient_cont`` periods are dropped after each
step, ``transient`` at the first point.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from . import parallel
from .driver import Driver, InputError, Run
from .output import Record, Result, envelope, study_meta
from .parallel import FMU, Progress, get_driver
from .sweep import analyse, truncate_points, validate

DEFAULT_RANGE = (0.3, 2.0)
DEFAULT_N = 171               # omega step 0.01
DEFAULT_TRANSIENT = 2000      # periods dropped at the first omega of a branch
DEFAULT_TRANSIENT_CONT = 300  # periods dropped after each omega step (state carried)
DEFAULT_KEEP = 128            # periods kept: Poincaré points and dense statistics
DEFAULT_SAMPLES = 100         # dense samples per period (a divisor of stepsPerPeriod)
STORE_POINTS = 64             # Poincaré points stored per record

NO_IMPACT, SINGLE, DOUBLE, NO_CONTACT = "no impact", "single-sided", "double-sided", "no contact"
IMPACT_TYPES = (NO_IMPACT, SINGLE, DOUBLE, NO_CONTACT)

CSV_COLUMNS = ("mode", "omega", "class", "period", "curves", "lyapunov", "lyapunov_stderr",
               "impact", "x_pp", "x_rms", "x_rms_ac", "x_mean", "force_mean", "force_min",
               "force_max", "dynamic_factor", "share_drive", "share_separated", "share_back",
               "x0", "v0")


def impact_type(contact: Iterable[int] | np.ndarray) -> str:
    """Impact type of a sequence of ``contact`` values (+1, 0, -1); see the module docstring."""
    c = set(int(u) for u in np.unique(np.asarray(contact)))
    if 1 in c and -1 in c:
        return DOUBLE
    if 0 in c:
        return SINGLE if (1 in c or -1 in c) else NO_CONTACT
    return NO_IMPACT


def dense_statistics(d: Mapping[str, Any], Fm: float) -> Record:
    """DTE and mesh-force statistics of dense samples (``GearPair.dense`` output)."""
    x = np.asarray(d["x"], float)
    f = np.asarray(d["meshForce"], float)
    c = np.asarray(d["contact"])
    n = max(1, len(c))
    return {"x_pp": float(np.ptp(x)), "x_rms": float(np.sqrt(np.mean(x * x))),
            "x_rms_ac": float(np.std(x)), "x_mean": float(np.mean(x)),
            "x_min": float(x.min()), "x_max": float(x.max()),
            "force_mean": float(np.mean(f)), "force_min": float(f.min()),
            "force_max": float(f.max()),
            "dynamic_factor": float(f.max() / Fm) if Fm else float("nan"),
            "share_drive": float(np.count_nonzero(c == 1) / n),
            "share_separated": float(np.count_nonzero(c == 0) / n),
            "share_back": float(np.count_nonzero(c == -1) / n),
            "impact": impact_type(c)}


def omega_point(gp: Driver, params: Mapping[str, Any], omega: float, x0: float, v0: float,
                transient: int, keep: int, samples: int) -> Record:
    """One omega: start at t = 0 from (x0, v0), drop ``transient`` periods, keep ``keep`` periods
    sampled densely. The instance ends on the Poincaré section t = (transient + keep)·T."""
    p = dict(params, omega=float(omega))
    gp.start(p, x0, v0, t0=0.0)
    tr = gp.periods(transient)
    d = gp.dense(keep, samples)
    kept = d.pop("run")
    run = Run(np.r_[tr.t, kept.t], np.r_[tr.xv.reshape(-1, 2), kept.xv], np.r_[tr.S, kept.S],
              tr.S0, tr.t_start)
    rec = {"omega": float(omega), "param": "omega", "value": float(omega),
           "initial_condition": [float(x0), float(v0)], "start_time": 0.0,
           "transient": int(transient), "keep": int(keep),
           "samples_per_period": int(d["samples_per_period"]),
           "params": {k: v for k, v in gp.params.items()}}
    rec.update(analyse(run, transient, keep))
    rec.update(dense_statistics(d, float(gp.params["Fm"])))
    rec["end_state"] = [float(u) for u in kept.xv[-1]]
    rec["end_time"] = float(kept.t[-1])
    return rec


def run_omega_branch(fmu: FMU, items: Sequence[float], params: Mapping[str, Any],
                     x0: float = 0.0, v0: float = 0.0, transient: int = DEFAULT_TRANSIENT,
                     transient_cont: int = DEFAULT_TRANSIENT_CONT, keep: int = DEFAULT_KEEP,
                     samples: int = DEFAULT_SAMPLES, mode: str = "up",
                     store_points: int | None = STORE_POINTS,
                     progress: Progress | None = None) -> list[Record]:
    """Continuation along the omega values ``items`` in the given order (see the module
    docstring); the state at the end of each point is the initial condition of the next."""
    gp = get_driver(fmu)
    out: list[Record] = []
    state = (float(x0), float(v0))
    for i, om in enumerate(items):
        rec = omega_point(gp, params, om, state[0], state[1],
                          transient if i == 0 else transient_cont, keep, samples)
        rec["mode"] = mode
        rec["initial_condition_note"] = ("initial condition of the branch" if i == 0 else
                                         "state carried from the previous omega at its "
                                         "Poincaré section (forcing phase 0), start time 0")
        state = (float(rec["end_state"][0]), float(rec["end_state"][1]))
        if store_points is not None:
            truncate_points(rec, store_points)
        out.append(rec)
        if progress is not None:
            progress(1)
    return out


def frequency_response(fmu: str, params: Mapping[str, Any],
                       omegas: Iterable[float] | None = None,
                       directions: Sequence[str] = ("up", "down"),
                       ic: Sequence[float] = (0.0, 0.0), transient: int = DEFAULT_TRANSIENT,
                       transient_cont: int = DEFAULT_TRANSIENT_CONT, keep: int = DEFAULT_KEEP,
                       samples_per_period: int = DEFAULT_SAMPLES, workers: int | None = None,
                       scheduler: Any = None, progress: bool = True,
                       store_points: int | None = STORE_POINTS) -> Result:
    """Sweep omega up and/or down with continuation; one branch per direction (they run in
    parallel). Returns {"meta": ..., "records": [...]} with records in branch order."""
    omegas = sorted(float(w) for w in (np.linspace(*DEFAULT_RANGE, DEFAULT_N) if omegas is None
                                       else omegas))
    if not omegas:
        raise InputError("no omega values")
    steps = int(params.get("stepsPerPeriod", 200))
    if steps % samples_per_period:
        raise InputError(f"samples per period {samples_per_period} must divide stepsPerPeriod "
                         f"{steps} (samples stay on the sub-step grid)")
    fmu = os.path.abspath(fmu)
    validate(fmu, params, "omega", omegas, [ic])
    t0 = time.time()
    units = []
    for d in directions:
        if d not in ("up", "down"):
            raise InputError(f"unknown direction {d!r}")
        vals = omegas if d == "up" else omegas[::-1]
        units.append(parallel.unit(fmu, "gearpair.response:run_omega_branch", vals, live=True,
                                   params=dict(params), x0=float(ic[0]), v0=float(ic[1]),
                                   transient=transient, transient_cont=transient_cont,
                                   keep=keep, samples=samples_per_period, mode=d,
                                   store_points=store_points))
    res = parallel.execute(units, workers, scheduler, progress,
                           desc="omega " + "/".join(directions))
    records = [r for branch in res for r in branch]
    meta = study_meta("response", fmu, params, param="omega", directions=list(directions),
                      ic=[float(ic[0]), float(ic[1])], transient=transient,
                      transient_cont=transient_cont, keep=keep,
                      samples_per_period=samples_per_period, n_values=len(omegas),
                      range=[omegas[0], omegas[-1]], seconds=round(time.time() - t0, 2),
                      scheduler=str(scheduler) if scheduler is not None else None,
                      workers=workers or os.cpu_count())
    return envelope(meta, records)


def csv_rows(result: Result) -> list[Record]:
    """The CSV rows (:data:`CSV_COLUMNS`): the records, with the initial condition as x0, v0."""
    return [dict(r, x0=r["initial_condition"][0], v0=r["initial_condition"][1])
            for r in result["records"]]


def hysteresis(records: Sequence[Record]) -> list[Record]:
    """Omega values where the up and down branches end on different motions: a different class,
    impact type, or a DTE peak-to-peak differing by more than 5 %."""
    up = {round(r["omega"], 10): r for r in records if r["mode"] == "up"}
    down = {round(r["omega"], 10): r for r in records if r["mode"] == "down"}
    out: list[Record] = []
    for w in sorted(set(up) & set(down)):
        a, b = up[w], down[w]
        rel = abs(a["x_pp"] - b["x_pp"]) / max(a["x_pp"], b["x_pp"], 1e-12)
        if a["class"] != b["class"] or a["impact"] != b["impact"] or rel > 0.05:
            out.append({"omega": w, "up": a["class"], "down": b["class"],
                        "up_impact": a["impact"], "down_impact": b["impact"],
                        "up_x_pp": a["x_pp"], "down_x_pp": b["x_pp"]})
    return out


def jumps(records: Sequence[Record], mode: str, rel: float = 0.2) -> list[Record]:
    """Consecutive omega values on one branch whose DTE peak-to-peak changes by more than
    ``rel`` (relative to the larger): the jumps of the response curve."""
    br = [r for r in records if r["mode"] == mode]
    out: list[Record] = []
    for a, b in zip(br, br[1:]):
        big = max(a["x_pp"], b["x_pp"], 1e-12)
        if abs(a["x_pp"] - b["x_pp"]) / big > rel:
            out.append({"from": a["omega"], "to": b["omega"], "x_pp": [a["x_pp"], b["x_pp"]],
                        "class": [a["class"], b["class"]]})
    return out


def summary(records: Sequence[Record]) -> dict[str, Any]:
    """Jumps per branch and the hysteresis intervals, for the CLI and the docs."""
    h = hysteresis(records)
    return {"jumps_up": jumps(records, "up"), "jumps_down": jumps(records, "down"),
            "hysteresis_omegas": [x["omega"] for x in h], "hysteresis": h,
            "max_x_pp": max((r["x_pp"] for r in records), default=math.nan)}
