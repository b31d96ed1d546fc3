#!/usr/bin/env python3
"""The ensemble FMU against single instances (issue 18's targets), and the check that it leaves
every class and verdict as the single FMU has them.

Parts (``--parts``, default all, in this order):

  lanes      per-lane cost through fmpy: one GearPairEnsemble instance of 64 lanes against 64
             instances of the FMI 2.0 GearPair FMU, each one fmi*DoStep of 1,000 mesh periods
             (the light sweep's xi 0.01..0.2: chaos and periodic orbits); CPU time of this
             process per lane sub-step, and the ratio.
  sweeps     both paper sweeps (401 xi each, IC (0, 0), 2000 + 256 periods, stopped when
             settled, 2 workers: as ./scripts/reproduce runs them) on the ensemble (64 lanes
             per instance), on the ensemble one lane at a time (GEARPAIR_LANES=1: the batched
             single-point path before the ensemble) and on the FMI 2.0 GearPair (one period per
             call); the sum of the two sweeps.
  reproduce  ``gearpair reproduce`` (everything) on the ensemble and on the single FMI 2.0
             GearPair FMU; then every class and verdict of the two results directories compared
             (``gearpair.compare``).
  map        ``gearpair map`` 200 x 200 (xi x omega, light load), ensemble against one lane at
             a time.
  basins     ``gearpair basins --grid 101`` (light load, xi = 0.11), the same two.
  check      both paper sweeps and every evidence study of the reproduction (continuation up
             and down, 9 initial conditions and 3 phases on 201 xi, the spot points' 25 initial
             conditions and 8 phases) on the ensemble and on the single FMI 2.0 FMU: the class
             of every run, and the largest |dlambda|.

Timed parts: medians of ``--repeats`` runs, the configurations interleaved within each repeat,
wall time and CPU time (this process and its reaped children). Exits 1 if a class or verdict
differs. A benchmark, not a test: the figures depend on the machine (2 shared cores here), so
compare the ratios of one run.

    .venv/bin/python scripts/bench/ensemble_bench.py [--parts lanes,sweeps,...] [--repeats 3]
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import shutil
import subprocess
import sys
import time

import numpy as np
from common import ROOT, SCRIPTS, footer, header, median

from gearpair import parallel
from gearpair.compare import classes, differences
from gearpair.driver import LOADS, open_driver
from gearpair.ensemble import open_ensemble
from gearpair.reproduce import PHASES, SPOT_ICS, SPOTS, SWEEP_ICS, SWEEP_PHASES
from gearpair.sweep import sweep

ENSEMBLE = os.path.join(ROOT, "target", "fmu", "fmi3", "GearPairEnsemble.fmu")
SINGLE = os.path.join(ROOT, "target", "fmu", "GearPair.fmu")
#: the gearpair command of this tree: this interpreter and this scripts/ (a git worktree has no
#: .venv of its own, and an editable install would run another tree's package)
GEARPAIR = [sys.executable, "-m", "gearpair"]
OUT = os.path.join(ROOT, "target", "bench")
PARTS = ("lanes", "sweeps", "reproduce", "map", "basins", "check")
#: the configurations of the timed parts: (label, FMU, GEARPAIR_LANES)
ON_LANES = ("ensemble, 64 lanes", ENSEMBLE, "")
ONE_LANE = ("ensemble, 1 lane at a time", ENSEMBLE, "1")
ON_SINGLE = ("single FMI 2.0 GearPair", SINGLE, "")


def cpu_seconds() -> float:
    """CPU time of this process, its reaped children and the live workers of its pools."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), \
        resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime + pool_cpu()


