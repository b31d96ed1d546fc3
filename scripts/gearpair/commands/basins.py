"""``gearpair basins``: basins of attraction on a grid of initial conditions."""

from __future__ import annotations

import argparse
import os

from . import Command
from .common import (
    STUDY_XI,
    add_model,
    add_out,
    add_parallel,
    check_range,
    count,
    model_params,
    number,
    out_prefix,
    progress,
    write_study,
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from .. import basins as B

    add_model(p)
    p.add_argument("--xi", type=number, default=None,
                   help="damping ratio (default: 0.11 light, 0.032 heavy)")
    p.add_argument("--x-range", nargs=2, type=number, default=list(B.DEFAULT_X_RANGE),
                   metavar=("LO", "HI"), help="x0 range (default: -2 2)")
    p.add_argument("--v-range", nargs=2, type=number, default=list(B.DEFAULT_V_RANGE),
                   metavar=("LO", "HI"), help="v0 range (default: -2 2)")
    p.add_argument("--grid", type=count(1), default=B.DEFAULT_GRID,
                   help="grid points per axis")
    p.add_argument("--chunk", type=count(1), default=B.DEFAULT_CHUNK,
                   help="periods between convergence checks")
    p.add_argument("--window", type=count(8), default=B.DEFAULT_WINDOW,
                   help="Poincaré points tested for convergence and classified")
    p.add_argument("--max-periods", type=count(8), default=B.DEFAULT_MAX_PERIODS,
                   help="periods at most per initial condition")
    p.add_argument("--conv-atol", type=number, default=B.DEFAULT_CONV_ATOL,
                   help="converged when every n-return of the window closes to this")
    p.add_argument("--match-tol", type=number, default=B.DEFAULT_MATCH_TOL,
                   help="periodic attractors are the same when their points agree to this")
    add_parallel(p)
    add_out(p, "results/basins-LOAD-xiXI")


def run(args: argparse.Namespace) -> int:
    from .. import figures
    from ..basins import CSV_COLUMNS, basins, csv_rows, describe

    params = model_params(args)
    xi = params.setdefault("xi", STUDY_XI[args.load])
    check_range("--x-range", args.x_range)
    check_range("--v-range", args.v_range)
    res = basins(args.fmu, params, args.x_range, args.v_range, args.grid, args.grid,
                 args.chunk, args.window, args.max_periods, args.conv_atol, args.match_tol,
                 args.workers, args.scheduler, progress(args))
    prefix = out_prefix(args, os.path.join("results", f"basins-{args.load}-xi{xi:g}"))
    write_study(prefix, res, CSV_COLUMNS, csv_rows(res))
    figures.basins(res, prefix + ".png",
                   title=f"Basins of attraction, {args.load} load (Fh = {params['Fh']:g}), "
                         f"xi = {xi:g}")
    print(f"{len(res['records'])} initial conditions in {res['meta']['seconds']} s")
    print(describe(res))
    print(f"wrote {prefix}.json, {prefix}.csv, {prefix}.png")
    return 0


COMMAND = Command("basins of attraction: a grid of initial conditions coloured by the "
                  "attractor reached", add_arguments, run)
