#!/usr/bin/env python3
"""Per mesh period: the package's fmpy driver against the bare fmpy call plus the FMU's own work.

All figures come from one process, in one run, on one FMU2Slave instance, interleaved per repeat
(each repeat measures every case once, in the same order), and are medians over the repeats:

  driver.periods     gearpair.driver.GearPair.start() + .periods(transient + keep) for every xi of
                     the subset (one doStep + one getReal of x, v, lyapunov per period, results
                     stored in numpy arrays), divided by the number of periods.
  sweep (1 worker)   gearpair.sweep.sweep(..., workers=1) over the subset: the driver plus the
                     package's per-point analysis (classification, settle time, Lyapunov blocks).
  FMU work           one fmi2DoStep of all transient + keep periods in one call per xi (so the call
                     overhead is paid once per 2256 periods), divided by the periods.
  bare fmpy call     FMU2Slave.doStep(t, h) + FMU2Slave.getReal([x, v, lyapunov]), fmpy's public
                     API, with h = one RK4 sub-step (T / stepsPerPeriod, on the grid), minus the
                     work of that one sub-step (FMU work / stepsPerPeriod).
  raw ctypes call    the same two entry points called as the driver calls them (fmpy's loaded
                     ctypes functions, preallocated arrays, no fmpy wrapper), minus one sub-step.

Target (issue 5): driver per period <= 1.5 x (bare fmpy call + FMU work).

    .venv/bin/python scripts/bench/sweep_bench.py [--repeats 7] [--calls 1000]
"""

from __future__ import annotations

import argparse
import ctypes
import time

from common import (
    FMU,
    KEEP,
    LOAD,
    PERIODS,
    SUBSET_XI,
    TRANSIENT,
    footer,
    header,
    median,
    spread,
    subset_label,
)

from gearpair.driver import Driver, open_driver
from gearpair.sweep import sweep


def driver_periods(gp: Driver) -> float:
    t0 = time.perf_counter()
    for xi in SUBSET_XI:
        gp.start(dict(LOAD, xi=xi))
        gp.periods(PERIODS)
    return (time.perf_counter() - t0) / (len(SUBSET_XI) * PERIODS)


def sweep_one_worker() -> float:
    t0 = time.perf_counter()
    sweep(FMU, LOAD, "xi", SUBSET_XI, transient=TRANSIENT, keep=KEEP, workers=1,
          progress=False)
    return (time.perf_counter() - t0) / (len(SUBSET_XI) * PERIODS)


def fmu_work(gp: Driver) -> float:
    """FMU's own work per period: one doStep over all periods (through FMU2Slave.doStep)."""
    total = 0.0
    for xi in SUBSET_XI:
        gp.start(dict(LOAD, xi=xi))
        span = PERIODS * gp.T
        t0 = time.perf_counter()
        gp.fmu.doStep(0.0, span)
        total += time.perf_counter() - t0
    return total / (len(SUBSET_XI) * PERIODS)


def fmpy_calls(gp: Driver, calls_per_xi: int) -> float:
    """FMU2Slave.doStep + FMU2Slave.getReal per call, each call one sub-step on the grid."""
    f = gp.fmu
    vrs = [gp.vr["x"], gp.vr["v"], gp.vr["lyapunov"]]
    total = 0.0
    for xi in SUBSET_XI:
        gp.start(dict(LOAD, xi=xi))
        h = gp.T / int(gp.params["stepsPerPeriod"])
        do_step, get_real = f.doStep, f.getReal
        t0 = time.perf_counter()
        for k in range(calls_per_xi):
            do_step(k * h, h)
            get_real(vrs)
        total += time.perf_counter() - t0
    return total / (len(SUBSET_XI) * calls_per_xi)


