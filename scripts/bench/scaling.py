#!/usr/bin/env python3
"""Parallel scaling of the package's sweep: 1 and 2 local worker processes, and the Dask path.

Workload: the reproduction's main light-load sweep, gearpair.sweep.sweep(mode="fixed") over 401
xi in 0.01..0.2, IC (0, 0), 2000 transient + 256 kept periods, as ``./scripts/reproduce`` runs it.
Each configuration is run ``--repeats`` times; medians of the wall time of the sweep() call.

  workers=1      in-process (no pool)
  workers=2      the package's ProcessPoolExecutor (spawn), created by every sweep() call
  dask           dask.distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True),
                 sweep(scheduler=<its address>) as ``--scheduler tcp://...`` does: a Client per
                 call, the FMU's bytes scattered to the workers. The cluster's start is timed apart;
                 the first (cold) sweep on a fresh cluster is printed apart from the warm median.

Efficiency = T(1 worker) / (2 * T(2 workers)). Target (issue 5): >= 85 %.

Diagnostics printed with it, to tell where a shortfall comes from:
  pool start     sweep(workers=2) of 2 xi with 10 + 16 periods: spawning the processes, importing
                 the package and fmpy, extracting and loading the FMU (paid once per sweep() call)
  machine        the FMU's own work (one doStep of 2256 periods, 20 xi, 8 times) in one process
                 alone and in two processes at once (already started, released together): the
                 compute scaling the hardware gives, with no Python, pickling or scheduling in it
  imbalance      per-chunk times of the 1-worker run (the same 16 chunks sweep() makes for 2
                 workers), scheduled greedily in submission order on 2 workers: the best makespan
                 the chunking allows
  reused pool    the same 16 chunks on a ProcessPoolExecutor(2, spawn) created once and warmed up
                 (what keeping the pool across sweep() calls would give), and the compute time
                 measured inside the workers (pool and Dask) against the same chunks run one after
                 the other in this process: a per-task slowdown when both workers compute

    .venv/bin/python scripts/bench/scaling.py [--repeats 5] [--n 401]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import time

import numpy as np
from common import FMU, KEEP, LOAD, PERIODS, SCRIPTS, SUBSET_XI, TRANSIENT, footer, header, median

from gearpair import parallel
from gearpair.sweep import sweep


def timed_sweep(xis, **kw) -> float:
    t0 = time.perf_counter()
    sweep(FMU, LOAD, "xi", xis, transient=kw.pop("transient", TRANSIENT),
          keep=kw.pop("keep", KEEP), progress=False, **kw)
    return time.perf_counter() - t0


# -- machine ceiling: the FMU's work in one and in two processes at once ----------------------
MACHINE_LOOPS = 8      # 8 x 20 xi x 2256 periods: about 2 s of FMU work


def _fmu_work_job(barrier) -> float:
    import sys

    sys.path.insert(0, SCRIPTS)
    from gearpair.driver import open_driver

    gp = open_driver(FMU, instance_name=f"scaling-{os.getpid()}")
    gp.start(dict(LOAD, xi=0.05))
    gp.fmu.doStep(0.0, 100 * gp.T)            # warm-up
    if barrier is not None:
        barrier.wait()
    t0 = time.perf_counter()
    for _ in range(MACHINE_LOOPS):
        for xi in SUBSET_XI:
            gp.start(dict(LOAD, xi=xi))
            gp.fmu.doStep(0.0, PERIODS * gp.T)
    dt = time.perf_counter() - t0
    gp.close()
    return dt


def machine_ceiling(repeats: int) -> tuple[float, float]:
    ctx = mp.get_context("spawn")
    alone, both = [], []
    with ctx.Pool(2) as pool:
        for _ in range(repeats):
            alone.append(pool.apply(_fmu_work_job, (None,)))
        manager = ctx.Manager()
        for _ in range(repeats):
            barrier = manager.Barrier(2)
            rs = [pool.apply_async(_fmu_work_job, (barrier,)) for _ in range(2)]
            both.append(max(r.get() for r in rs))
        manager.shutdown()
    return median(alone), median(both)


# -- chunk imbalance ---------------------------------------------------------------------------
def chunk_times(xis) -> list[float]:
    out = []
    for unit in units_of(xis):
        t0 = time.perf_counter()
        parallel.run_unit(unit)
        out.append(time.perf_counter() - t0)
    return out


def _timed_unit(unit) -> float:
    """Run one work unit as sweep() does, return its compute time inside the worker."""
    t0 = time.perf_counter()
    parallel.run_unit(unit)
    return time.perf_counter() - t0


def units_of(xis):
    items = [(float(v), 0.0, 0.0) for v in xis]
    # what sweep() makes for 2 workers
    return [parallel.unit(FMU, "gearpair.sweep:points_unit", ch, params=dict(LOAD), name="xi",
                          transient=TRANSIENT, keep=KEEP, mode="fixed", settle=True)
            for ch in parallel.chunks(items, 2 * 8)]


def run_units(submit, units) -> tuple[float, list[float]]:
    """Wall time of submitting all units and gathering them; the in-worker compute times."""
    t0 = time.perf_counter()
    futs = [submit(_timed_unit, u) for u in units]
    inside = [f.result() for f in futs]
    return time.perf_counter() - t0, inside


def reused_pool(units, repeats) -> tuple[float, float]:
    """A ProcessPoolExecutor(2, spawn) kept across runs (warmed up first): median wall time and
    the median sum of in-worker compute times."""
    from concurrent.futures import ProcessPoolExecutor

    tiny = [u[:5] + (10, 16, "fixed") for u in units[:4]]
    with ProcessPoolExecutor(max_workers=2, mp_context=mp.get_context("spawn")) as ex:
        run_units(ex.submit, tiny)
        runs = [run_units(ex.submit, units) for _ in range(repeats)]
    return median([r[0] for r in runs]), median([sum(r[1]) for r in runs])


def greedy_makespan(times, workers=2) -> float:
    free = [0.0] * workers
    for t in times:                                  # submission order, next free worker
        i = int(np.argmin(free))
        free[i] += t
    return max(free)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--n", type=int, default=401, help="xi values of the sweep")
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args()
    xis = [float(x) for x in np.linspace(0.01, 0.2, args.n)]
    # spawned pool and Dask workers must import the package
    os.environ["PYTHONPATH"] = SCRIPTS + (os.pathsep + os.environ["PYTHONPATH"]
                                          if os.environ.get("PYTHONPATH") else "")

    header("scaling: the package's sweep on 1 and 2 workers, and on a Dask LocalCluster")
    print(f"   workload: light load, {args.n} xi in 0.01..0.2, IC (0,0), {TRANSIENT} transient + "
          f"{KEEP} kept periods ({args.n * PERIODS} periods); {args.repeats} repeats, medians")
    timed_sweep(xis[:2], transient=10, keep=16, workers=1)       # warm-up in this process

    t1s, t2s = [], []
    for _ in range(args.repeats):
        t1s.append(timed_sweep(xis, workers=1))
        t2s.append(timed_sweep(xis, workers=2))
    t1, t2 = median(t1s), median(t2s)
    per = args.n * PERIODS
    print(f"   {'configuration':<44} {'seconds':>8} {'us/period':>10} {'efficiency':>11}")
    print(f"   {'workers=1 (in process)':<44} {t1:8.2f} {t1 / per * 1e6:10.2f}")
    eff2 = t1 / (2 * t2)
    print(f"   {'workers=2 (ProcessPoolExecutor, spawn)':<44} {t2:8.2f} {t2 / per * 1e6:10.2f} "
          f"{eff2:10.1%}   (target >= 85%: {'met' if eff2 >= 0.85 else 'MISSED'})")

    if not args.no_dask:
        from distributed import LocalCluster

        c0 = time.perf_counter()
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               dashboard_address=None, host="127.0.0.1")
        t_cluster = time.perf_counter() - c0
        try:
            addr = cluster.scheduler_address
            cold = timed_sweep(xis, scheduler=addr)
            warm = median([timed_sweep(xis, scheduler=addr) for _ in range(args.repeats)])
            dask_call = median([timed_sweep(xis[:2], transient=10, keep=16, scheduler=addr)
                                for _ in range(args.repeats)])
            from distributed import Client

            with Client(addr) as client:
                druns = [run_units(lambda f, u: client.submit(f, u, pure=False), units_of(xis))
                         for _ in range(min(3, args.repeats))]
            dask_inside = median([sum(r[1]) for r in druns])
        finally:
            cluster.close()
        print(f"   {'dask LocalCluster 2x1, cold (first sweep)':<44} {cold:8.2f} "
              f"{cold / per * 1e6:10.2f} {t1 / (2 * cold):10.1%}")
        print(f"   {'dask LocalCluster 2x1, warm':<44} {warm:8.2f} {warm / per * 1e6:10.2f} "
              f"{t1 / (2 * warm):10.1%}")
        print(f"   (LocalCluster start: {t_cluster:.2f} s, not included; per sweep() call on the "
              f"warm cluster, 2 tiny points: {dask_call:.2f} s = {dask_call / warm:.1%} of the "
              f"warm sweep)")

    # diagnostics
    pool_start = median([timed_sweep(xis[:2], transient=10, keep=16, workers=2)
                         for _ in range(args.repeats)])
    alone, both = machine_ceiling(min(3, args.repeats))
    ct = chunk_times(xis)
    ideal = greedy_makespan(ct)
    pool_wall, pool_inside = reused_pool(units_of(xis), min(3, args.repeats))
    print("   diagnostics:")
    print(f"     pool start (sweep of 2 tiny points, workers=2): {pool_start:.2f} s per sweep() "
          f"call = {pool_start / t2:.1%} of the 2-worker sweep")
    print(f"     machine: FMU work alone {alone:.2f} s, two at once {both:.2f} s each -> "
          f"hardware efficiency {alone / both:.1%}")
    print(f"     imbalance: {len(ct)} chunks, {min(ct):.2f}..{max(ct):.2f} s "
          f"(sum {sum(ct):.2f} s); "
          f"greedy 2-worker makespan {ideal:.2f} s -> chunking efficiency "
          f"{sum(ct) / (2 * ideal):.1%}")
    print(f"     without the pool start the 2-worker efficiency would be "
          f"{t1 / (2 * (t2 - pool_start)):.1%}; a pool kept across sweeps (same {len(ct)} chunks, "
          f"warm) takes {pool_wall:.2f} s -> {t1 / (2 * pool_wall):.1%}")
    print(f"     in-worker compute, summed over the {len(ct)} chunks while 2 workers run: "
          f"reused pool "
          f"{pool_inside:.2f} s" + ("" if args.no_dask else f", dask {dask_inside:.2f} s")
          + f"; the same chunks one after the other in this process {sum(ct):.2f} s")
    model = alone / both * sum(ct) / (2 * ideal)
    print(f"     expected 2-worker time from these: (makespan / hardware efficiency) + pool start "
          f"= {ideal * both / alone + pool_start:.2f} s (measured {t2:.2f} s); "
          f"hardware x chunking efficiency = {model:.1%}")
    footer()


if __name__ == "__main__":
    main()
