#!/usr/bin/env python3
"""Instruction counts per RK4 sub-step of every case of ``cargo bench --bench substep``.

Runs the benchmark binary (target/release/deps/substep-*) under
``valgrind --tool=callgrind --branch-sim=yes`` with a profile dump after each call of the
benchmark's case functions (``substep::hand_written``, ``substep::solver_run``, and the rest,
the fmi2DoStep case, in the final dump), and prints per sub-step: instructions (Ir), conditional
branches (Bc), simulated mispredicted conditional branches (Bcm), and for the solver cases the
share spent in the contact-location slow path (``Solver::split_step``, inclusive) and in the
off-grid phase rotation (``Grid::phase_after``). Instruction counts do not depend on how busy the
machine is; the simulated branch predictor is callgrind's, not the CPU's.

    .venv/bin/python scripts/bench/callgrind_substep.py [--keep DIR]
"""

from __future__ import annotations

import argparse
import glob
import os
import re
import subprocess
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
BENCH = os.path.join(ROOT, "benches", "substep.rs")

CASES = [  # in the order benches/substep.rs runs them, each REPEATS times
    ("substep::hand_written", "floor: hand-written plain RK4"),
    ("substep::hand_written", "floor: hand-written plain RK4 + tangent"),
    ("substep::solver_run", "solver plain RK4"),
    ("substep::solver_run", "solver plain RK4 + tangent"),
    ("substep::solver_run", "solver contact-located RK4"),
    ("substep::solver_run", "solver contact-located RK4 + tangent"),
    (None, "fmi2DoStep of one period (located + tangent)"),
]


def bench_constants() -> tuple[int, int, int]:
    with open(BENCH) as f:
        src = f.read()

    def const(name):
        m = re.search(rf"const {name}: \w+ = ([\d_]+);", src)
        return int(m.group(1).replace("_", ""))
    return const("STEPS_PER_PERIOD"), const("PERIODS"), const("REPEATS")


def bench_binary() -> str:
    out = subprocess.run(["cargo", "bench", "--locked", "--bench", "substep", "--no-run"],
                         cwd=ROOT, capture_output=True, text=True, check=True)
    m = re.search(r"\((target/release/deps/substep-[0-9a-f]+)\)", out.stderr + out.stdout)
    if m:
        return os.path.join(ROOT, m.group(1))
    cands = [p for p in glob.glob(os.path.join(ROOT, "target/release/deps/substep-*"))
             if not p.endswith(".d")]
    return max(cands, key=os.path.getmtime)


def summary(path: str) -> tuple[str, dict]:
    events, totals, trigger = None, None, ""
    with open(path) as f:
        for line in f:
            if line.startswith("events:"):
                events = line.split()[1:]
            elif line.startswith(("summary:", "totals:")):
                totals = [int(v) for v in line.split()[1:]]
            elif line.startswith("desc: Trigger:"):
                trigger = line.split(":", 2)[2].strip()
    vals = dict(zip(events, totals + [0] * (len(events) - len(totals))))
    return trigger, vals


def inclusive(path: str, function: str) -> int:
    out = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", path],
                         check=True,
                         capture_output=True, text=True).stdout
    for line in out.splitlines():
        if function in line:
            return int(line.split()[0].replace(",", ""))
    return 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--keep", default=None, help="directory for the callgrind files")
    args = ap.parse_args()
    steps_per_period, periods, repeats = bench_constants()
    steps = steps_per_period * periods
    binary = bench_binary()
    work = args.keep or tempfile.mkdtemp(prefix="callgrind-substep-")
    os.makedirs(work, exist_ok=True)
    out = os.path.join(work, "substep.callgrind")
    for p in glob.glob(out + "*"):
        os.remove(p)
    cmd = ["valgrind", "--tool=callgrind", "--branch-sim=yes", f"--callgrind-out-file={out}",
           "--dump-after=substep::hand_written", "--dump-after=substep::solver_run", binary]
    print("== callgrind instruction counts per sub-step (cargo bench --bench substep cases)")
    print(f"   {' '.join(cmd[:-1])} {os.path.relpath(binary, ROOT)}")
    subprocess.run(cmd, cwd=work, check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    parts = sorted(glob.glob(out + ".*"), key=lambda p: int(p.rsplit(".", 1)[1]))
    expected = repeats * (len(CASES) - 1)
    if len(parts) != expected:
        raise SystemExit(f"expected {expected} dumps, got {len(parts)} (benchmark changed?)")
    print(f"   {steps_per_period} steps/period x {periods} periods per run; the median run of "
          f"{repeats} is shown (all runs of a case give the same counts to < 0.1 %)")
    print(f"   {'case':<46} {'Ir/step':>8} {'Bc/step':>8} {'Bcm/step':>9} {'split_step':>11} "
          f"{'phase_after':>12}")
    rows = {}
    for k, (fn, label) in enumerate(CASES):
        if fn is None:
            _, v = summary(out)                # the final dump: the fmi2DoStep runs, together
            per = {e: v.get(e, 0) / (repeats * steps) for e in ("Ir", "Bc", "Bcm")}
            split = inclusive(out, "split_step") / (repeats * steps)
            phase = inclusive(out, "Grid::phase_after") / (repeats * steps)
        else:
            chunk = parts[k * repeats:(k + 1) * repeats]
            trigs = {summary(p)[0] for p in chunk}
            if trigs != {f"--dump-after={fn}"}:
                raise SystemExit(f"unexpected dump triggers {trigs} for {label}")
            p = chunk[repeats // 2]
            _, v = summary(p)
            per = {e: v.get(e, 0) / steps for e in ("Ir", "Bc", "Bcm")}
            split = inclusive(p, "split_step") / steps
            phase = inclusive(p, "Grid::phase_after") / steps
        rows[label] = per["Ir"]
        print(f"   {label:<46} {per['Ir']:8.1f} {per['Bc']:8.2f} {per['Bcm']:9.4f} "
              f"{split:11.1f} {phase:12.1f}")
    r = rows
    print(f"   instruction ratios: solver plain / floor "
          f"{r['solver plain RK4'] / r['floor: hand-written plain RK4']:.2f}, "
          f"plain+tangent / floor+tangent "
          f"{r['solver plain RK4 + tangent'] / r['floor: hand-written plain RK4 + tangent']:.2f}, "
          f"located / plain {r['solver contact-located RK4'] / r['solver plain RK4']:.2f}, "
          f"located+tangent / located "
          f"{r['solver contact-located RK4 + tangent'] / r['solver contact-located RK4']:.2f}")
    print(f"   callgrind files in {work}")


if __name__ == "__main__":
    main()