def raw_calls(gp: Driver, calls_per_xi: int) -> float:
    """The same pair of calls as the driver makes them: raw ctypes functions, preallocated."""
    total = 0.0
    cd = ctypes.c_double
    for xi in SUBSET_XI:
        gp.start(dict(LOAD, xi=xi))
        h = gp.T / int(gp.params["stepsPerPeriod"])
        do_step, get_real, c, pvr, pval = gp._do_step, gp._get_real, gp._c, gp._pvr, gp._pval
        dh = cd(h)
        t0 = time.perf_counter()
        for k in range(calls_per_xi):
            do_step(c, cd(k * h), dh, 1)
            get_real(c, pvr, 3, pval)
        total += time.perf_counter() - t0
    return total / (len(SUBSET_XI) * calls_per_xi)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--calls", type=int, default=1000, help="calls per xi for the call costs")
    args = ap.parse_args()

    header("sweep_bench: fmpy-driven sweep per mesh period vs bare fmpy call + FMU work")
    print(f"   subset: {subset_label()}; {args.repeats} repeats, medians; "
          f"{args.calls} calls per xi for the call costs")
    gp = open_driver(FMU, instance_name="sweep-bench")
    steps = int(gp.vars["stepsPerPeriod"].start)
    # warm-up: page in the FMU, fill caches, construct sweep's cached driver
    driver_periods(gp)
    sweep_one_worker()
    samples = {k: [] for k in ("driver", "sweep", "work", "fmpy", "raw")}
    for _ in range(args.repeats):
        samples["driver"].append(driver_periods(gp))
        samples["sweep"].append(sweep_one_worker())
        samples["work"].append(fmu_work(gp))
        samples["fmpy"].append(fmpy_calls(gp, args.calls))
        samples["raw"].append(raw_calls(gp, args.calls))
    gp.close()
    us = {k: [v * 1e6 for v in vs] for k, vs in samples.items()}
    m = {k: median(v) for k, v in us.items()}
    sub = m["work"] / steps            # the one sub-step inside each call-cost sample
    fmpy_call = m["fmpy"] - sub
    raw_call = m["raw"] - sub
    ref = fmpy_call + m["work"]
    floor = raw_call + m["work"]

    print(f"   stepsPerPeriod = {steps}; one sub-step of FMU work = {sub * 1e3:.1f} ns")
    print(f"   {'case':<46} {'us/period':>10}  samples")
    rows = [
        ("driver.periods (GearPair.start + periods)", m["driver"], us["driver"]),
        ("sweep(workers=1): driver + per-point analysis", m["sweep"], us["sweep"]),
        ("FMU work (one doStep of 2256 periods)", m["work"], us["work"]),
        ("bare fmpy call: FMU2Slave.doStep+getReal", fmpy_call, [v - sub for v in us["fmpy"]]),
        ("raw ctypes call: fmi2DoStep+fmi2GetReal", raw_call, [v - sub for v in us["raw"]]),
    ]
    for name, val, s in rows:
        print(f"   {name:<46} {val:>10.3f}  {spread(s)}")
    print(f"   {'reference = bare fmpy call + FMU work':<46} {ref:>10.3f}")
    print(f"   {'floor     = raw ctypes call + FMU work':<46} {floor:>10.3f}")
    print(f"   ratio driver.periods / (bare fmpy call + FMU work) = {m['driver'] / ref:.3f}  "
          f"(target <= 1.5: {'met' if m['driver'] / ref <= 1.5 else 'MISSED'})")
    print(f"   ratio sweep(workers=1) / (bare fmpy call + FMU work) = {m['sweep'] / ref:.3f}")
    print(f"   ratio driver.periods / (raw ctypes call + FMU work) = {m['driver'] / floor:.3f}")
    print(f"   ratio driver.periods / FMU work = {m['driver'] / m['work']:.3f}; "
          f"driver's own Python per period (driver - floor) = {m['driver'] - floor:.3f} us, "
          f"analysis per period (sweep - driver) = {m['sweep'] - m['driver']:.3f} us")
    print(f"   per sub-step inside the sweep: {m['sweep'] * 1e3 / steps:.1f} ns "
          f"(FMU alone {sub * 1e3:.1f} ns)")
    footer()


if __name__ == "__main__":
    main()
