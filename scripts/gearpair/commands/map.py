"""``gearpair map``: motion class and largest Lyapunov exponent over two parameters."""

from __future__ import annotations

import argparse
import os

import numpy as np

from . import Command
from .common import (
    UsageError,
    add_model,
    add_out,
    add_parallel,
    add_periods,
    check_range,
    count,
    model_params,
    number,
    one_ic,
    out_prefix,
    progress,
    write_study,
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from .. import maps as M

    add_model(p)
    p.add_argument("--x", default="xi", choices=sorted(M.DEFAULT_RANGES),
                   help="parameter on the horizontal axis")
    p.add_argument("--y", default="omega", choices=sorted(M.DEFAULT_RANGES),
                   help="parameter on the vertical axis")
    p.add_argument("--x-range", nargs=2, type=number, default=None, metavar=("LO", "HI"),
                   help="range of --x (default: xi 0.01 0.2, omega 0.3 2.0, Fh 0.05 0.4, ...)")
    p.add_argument("--y-range", nargs=2, type=number, default=None, metavar=("LO", "HI"),
                   help="range of --y (defaults as --x-range)")
    p.add_argument("--nx", type=count(1), default=M.DEFAULT_N, help="values of --x")
    p.add_argument("--ny", type=count(1), default=M.DEFAULT_N, help="values of --y")
    p.add_argument("--xi", type=number, default=None,
                   help="xi when it is not an axis (default 0.05)")
    p.add_argument("--ic", default="0,0", help="initial condition 'x0,v0' of every point")
    add_periods(p, M.DEFAULT_TRANSIENT, M.DEFAULT_KEEP)
    add_parallel(p)
    add_out(p, "results/map-LOAD-X-Y")


def run(args: argparse.Namespace) -> int:
    from .. import figures
    from ..classify import class_order
    from ..driver import LOADS
    from ..maps import CSV_COLUMNS, DEFAULT_RANGES, csv_rows, shares, two_parameter_map

    params = model_params(args)
    if args.x == args.y:
        raise UsageError("--x and --y must be different parameters")
    rng: dict[str, tuple[float, float]] = {}
    for axis, name, given in (("x", args.x, args.x_range), ("y", args.y, args.y_range)):
        if given is None and name not in DEFAULT_RANGES:
            raise UsageError(f"--{axis}-range LO HI is required for {name}")
        check_range(f"--{axis}-range", given)
        lo, hi = given or DEFAULT_RANGES[name]
        rng[axis] = (float(lo), float(hi))
    xs = np.linspace(*rng["x"], args.nx)
    ys = np.linspace(*rng["y"], args.ny)
    ic = one_ic(args.ic)
    res = two_parameter_map(args.fmu, params, args.x, xs, args.y, ys, ic, args.transient,
                            args.keep, args.workers, args.scheduler, progress(args),
                            settle=not args.full_transient)
    prefix = out_prefix(args, os.path.join("results", f"map-{args.load}-{args.x}-{args.y}"))
    write_study(prefix, res, CSV_COLUMNS, csv_rows(res))
    lines = [("omega", 1.0, "omega = 1 (the paper)"),
             ("Fh", float(LOADS["light"]["Fh"]), "light load Fh = 0.3"),
             ("Fh", float(LOADS["heavy"]["Fh"]), "heavy load Fh = 0.1")]
    figures.parameter_map(res, prefix + ".png",
                          title=f"Motion class and largest Lyapunov exponent over "
                                f"{args.x} and {args.y} ({args.load} load base case, "
                                f"Fh = {params['Fh']:g} unless an axis)",
                          paper_lines=lines)
    sh = shares(res)
    big = {k: v for k, v in sh.items() if v >= 0.005}
    rest = 1 - sum(big.values())
    print(f"{len(res['records'])} points in {res['meta']['seconds']} s; "
          + ", ".join(f"{k} {v * 100:.1f} %" for k, v in
                      sorted(big.items(), key=lambda kv: class_order(kv[0])))
          + (f", {len(sh) - len(big)} other classes {rest * 100:.1f} %" if rest > 0 else ""))
    print(f"wrote {prefix}.json, {prefix}.csv, {prefix}.png")
    return 0


COMMAND = Command("two-parameter map: motion class and largest Lyapunov exponent",
                  add_arguments, run)
