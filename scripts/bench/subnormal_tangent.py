#!/usr/bin/env python3
"""FMU work per mesh period when the gears never touch (b = 5, Fm = 0, Fh = 0.05), against the
light-load chaotic point: in free flight the tangent equation is dx' = dv, dv' = -2 xi dv, so dv
decays like exp(-2 xi t) while dx tends to dx0 + dv0/(2 xi); the renormalisation (by the largest
component) never fires. dv would become subnormal after about 1100 periods at xi = 0.05, and every
sub-step after that would do subnormal arithmetic (about 10 times slower); the FMU flushes a
tangent component below 2^-600 to 0 (after about 660 periods here), so periods 2001-2500 should
cost what periods 1-500 do. Not part of run-all (a check, not a target).

    .venv/bin/python scripts/bench/subnormal_tangent.py
"""

from __future__ import annotations

import math
import time

from common import FMU, LOAD, footer, header

from gearpair.driver import Driver, open_driver

CASES = [("light load, xi = 0.05 (chaotic)", dict(LOAD, xi=0.05)),
         ("no contact: b = 5, Fm = 0, Fh = 0.05, xi = 0.05",
          dict(LOAD, xi=0.05, b=5.0, Fm=0.0, Fh=0.05))]


def per_period(gp: Driver, params: dict, skip: int, n: int) -> float:
    gp.start(params)
    if skip:
        gp.step(0.0, skip * gp.T)
    t0 = time.perf_counter()
    gp.step(skip * gp.T, n * gp.T)
    return (time.perf_counter() - t0) / n * 1e6


def main() -> None:
    header("subnormal_tangent: FMU work per period with and without contact")
    gp = open_driver(FMU, instance_name="subnormal")
    for name, p in CASES:
        early = min(per_period(gp, p, 0, 500) for _ in range(3))
        late = min(per_period(gp, p, 2000, 500) for _ in range(3))
        print(f"   {name:<48} periods 1-500: {early:6.2f} us/period, "
              f"periods 2001-2500: {late:6.2f} us/period")
    gp.start(CASES[1][1])
    gp.step(0.0, 2000 * gp.T)
    lyap = gp.read()["lyapunov"]
    # From the tangent (1, 1)/sqrt(2): |delta| tends to (1 + 1/(2 xi))/sqrt(2).
    xi = CASES[1][1]["xi"]
    expected = math.log((1 + 1 / (2 * xi)) / math.sqrt(2)) / (2000 * gp.T)
    print(f"   no-contact case after 2000 periods: lyapunov = {lyap:.6g}, free flight "
          f"{expected:.6g} (exponents 0 and -2 xi: the largest is 0, so it is O(1/t))")
    gp.close()
    footer()


if __name__ == "__main__":
    main()
