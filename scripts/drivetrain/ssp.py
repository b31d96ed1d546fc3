"""SSP systems (``target/fmu/ssp/*.ssp``) from the command line and from Python.

Commands (``gearpair drivetrain COMMAND --help``; ``python -m drivetrain.ssp`` is the same)::

    run SSP [--master fmpy|libcosim|ecos] [--stop S] [--step H] [-o F.json] [--csv F] [--png F]
        one run: every output of every component at every communication point (JSON envelope,
        CSV), the overview figure (PNG) and the summary (steady state, energy balance) on stdout
    example SSP [--png F] [--master M]
        the example: the default experiment, the summary and the figure (default
        docs/drivetrain/<system>.png under the current directory)
    compare SSP [--stop S] [--step H]
        the three masters: largest differences of the state outputs, seconds each (Markdown)
    early-return SSP [--png F] [--stop S]
        FMI 3.0 FMUs with a fixed step against early return at contact changes (Markdown)
    startup [--duration S] [--master M] [--csv F] [--png F] ...
        Motor -> GearPairTorsional -> load without an SSP (:mod:`drivetrain.example`)

In Python: :func:`drivetrain.ssd.load` reads the system, :func:`drivetrain.ssp_masters.run`
runs it and returns a :class:`~drivetrain.ssp_masters.Run` (its ``result``: ``time`` and
``"component.variable"`` arrays).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from . import ssp_masters
from .master import Result, result_meta
from .ssd import SspError, SystemStructure, load
from .ssp_masters import MASTERS, MasterUnavailable, Run, run

__all__ = ["load", "run", "compare", "Run", "MASTERS", "main"]


def relative_difference(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| over max |b| (0 when both are 0)."""
    scale = float(np.max(np.abs(b)))
    return float(np.max(np.abs(a - b))) / scale if scale > 0 else float(np.max(np.abs(a)))


#: the columns of the comparison: (label, run compared, run compared with)
COMPARISONS = (("libcosim vs fmpy", "libcosim", "fmpy"), ("Ecos vs fmpy", "ecos", "fmpy"),
               ("Ecos vs fmpy with t += H", "ecos", "fmpy t+=H"))


def compare(system: SystemStructure, stop: float | None = None,
            step: float | None = None) -> tuple[dict[str, Run], dict[str, dict[str, float]]]:
    """Every master on the system, and the fmpy master with Ecos's running-sum time; per
    comparison (:data:`COMPARISONS`) the largest relative difference of each state output
    (over its max |value|)."""
    runs = {m: run(system, m, stop, step) for m in MASTERS}
    started = time.perf_counter()
    twin = ssp_masters.run_fmpy(system, stop, step, running_time=True)
    runs["fmpy t+=H"] = Run(twin, time.perf_counter() - started, "fmpy")
    differences = {label: {p: relative_difference(runs[a].result[p], runs[b].result[p])
                           for p in ssp_masters.state_outputs(system)}
                   for label, a, b in COMPARISONS}
    return runs, differences


def comparison_table(system: SystemStructure, runs: dict[str, Run],
                     differences: dict[str, dict[str, float]]) -> str:
    """Markdown: the run time of each master, and per component the largest difference of its
    state outputs in each comparison."""
    labels = [label for label, _, _ in COMPARISONS]
    lines = [f"| {system.name}: largest difference / max value | " + " | ".join(labels) + " |",
             "|---|" + "---|" * len(labels)]
    for component in system.components:
        ports = [p for p in ssp_masters.state_outputs(system) if p.startswith(component + ".")]
        if not ports:
            continue
        cells = []
        for label in labels:
            port = max(ports, key=lambda p: differences[label][p])
            cells.append(f"{differences[label][port]:.1e} ({port.partition('.')[2]})")
        lines.append(f"| {component} | " + " | ".join(cells) + " |")
    times = ", ".join(f"{m} {runs[m].seconds:.2f} s" for m in MASTERS)
    return "\n".join(lines) + f"\n\nrun time: {times}"


def _print_summary(system: SystemStructure, result: Result, master: str) -> None:
    from .ssp_example import summary
    for key, value in summary(system, result, energy=master != "ecos").items():
        print(f"{key:40s} {value:.9g}")
    if master == "ecos":
        print("(no energy balance: Ecos records the feedthrough torques after its transfer, not "
              "the values held over the steps)")


