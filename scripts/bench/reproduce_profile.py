#!/usr/bin/env python3
"""Where ``gearpair reproduce`` spends its time: every work unit run in this process, one after
the other (``workers = 1``), timed by stage, and inside each unit the time spent in the FMU's
``fmi*DoStep`` calls (everything else in a unit is Python: fmpy's ctypes calls, numpy, the
lane programs, the classification).

Prints, per stage (study): its units, their CPU seconds, the share of it inside DoStep, the
DoStep calls; then the sum, and the wall time of the whole run (figures and report included).
The sum of the unit times is what the 2 workers of ``./scripts/reproduce`` share.

    .venv/bin/python scripts/bench/reproduce_profile.py [--out DIR] [reproduce options...]
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
import time
from typing import Any

from common import ROOT, footer, header

import gearpair.reproduce as rp
from gearpair import driver, ensemble, parallel, report, stages

#: unit id -> the name of its stage
STAGE_OF: dict[int, str] = {}
#: stage -> [units, CPU seconds, DoStep seconds, DoStep calls, wall seconds]
SPENT: dict[str, list[float]] = collections.defaultdict(lambda: [0, 0.0, 0.0, 0, 0.0])
IN_STEP = [0.0, 0]
#: CPU seconds of the main process's writer thread by function (figures, JSON), and the report
WRITER: dict[str, float] = {}


def timed_step(original: Any) -> Any:
    def step(self: Any, t: float, dt: float) -> None:
        c = time.perf_counter()
        try:
            original(self, t, dt)
        finally:
            IN_STEP[0] += time.perf_counter() - c
            IN_STEP[1] += 1
    return step


def patch() -> None:
    for cls in (driver.Fmi2Driver, driver.Fmi3Driver, driver.LaneDriver,
                ensemble.EnsembleDriver):
        if "_step" in cls.__dict__:
            cls._step = timed_step(cls.__dict__["_step"])   # type: ignore[method-assign]
    # Fmi3Driver._batch calls do_step directly (not _step): the GearPair FMI 3.0 FMU is not
    # profiled here, the ensemble and FMI 2.0 ones are
    run_stages, run_unit = stages.run_stages, parallel.run_unit

    def tagged_run_stages(sts: Any, *args: Any, **kwargs: Any) -> Any:
        for s in sts:
            for u in s.units:
                STAGE_OF[id(u)] = s.name
        return run_stages(sts, *args, **kwargs)

    def timed_unit(work: Any, fmu: Any = None, progress: Any = None) -> Any:
        name = STAGE_OF.get(id(work), "spot-figures (follow)")
        step0 = list(IN_STEP)
        c, w = time.thread_time(), time.perf_counter()
        out = run_unit(work, fmu, progress)
        row = SPENT[name]
        row[0] += 1
        row[1] += time.thread_time() - c
        row[2] += IN_STEP[0] - step0[0]
        row[3] += IN_STEP[1] - step0[1]
        row[4] += time.perf_counter() - w
        return out

    call = rp._Writer.__call__

    def timed_write(self: Any, fn: Any, *args: Any, **kwargs: Any) -> None:
        def job() -> Any:
            c = time.thread_time()
            try:
                return fn(*args, **kwargs)
            finally:
                WRITER[fn.__name__] = WRITER.get(fn.__name__, 0.0) + time.thread_time() - c
        call(self, job)

    rp._Writer.__call__ = timed_write   # type: ignore[method-assign]
    write_report = report.write_report

    def timed_report(out: str) -> Any:
        c = time.thread_time()
        got = write_report(out)
        WRITER["write_report"] = time.thread_time() - c
        return got

    report.write_report = timed_report
    stages.run_stages = tagged_run_stages
    parallel.run_unit = timed_unit
    rp.run_stages = tagged_run_stages


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmu", default=os.path.join(ROOT, "target", "fmu", "fmi3",
                                                  "GearPairEnsemble.fmu"))
    ap.add_argument("--out", default=os.path.join(ROOT, "target", "bench", "reproduce-profile"))
    ap.add_argument("--no-extra", action="store_true")
    args = ap.parse_args()
    header("reproduce_profile: the reproduction's units one after the other, by stage")
    patch()
    t0 = time.perf_counter()
    rp.reproduce(args.fmu, args.out, workers=1, progress=False, extra=not args.no_extra)
    wall = time.perf_counter() - t0
    total = [0.0, 0.0, 0, 0.0]
    print(f"   {'stage':<28} {'units':>5} {'CPU s':>8} {'wall s':>8} {'DoStep s':>9} "
          f"{'share':>6} {'calls':>8}")
    for name, (n, cpu, step, calls, w) in sorted(SPENT.items(), key=lambda kv: -kv[1][1]):
        print(f"   {name:<28} {n:5d} {cpu:8.2f} {w:8.2f} {step:9.2f} "
              f"{step / cpu if cpu else 0:6.1%} {calls:8d}")
        total = [total[0] + cpu, total[1] + step, total[2] + calls, total[3] + w]
    print(f"   {'all units':<28} {'':>5} {total[0]:8.2f} {total[3]:8.2f} {total[1]:9.2f} "
          f"{total[1] / total[0]:6.1%} {total[2]:8d}")
    print("   the writer thread (figures, JSON) and the report, CPU s: " +
          ", ".join(f"{k} {v:.2f}" for k, v in sorted(WRITER.items(), key=lambda kv: -kv[1])))
    print(f"   the whole run (units, figures, report; 1 worker): wall {wall:.1f} s")
    footer()
    return 0


if __name__ == "__main__":
    sys.exit(main())
