"""``gearpair sweep``: one parameter swept, a bifurcation diagram with Lyapunov exponents."""

from __future__ import annotations

import argparse

import numpy as np

from . import Command
from .common import (
    UsageError,
    add_model,
    add_parallel,
    add_periods,
    check_range,
    count,
    model_params,
    number,
    parse_ics,
    progress,
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_model(p)
    add_periods(p, 2000, 256, 500)
    add_parallel(p)
    p.add_argument("--param", default="xi", choices=["xi", "Fh", "eps", "Fm", "b"],
                   help="the swept (tunable) parameter")
    p.add_argument("--xi", type=number, default=None,
                   help="xi when another parameter is swept (default 0.05)")
    p.add_argument("--range", nargs=2, type=number, default=None, metavar=("LO", "HI"),
                   help="parameter range (default 0.01 0.2 for xi; required for the others)")
    p.add_argument("--n", type=count(1), default=401, help="number of values")
    p.add_argument("--mode", default="fixed", choices=["fixed", "up", "down", "updown", "ics"],
                   help="fixed IC, continuation up/down/both, or several ICs")
    p.add_argument("--ic", default="0,0", help="initial condition(s) 'x0,v0;x0,v0' or "
                                               "'grid:xmin:xmax:nx:vmin:vmax:nv'")
    p.add_argument("-o", "--out", default=None, help="JSON file (default: summary only)")
    p.add_argument("--csv", default=None, help="CSV file, one row per record")
    p.add_argument("--png", default=None, help="bifurcation diagram PNG")


def run(args: argparse.Namespace) -> int:
    from ..figures import bifurcation, params_text
    from ..output import write_csv, write_json
    from ..report import fmt_runs, runs
    from ..sweep import CSV_COLUMNS, csv_rows, sweep, validate

    params = model_params(args)
    if args.range is None and args.param != "xi":
        raise UsageError(f"--range LO HI is required when --param is {args.param}")
    check_range("--range", args.range)
    lo, hi = args.range or (0.01, 0.2)
    values = np.linspace(lo, hi, args.n)
    ics = parse_ics(args.ic)
    validate(args.fmu, params, args.param, values, ics)
    res = sweep(args.fmu, params, args.param, values, mode=args.mode, ics=ics,
                transient=args.transient, keep=args.keep, transient_cont=args.transient_cont,
                workers=args.workers, scheduler=args.scheduler, progress=progress(args),
                settle=not args.full_transient)
    if args.out:
        write_json(args.out, res)
    if args.csv:
        write_csv(args.csv, csv_rows(res), CSV_COLUMNS)
    if args.png:
        bifurcation(res["records"], args.png,
                    title=f"{args.load} load, {args.mode}, {args.param} swept",
                    note=f"Fixed: {params_text(params, skip=(args.param,))}; "
                         f"{args.transient} transient + {args.keep} kept periods per value; "
                         f"IC {ics[0] if len(ics) == 1 else f'{len(ics)} ICs'}.")
    print(f"{len(res['records'])} records in {res['meta']['seconds']} s")
    for mode in sorted({r["mode"] for r in res["records"]}):
        print(f"{mode}: " + fmt_runs(runs([r for r in res["records"] if r["mode"] == mode])))
    return 0


COMMAND = Command("sweep one parameter: bifurcation diagram with Lyapunov exponents",
                  add_arguments, run)
