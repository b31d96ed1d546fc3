#!/usr/bin/env python3
"""Stop-when-settled against the full transient: the same classes (and, for the two paper sweeps,
the same Lyapunov exponents to 1e-3) at every point, and the wall time of both (issue 12).

Runs the two paper sweeps (401 xi each, IC (0, 0), 2000 transient + 256 kept periods) with and
without the rule (``sweep(..., settle=False)`` is the full transient). The exponent of a period-n
point is its Floquet exponent (``Driver.floquet``); the finite-window estimate it replaces is
printed too, with the same comparison between two full-transient runs (2000 and 2128 transient
periods), which shows that estimate's own scatter. Then with ``--evidence``
the evidence studies of ``./scripts/reproduce`` (continuation up and down, the 9 initial
conditions and the 3 error phases on 201 xi, the spot points' initial conditions and phases).
Prints the differences and the times; exits 1 if a class differs or an exponent of the paper
sweeps differs by more than 1e-3. A benchmark, not a test: the figures depend on the machine.

``--maps SETTLED.json FULL.json`` instead compares two ``gearpair map`` results over the same
grid, one run as by default and one with ``--full-transient``: every cell's class and period,
the exponents' differences, and the transient periods used.

    .venv/bin/python scripts/bench/settle_check.py [--evidence] [--fmu PATH] [--repeats 3]
    .venv/bin/python scripts/bench/settle_check.py --maps SETTLED.json FULL.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
from common import ROOT, footer, header

from gearpair.driver import LOADS
from gearpair.reproduce import PHASES, SPOT_ICS, SPOTS, SWEEP_ICS, SWEEP_PHASES
from gearpair.sweep import sweep

LAMBDA_TOL = 1e-3


def compare(name: str, fast: list, full: list, check_lambda: bool) -> int:
    """Print the differences of two record lists (same order); return how many points fail."""
    assert len(fast) == len(full)
    classes = [(a, b) for a, b in zip(fast, full) if a["class"] != b["class"]]
    dl = np.array([abs(a["lyapunov"] - b["lyapunov"]) for a, b in zip(fast, full)])
    window = np.array([abs(a.get("lyapunov_window", a["lyapunov"])
                           - b.get("lyapunov_window", b["lyapunov"])) for a, b in zip(fast, full)])
    used = np.array([a["transient"] for a in fast])
    bad_lambda = int(np.sum(dl > LAMBDA_TOL)) if check_lambda else 0
    print(f"   {name:<34} {len(fast):5d} runs: {len(classes)} class differences, max |dlambda| "
          f"{dl.max():.2e} ({bad_lambda} above {LAMBDA_TOL:g})" if check_lambda else
          f"   {name:<34} {len(fast):5d} runs: {len(classes)} class differences "
          f"(max |dlambda| {dl.max():.2e}, not a target here)", end="")
    print(f"; transient used: median {np.median(used):.0f}, mean {used.mean():.0f} of "
          f"{fast[0]['transient_max']}; window estimates differ by up to {window.max():.2e}")
    for a, b in classes[:10]:
        print(f"      {a['param']} = {a['value']:.5f} ic {a['initial_condition']}: settled "
              f"{a['class']} (after {a['transient']}) vs full {b['class']}")
    return len(classes) + bad_lambda


def compare_maps(settled_path: str, full_path: str) -> int:
    """Print how two map results over the same grid differ; return the cells whose class or
    period differs."""
    with open(settled_path) as f:
        fast = json.load(f)["records"]
    with open(full_path) as f:
        full = json.load(f)["records"]
    assert [(a["i"], a["j"]) for a in fast] == [(b["i"], b["j"]) for b in full], "other grids"
    differ = [(a, b) for a, b in zip(fast, full)
              if (a["class"], a["period"]) != (b["class"], b["period"])]
    used = np.array([a["transient"] for a in fast])
    periodic = np.array([bool(b["period"]) for b in full])
    dl = np.array([abs(a["lyapunov"] - b["lyapunov"]) for a, b in zip(fast, full)])
    print(f"   {len(fast)} cells: {len(differ)} differ in class or period")
    print(f"   transient used: median {np.median(used):.0f}, mean {used.mean():.0f} of "
          f"{full[0]['transient']}; {int(np.sum(used < full[0]['transient']))} cells ended early")
    print(f"   |dlambda|: periodic cells max {dl[periodic].max():.2e}, median "
          f"{np.median(dl[periodic]):.2e}; other cells max {dl[~periodic].max():.2e}")
    for a, b in differ[:20]:
        print(f"      ({a['x_value']:.5f}, {a['y_value']:.5f}): settled {a['class']} after "
              f"{a['transient']} vs full {b['class']}")
    return len(differ)


def timed(run) -> tuple:
    t = time.perf_counter()
    out = run()
    seconds = time.perf_counter() - t
    return out, seconds


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmu", default=f"{ROOT}/target/fmu/fmi3/GearPair.fmu")
    ap.add_argument("--evidence", action="store_true", help="also the evidence studies")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs of each sweep (median)")
    ap.add_argument("--maps", nargs=2, metavar=("SETTLED", "FULL"), default=None,
                    help="compare two map results (JSON) instead of running the sweeps")
    args = ap.parse_args()
    if args.maps:
        return 1 if compare_maps(*args.maps) else 0
    header("settle_check: stop-when-settled vs the full transient")
    xis = np.linspace(0.01, 0.2, 401)
    xis_extra = np.linspace(0.01, 0.2, 201)
    failures = 0
    # warm the worker pool (process start, FMU extraction) outside the timings
    sweep(args.fmu, LOADS["light"], "xi", xis[:8], progress=False)
    results = {True: {}, False: {}}
    samples: dict = {}
    for _ in range(args.repeats):     # interleaved: every configuration once per repeat
        for settle in (False, True):
            for load in ("light", "heavy"):
                out, seconds = timed(lambda load=load, settle=settle: sweep(
                    args.fmu, LOADS[load], "xi", xis, progress=False, settle=settle))
                samples.setdefault((load, settle), []).append(seconds)
                results[settle][load] = out["records"]
    times = {key: float(np.median(values)) for key, values in samples.items()}
    for load in ("light", "heavy"):
        failures += compare(f"paper sweep, {load}", results[True][load], results[False][load],
                            check_lambda=True)
    for load in ("light", "heavy"):
        later = sweep(args.fmu, LOADS[load], "xi", xis, progress=False, settle=False,
                      transient=2128)["records"]
        compare(f"full 2128 vs full 2000, {load}", later, results[False][load],
                check_lambda=False)
    both = {s: sum(times[(load, s)] for load in LOADS) for s in (False, True)}
    print(f"   both paper sweeps (sum of the per-sweep medians of {args.repeats}): full transient "
          f"{both[False]:.2f} s, settled {both[True]:.2f} s ({both[False] / both[True]:.1f}x)")
    for (load, settle), values in sorted(samples.items()):
        print(f"      {load:<5} {'settled' if settle else 'full   '}: "
              + ", ".join(f"{v:.2f}" for v in values) + " s")
    if args.evidence:
        for load in ("light", "heavy"):
            p = LOADS[load]
            studies = {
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
                runs = {settle: sweep(args.fmu, params, "xi", progress=False, settle=settle,
                                      **s)["records"] for settle in (True, False)}
                failures += compare(f"{load}: {name}", runs[True], runs[False],
                                    check_lambda=False)
    print(f"   {failures} failing point(s)")
    footer()
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