def _run(args: argparse.Namespace) -> int:
    system = load(args.ssp)
    outcome = run(system, args.master, args.stop, args.step)
    print(f"{system.name}: {len(outcome.result.time)} communication points with {args.master} "
          f"in {outcome.seconds:.2f} s")
    if args.out:
        stop, step, _ = ssp_masters.experiment(system, args.stop, args.step)
        meta = result_meta("drivetrain run", system.path, system.models(),
                           {f"{c}.{k}": v for c, values in system.start_values().items()
                            for k, v in values.items()},
                           system=system.name, master=args.master, stop=stop, step=step,
                           seconds=round(outcome.seconds, 3))
        outcome.result.to_json(args.out, meta)
        print(f"wrote {args.out}")
    if args.csv:
        outcome.result.to_csv(args.csv)
        print(f"wrote {args.csv}")
    if args.png:
        from .ssp_example import plot
        plot(system, outcome.result, args.png)
        print(f"wrote {args.png}")
    _print_summary(system, outcome.result, args.master)
    return 0


def _example(args: argparse.Namespace) -> int:
    from .ssp_example import plot
    system = load(args.ssp)
    outcome = run(system, args.master)
    png = Path(args.png or Path("docs", "drivetrain", f"{system.name}.png"))
    png.parent.mkdir(parents=True, exist_ok=True)
    plot(system, outcome.result, png)
    print(f"{system.name} with {args.master}: {outcome.seconds:.2f} s; wrote {png}")
    _print_summary(system, outcome.result, args.master)
    return 0


def _compare(args: argparse.Namespace) -> int:
    system = load(args.ssp)
    runs, differences = compare(system, args.stop, args.step)
    print(comparison_table(system, runs, differences))
    return 0


def _early_return(args: argparse.Namespace) -> int:
    from .early_return import early_return_study, markdown_table, plot
    study = early_return_study(args.ssp, stop=args.stop)
    print(markdown_table(study))
    if args.png:
        plot(study, args.png)
        print(f"wrote {args.png}")
    return 0


#: the errors that are bad input (a missing file, an unloadable master, a bad step): one line
ERRORS = (SspError, MasterUnavailable, ValueError, FileNotFoundError)


def add_subcommands(p: argparse.ArgumentParser) -> None:
    """The subcommands run, example, compare, early-return and startup under ``p``; each sets
    ``handler`` (called with the parsed arguments)."""
    from . import example

    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    r = sub.add_parser("run", help="run an SSP with one master: every output of every "
                       "component at every communication point, the figure and the summary")
    r.add_argument("ssp", help=".ssp archive or directory with SystemStructure.ssd")
    r.add_argument("--master", choices=MASTERS, default="fmpy")
    r.add_argument("--stop", type=float, help="stop time [s] (default: the SSD's)")
    r.add_argument("--step", type=float, help="communication step [s] (default: the SSD's "
                   "osp:FixedStepAlgorithm baseStepSize)")
    r.add_argument("-o", "--out", help="write the result envelope (JSON: meta and one record "
                   "per communication point)")
    r.add_argument("--csv", help="write every output at every communication point")
    r.add_argument("--png", help="write the overview figure")
    r.set_defaults(handler=_run)
    e = sub.add_parser("example", help="the example figure and summary of a system")
    e.add_argument("ssp")
    e.add_argument("--master", choices=MASTERS, default="libcosim")
    e.add_argument("--png", help="default docs/drivetrain/<system>.png under the current "
                   "directory")
    e.set_defaults(handler=_example)
    c = sub.add_parser("compare", help="the three masters against each other")
    c.add_argument("ssp")
    c.add_argument("--stop", type=float)
    c.add_argument("--step", type=float)
    c.set_defaults(handler=_compare)
    q = sub.add_parser("early-return", help="FMI 3.0: fixed step against early return")
    q.add_argument("ssp")
    q.add_argument("--stop", type=float, default=0.05, help="simulated time from the steady "
                   "state [s] (default 0.05; measured after 0.02)")
    q.add_argument("--png", help="write the figure")
    q.set_defaults(handler=_early_return)
    s = sub.add_parser("startup", help="Motor -> GearPairTorsional -> load without an SSP: a "
                       "start-up under load with any master (CSV, PNG, summary)",
                       description=example.__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    example.add_arguments(s)
    s.set_defaults(handler=example.run)


def parser(prog: str = "python -m drivetrain.ssp") -> argparse.ArgumentParser:
    """The command line (module docstring); ``gearpair drivetrain`` is the same."""
    p = argparse.ArgumentParser(prog=prog, description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_subcommands(p)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """The command line; bad input is one line on stderr and exit status 2."""
    args = parser().parse_args(argv)
    try:
        status: int = args.handler(args)
        return status
    except ERRORS as e:
        print(f"drivetrain.ssp: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