def pool_cpu() -> float:
    """CPU seconds of the live worker processes of this process's kept pools (/proc)."""
    total = 0.0
    tick = os.sysconf("SC_CLK_TCK")
    for pool in list(parallel._POOLS.values()):
        for pid in list(getattr(pool, "_processes", {}) or {}):
            try:
                with open(f"/proc/{pid}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
                total += (int(fields[11]) + int(fields[12])) / tick
            except (OSError, IndexError, ValueError):
                pass
    return total


def with_lanes(lanes: str) -> None:
    """GEARPAIR_LANES for this process and the worker pools started from now on."""
    parallel.shutdown_pools()
    if lanes:
        os.environ["GEARPAIR_LANES"] = lanes
    else:
        os.environ.pop("GEARPAIR_LANES", None)


def timed(run) -> tuple[float, float, object]:  # noqa: ANN001
    """(wall, CPU seconds, result) of run() (with the workers of the kept pools)."""
    wall, cpu = time.perf_counter(), cpu_seconds()
    out = run()
    return time.perf_counter() - wall, cpu_seconds() - cpu, out


def table(rows: dict[str, list[tuple[float, float]]], unit: str = "s") -> None:
    """Median wall and CPU of each configuration, and the ratio to the first."""
    first = None
    for label, samples in rows.items():
        wall = median([w for w, _ in samples])
        cpu = median([c for _, c in samples])
        first = first or (wall, cpu)
        walls = ", ".join(f"{w:.2f}" for w, _ in samples)
        print(f"      {label:<30} wall {wall:8.2f} {unit} (runs {walls}), CPU {cpu:8.2f} {unit}"
              f"   {wall / first[0]:.2f}x wall, {cpu / first[1]:.2f}x CPU of the first")


# ---- parts --------------------------------------------------------------------------------
def part_lanes(repeats: int) -> int:
    lanes, periods = 64, 1000
    xis = [float(x) for x in np.linspace(0.01, 0.2, lanes)]
    params = [dict(LOADS["light"], xi=x) for x in xis]
    T = 2 * math.pi
    ens = open_ensemble(ENSEMBLE)
    single = open_driver(SINGLE)
    samples: dict[str, list[float]] = {"ensemble": [], "single": []}
    try:
        for _ in range(repeats):
            ens.start(params, [0.0] * lanes, [0.0] * lanes)
            c = time.process_time()
            ens._step(0.0, periods * T)
            samples["ensemble"].append(time.process_time() - c)
            spent = 0.0
            for p in params:
                single.start(p)
                c = time.process_time()
                single.step(0.0, periods * T)
                spent += time.process_time() - c
            samples["single"].append(spent)
    finally:
        ens.close()
        single.close()
    steps = lanes * periods * 200
    e, s = median(samples["ensemble"]), median(samples["single"])
    print(f"   per lane: 64 lanes of one instance vs 64 instances, {periods} periods each, "
          f"light load xi 0.01..0.2, median of {repeats}")
    print(f"      ensemble  {e / steps * 1e9:7.2f} ns per lane sub-step "
          f"(runs {', '.join(f'{x:.2f}' for x in samples['ensemble'])} s)")
    print(f"      single    {s / steps * 1e9:7.2f} ns per sub-step "
          f"(runs {', '.join(f'{x:.2f}' for x in samples['single'])} s)")
    print(f"      ratio     {e / s:.3f} (ensemble lane / single instance)")
    return 0


def part_sweeps(repeats: int) -> int:
    xis = np.linspace(0.01, 0.2, 401)
    rows: dict[str, list[tuple[float, float]]] = {}
    for _ in range(repeats):
        for label, fmu, lanes in (ON_LANES, ONE_LANE, ON_SINGLE):
            with_lanes(lanes)
            sweep(fmu, LOADS["light"], "xi", xis[:8], progress=False)   # warm the pool
            wall = cpu = 0.0
            for load in ("light", "heavy"):
                w, c, _ = timed(lambda load=load, fmu=fmu: sweep(fmu, LOADS[load], "xi", xis,
                                                                  progress=False))
                wall, cpu = wall + w, cpu + c
            rows.setdefault(label, []).append((wall, cpu))
    with_lanes("")
    print(f"   both paper sweeps (401 xi each, settled, 2 workers), sum of the two, median of "
          f"{repeats}")
    table(rows)
    return 0


def cli(args: list[str], lanes: str = "") -> tuple[float, float]:
    """(wall, CPU) of one gearpair command (its worker processes included)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([SCRIPTS, *filter(None, [env.get("PYTHONPATH")])])
    env.pop("GEARPAIR_LANES", None)
    if lanes:
        env["GEARPAIR_LANES"] = lanes
    wall, cpu = time.perf_counter(), cpu_seconds()
    p = subprocess.run([*GEARPAIR, *args], env=env, capture_output=True, text=True)
    if p.returncode:
        raise RuntimeError(f"gearpair {' '.join(args)} failed:\n{p.stderr[-2000:]}")
    return time.perf_counter() - wall, cpu_seconds() - cpu


def part_reproduce(repeats: int) -> int:
    rows: dict[str, list[tuple[float, float]]] = {}
    dirs = {}
    for _ in range(repeats):
        for label, fmu, lanes in (ON_LANES, ON_SINGLE):
            out = os.path.join(OUT, "reproduce-" + ("ensemble" if fmu == ENSEMBLE else "single"))
            shutil.rmtree(out, ignore_errors=True)
            rows.setdefault(label, []).append(
                cli(["reproduce", "--fmu", fmu, "--out", out, "--no-progress"], lanes))
            dirs[label] = out
    print(f"   gearpair reproduce (everything), median of {repeats}; results in "
          f"{os.path.relpath(OUT, ROOT)}/reproduce-*")
    table(rows)
    diff = differences(dirs[ON_LANES[0]], dirs[ON_SINGLE[0]])
    print(f"   classes and verdicts: {len(classes(dirs[ON_LANES[0]]))} classed runs and the "
          f"report's verdicts compared: {len(diff)} differences")
    for line in diff[:20]:
        print("      " + line)
    return 1 if diff else 0


def part_study(repeats: int, args: list[str], what: str) -> int:
    rows: dict[str, list[tuple[float, float]]] = {}
    for _ in range(repeats):
        for label, fmu, lanes in (ON_LANES, ONE_LANE):
            out = os.path.join(OUT, args[0])
            rows.setdefault(label, []).append(
                cli([*args, "--fmu", fmu, "--no-progress", "-o", out], lanes))
    print(f"   {what}, median of {repeats}")
    table(rows)
    return 0


def compare_records(name: str, a: list, b: list) -> int:
    """Print the class differences and the largest |dlambda| of two record lists."""
    assert len(a) == len(b), name
    bad = [(r, q) for r, q in zip(a, b) if r["class"] != q["class"]]
    dl = max(abs(r["lyapunov"] - q["lyapunov"]) for r, q in zip(a, b))
    print(f"      {name:<36} {len(a):5d} runs: {len(bad)} class differences, "
          f"max |dlambda| {dl:.1e}")
    for r, q in bad[:5]:
        print(f"         xi = {r['value']:.5f} ic {r['initial_condition']}: {r['class']} vs "
              f"{q['class']}")
    return len(bad)


def part_check() -> int:
    xis = np.linspace(0.01, 0.2, 401)
    xis_extra = np.linspace(0.01, 0.2, 201)
    failures = 0
    print("   every class of both paper sweeps and the evidence studies: ensemble vs the "
          "single FMI 2.0 GearPair FMU")
    for load in ("light", "heavy"):
        p = LOADS[load]
        studies = {
            "paper sweep": dict(values=xis),
            "continuation up/down": dict(values=xis, mode="updown"),
            "9 initial conditions": dict(values=xis_extra, mode="ics", ics=SWEEP_ICS),
            **{f"phase {phi:.4g}": dict(values=xis_extra, params=dict(p, phi=phi))
               for phi in SWEEP_PHASES},
            "spot initial conditions": dict(values=SPOTS[load], mode="ics", ics=SPOT_ICS),
            **{f"spot phase {phi:.4g}": dict(values=SPOTS[load], params=dict(p, phi=phi))
               for phi in PHASES},
        }
        for name, s in studies.items():
            params = s.pop("params", p)
            runs = [sweep(fmu, params, "xi", progress=False, **s)["records"]
                    for fmu in (ENSEMBLE, SINGLE)]
            failures += compare_records(f"{load}: {name}", *runs)
    print(f"   {failures} class difference(s)")
    return 1 if failures else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", default=",".join(PARTS),
                    help=f"comma-separated, any of {', '.join(PARTS)}")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs of each (median)")
    args = ap.parse_args()
    parts = [p.strip() for p in args.parts.split(",") if p.strip()]
    unknown = set(parts) - set(PARTS)
    if unknown:
        ap.error(f"unknown parts {sorted(unknown)}")
    os.makedirs(OUT, exist_ok=True)
    header("ensemble_bench: the ensemble FMU against single instances")
    status = 0
    for part in parts:
        print(f"-- {part}", flush=True)
        if part == "lanes":
            status |= part_lanes(args.repeats)
        elif part == "sweeps":
            status |= part_sweeps(args.repeats)
        elif part == "reproduce":
            status |= part_reproduce(args.repeats)
        elif part == "map":
            status |= part_study(args.repeats, ["map", "--load", "light"],
                                 "gearpair map 200 x 200 (xi x omega, light load)")
        elif part == "basins":
            status |= part_study(args.repeats, ["basins", "--load", "light", "--grid", "101"],
                                 "gearpair basins --grid 101 (light load)")
        elif part == "check":
            status |= part_check()
        sys.stdout.flush()
    footer()
    return status


if __name__ == "__main__":
    sys.exit(main())
