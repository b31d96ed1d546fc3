#!/usr/bin/env python3
"""The same sweep subset with what a Python user would write instead: scipy ``solve_ivp``.

The scipy version integrates the same equation (eq. 17) and the same tangent (variational)
equation as the FMU, so that one run gives what the package's sweep needs: the Poincaré points at
t = kT and the largest Lyapunov exponent. It is written the careful way for a piecewise-smooth
right-hand side: event location at x = +b and x = -b as *terminal* events, the integration
restarted at each crossing with the smooth right-hand side of the new region (drive-side contact,
separated, back-side contact), so that RK45 / DOP853 keep their order and their error control is
not wasted on the kinks (a single non-terminal ``solve_ivp`` over the whole span with a
piecewise ``f(x)`` was tried and is both slower and less accurate at the same rtol). The Poincaré
points come from ``t_eval`` (the methods' dense output); the tangent vector is renormalised at
each restart and its log growth summed (Benettin), as the FMU does. Both runs are then analysed by
the package's own ``gearpair.sweep.analyse`` (classification, Lyapunov exponent).

rtol (with atol = rtol) is chosen per method on a periodic case, light load xi = 0.16 (period-2):
the loosest rtol of 1e-4, 1e-5, ... for which every kept Poincaré point (x and v, after the same
transient) agrees with the FMU's to within TOL = 1e-6 (absolute; the attractor's size is about 1,
the classifier's return tolerance is 1e-3 of the size, the FMU's own distance to a 1e-12
reference is ~1e-8 on this case).

Timing: the package's ``sweep(workers=1)`` over the subset (median of 7 runs) against the scipy
loop over the same subset (one run: it takes minutes), both in this process, one core; the
speedup printed is scipy time / FMU sweep time.

    .venv/bin/python scripts/bench/scipy_compare.py [--methods RK45,DOP853] [--n-xi 20]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from common import FMU, KEEP, LOAD, PERIODS, SUBSET_XI, TRANSIENT, footer, header, subset_label
from scipy.integrate import solve_ivp

from gearpair.driver import Driver, Run, open_driver
from gearpair.sweep import analyse, sweep

TOL = 1e-6
FMU_REPEATS = 7
CALIBRATION_XI = 0.16
RTOLS = [10.0 ** -k for k in range(4, 13)]
DRIVE, SEPARATED, BACK = 1, 0, -1


# ------------------------------------------------------------------------------------------
# the scipy user's code
def region_of(x: float, v: float, b: float) -> int:
    if x > b or (x == b and v > 0.0):
        return DRIVE
    if x < -b or (x == -b and v < 0.0):
        return BACK
    return SEPARATED


def make_rhs(p: dict, region: int):
    """Smooth right-hand side of one region, state (x, v) and tangent (dx, dv)."""
    xi2, eps, b, om, phi = 2.0 * p["xi"], p["eps"], p["b"], p["omega"], p.get("phi", 0.0)
    load, amp = p["Fm"], p["Fh"] * p["omega"] ** 2
    shift = -b if region == DRIVE else (b if region == BACK else 0.0)
    slope = 0.0 if region == SEPARATED else 1.0
    cos, sin = math.cos, math.sin

    def rhs(t, y):
        x, v, dx, dv = y
        k = (1.0 + eps * cos(om * t)) * slope
        return [v, load + amp * sin(om * t + phi) - xi2 * v - k * (x + shift),
                dv, -k * dx - xi2 * dv]
    return rhs


def make_events(b: float, region: int):
    """Terminal events for leaving ``region``: (functions, next regions, boundary x)."""
    def up(t, y):
        return y[0] - b

    def down(t, y):
        return y[0] + b

    up.terminal = down.terminal = True
    if region == SEPARATED:
        up.direction, down.direction = 1.0, -1.0
        return [up, down], [DRIVE, BACK], [b, -b]
    if region == DRIVE:
        up.direction = -1.0
        return [up], [SEPARATED], [b]
    down.direction = 1.0
    return [down], [SEPARATED], [-b]


def scipy_run(p: dict, n: int, method: str, rtol: float, atol: float,
              x0: float = 0.0, v0: float = 0.0):
    """Poincaré record of n periods from (x0, v0) at t = 0, as a gearpair.driver.Run."""
    T = 2.0 * math.pi / p["omega"]
    b = p["b"]
    times = T * np.arange(1, n + 1)
    unit = 1.0 / math.sqrt(2.0)
    y = np.array([x0, v0, unit, unit])
    region = region_of(x0, v0, b)
    t, t_end = 0.0, float(times[-1])
    xv = np.empty((n, 2))
    S = np.empty(n)
    log_sum = 0.0
    i = segments = nfev = 0
    while t < t_end:
        segments += 1
        if segments > 50 * n + 1000:
            raise RuntimeError("too many crossings (chattering?)")
        evs, targets, bounds = make_events(b, region)
        sol = solve_ivp(make_rhs(p, region), (t, t_end), y, method=method, rtol=rtol,
                        atol=atol, events=evs, t_eval=times[i:])
        if sol.status < 0:
            raise RuntimeError(sol.message)
        nfev += sol.nfev
        m = np.asarray(sol.t).size
        if m:
            xv[i:i + m] = sol.y[:2].T
            S[i:i + m] = log_sum + np.log(np.hypot(sol.y[2], sol.y[3]))
            i += m
        if sol.status == 0:
            break
        j = next(k for k, e in enumerate(sol.t_events) if e.size)
        t = float(sol.t_events[j][0])
        y = sol.y_events[j][0].copy()
        y[0] = bounds[j]
        region = targets[j]
        norm = math.hypot(y[2], y[3])
        log_sum += math.log(norm)
        y[2] /= norm
        y[3] /= norm
    if i != n:
        raise RuntimeError(f"got {i} of {n} Poincaré points")
    return Run(times, xv, S, 0.0, 0.0), segments, nfev


# ------------------------------------------------------------------------------------------
def calibrate(methods, gp: Driver) -> dict:
    p = dict(LOAD, xi=CALIBRATION_XI, phi=0.0)
    gp.start(p)
    ref = gp.periods(PERIODS).xv[TRANSIENT:]
    print(f"   calibration: light load xi = {CALIBRATION_XI} (periodic), kept points after "
          f"{TRANSIENT} periods vs the FMU's; TOL = {TOL:g} (max |dx|, |dv|); atol = rtol")
    chosen = {}
    for method in methods:
        line = []
        for rtol in RTOLS:
            run, _, _ = scipy_run(p, PERIODS, method, rtol, rtol)
            d = float(np.abs(run.xv[TRANSIENT:] - ref).max())
            line.append(f"{rtol:.0e}: {d:.1e}")
            if d <= TOL:
                chosen[method] = rtol
                break
        else:
            raise RuntimeError(f"{method}: no rtol down to {RTOLS[-1]:g} reaches TOL")
        print(f"   {method:>7}: max deviation by rtol  " + ", ".join(line)
              + f"  -> rtol = {chosen[method]:.0e}")
    return chosen


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--methods", default="RK45,DOP853")
    ap.add_argument("--n-xi", type=int, default=len(SUBSET_XI),
                    help="use only the first N... evenly picked xi of the subset (for trials)")
    args = ap.parse_args()
    methods = args.methods.split(",")
    xis = SUBSET_XI
    if args.n_xi < len(xis):
        xis = [xis[i] for i in np.linspace(0, len(xis) - 1, args.n_xi).round().astype(int)]

    header("scipy_compare: the sweep subset with scipy solve_ivp (event location) vs the FMU")
    print(f"   subset: {subset_label()}" + (f" (only {len(xis)} xi)" if len(xis) < 20 else ""))
    gp = open_driver(FMU, instance_name="scipy-compare")
    chosen = calibrate(methods, gp)
    gp.close()

    # the package's sweep, one worker (warm-up first: FMU extraction, imports)
    sweep(FMU, LOAD, "xi", xis[:1], transient=10, keep=16, workers=1, progress=False)
    times = []
    for _ in range(FMU_REPEATS):
        t0 = time.perf_counter()
        fmu_res = sweep(FMU, LOAD, "xi", xis, transient=TRANSIENT, keep=KEEP, workers=1,
                        progress=False)["records"]
        times.append(time.perf_counter() - t0)
    t_fmu = float(np.median(times))
    n_periods = len(xis) * PERIODS
    print(f"   FMU sweep(workers=1): {t_fmu:.3f} s (median of {FMU_REPEATS}), "
          f"{t_fmu / n_periods * 1e6:.2f} us/period")

    per_method = {}
    for method in methods:
        rtol = chosen[method]
        recs, segs, nfev = [], 0, 0
        t0 = time.perf_counter()
        for xi in xis:
            run, s, nf = scipy_run(dict(LOAD, xi=xi, phi=0.0), PERIODS, method, rtol, rtol)
            recs.append(analyse(run, TRANSIENT, KEEP))
            segs += s
            nfev += nf
        dt = time.perf_counter() - t0
        per_method[method] = recs
        print(f"   scipy {method} rtol={rtol:.0e}: {dt:.2f} s, "
              f"{dt / n_periods * 1e3:.3f} ms/period,"
              f" {segs / n_periods:.2f} solve_ivp calls/period, {nfev / n_periods:.1f} rhs "
              f"evaluations/period ({dt / nfev * 1e6:.1f} us each, all included); "
              f"speedup of the FMU sweep: {dt / t_fmu:.0f}x")

    print(f"   {'xi':>7} {'FMU class':>14} {'lambda':>8}" + "".join(
        f" {m + ' class':>14} {'lambda':>8}" for m in methods))
    agree = {m: 0 for m in methods}
    for k, xi in enumerate(xis):
        f = fmu_res[k]
        line = f"   {xi:7.4f} {f['class']:>14} {f['lyapunov']:8.4f}"
        for m in methods:
            r = per_method[m][k]
            agree[m] += r["class"] == f["class"]
            line += f" {r['class']:>14} {r['lyapunov']:8.4f}"
        print(line)
    for m in methods:
        print(f"   {m}: same class as the FMU at {agree[m]} of {len(xis)} xi "
              "(chaotic trajectories diverge point by point; the class and exponent should not)")
    footer()


if __name__ == "__main__":
    main()
