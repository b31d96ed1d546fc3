#!/usr/bin/env python3
"""Per mesh period: the package's drivers against the FMU's own work (issue 12's third target).

In one process and one run, interleaved per repeat, medians over the repeats, light load at
xi = 0.05 (chaotic: contacts in most periods) and heavy load at xi = 0.16 (period 1):

  FMU work        one doStep of all the periods (2000 + 256) in one call, divided by the periods:
                  the sub-step cost x stepsPerPeriod with no per-period overhead.
  FMI 3.0 driver  gearpair.driver.Fmi3Driver.periods(2256): one fmi3DoStep per 256 periods, the
                  Poincare points and Lyapunov sums read from the FMU's arrays.
  FMI 2.0 driver  gearpair.driver.Fmi2Driver.periods(2256): one fmi2DoStep + one fmi2GetReal per
                  period (the driver before batching).

Target: FMI 3.0 driver per period <= 1.1 x FMU work per period.

    .venv/bin/python scripts/bench/batch_bench.py [--repeats 7]
"""

from __future__ import annotations

import argparse
import os
import time

from common import FMU, ROOT, footer, header, median, spread

from gearpair.driver import LOADS, open_driver

FMU3 = os.path.join(ROOT, "target", "fmu", "fmi3", "GearPair.fmu")
PERIODS = 2000 + 256
CASES = [("light, xi = 0.05", dict(LOADS["light"], xi=0.05)),
         ("heavy, xi = 0.16", dict(LOADS["heavy"], xi=0.16))]


def time_periods(driver, params: dict) -> float:
    """Microseconds per period of driver.periods(PERIODS) from a fresh start."""
    driver.start(params)
    begin = time.perf_counter()
    driver.periods(PERIODS)
    return (time.perf_counter() - begin) / PERIODS * 1e6


def time_one_call(driver, params: dict) -> float:
    """Microseconds per period of one doStep over all PERIODS periods."""
    driver.start(params)
    begin = time.perf_counter()
    driver.step(0.0, PERIODS * driver.T)
    return (time.perf_counter() - begin) / PERIODS * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    header("batch_bench: driver per period against the FMU's own work")
    fmi3, fmi2 = open_driver(FMU3), open_driver(FMU)
    try:
        for label, params in CASES:
            work, batched, per_call = [], [], []
            for _ in range(args.repeats):
                work.append(time_one_call(fmi3, params))
                batched.append(time_periods(fmi3, params))
                per_call.append(time_periods(fmi2, params))
            w = median(work)
            print(f"   {label}: stepsPerPeriod = {int(fmi3.params['stepsPerPeriod'])}, "
                  f"{PERIODS} periods, median of {args.repeats}")
            print(f"      FMU work (one fmi3DoStep)   {w:8.3f} us/period  {spread(work)}   "
                  f"= {w / fmi3.params['stepsPerPeriod'] * 1e3:.2f} ns/sub-step")
            print(f"      FMI 3.0 driver (batched)    {median(batched):8.3f} us/period  "
                  f"{spread(batched)}   {median(batched) / w:.3f} x FMU work")
            print(f"      FMI 2.0 driver (per period) {median(per_call):8.3f} us/period  "
                  f"{spread(per_call)}   {median(per_call) / w:.3f} x FMU work")
    finally:
        fmi3.close()
        fmi2.close()
    footer()


if __name__ == "__main__":
    main()
