"""``gearpair response``: omega swept up and down with continuation."""

from __future__ import annotations

import argparse
import os

import numpy as np

from . import Command
from .common import (
    STUDY_XI,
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
    from .. import response as R

    add_model(p)
    p.add_argument("--xi", type=number, default=None,
                   help="damping ratio (default: 0.11 light, 0.032 heavy)")
    p.add_argument("--range", nargs=2, type=number, default=list(R.DEFAULT_RANGE),
                   metavar=("LO", "HI"), help="omega range (default: 0.3 2.0)")
    p.add_argument("--n", type=count(1), default=R.DEFAULT_N, help="number of omega values")
    p.add_argument("--directions", default="updown", choices=["up", "down", "updown"],
                   help="which branches")
    p.add_argument("--ic", default="0,0", help="initial condition 'x0,v0' of each branch")
    add_periods(p, R.DEFAULT_TRANSIENT, R.DEFAULT_KEEP, R.DEFAULT_TRANSIENT_CONT)
    p.add_argument("--samples", type=count(1), default=R.DEFAULT_SAMPLES,
                   help="dense samples per period for the statistics (divides stepsPerPeriod)")
    add_parallel(p)
    add_out(p, "results/response-LOAD-xiXI")


def run(args: argparse.Namespace) -> int:
    from .. import figures
    from ..response import CSV_COLUMNS, csv_rows, frequency_response, summary

    params = model_params(args)
    xi = params.setdefault("xi", STUDY_XI[args.load])
    check_range("--range", args.range)
    ic = one_ic(args.ic)
    omegas = np.linspace(args.range[0], args.range[1], args.n)
    dirs = ("up", "down") if args.directions == "updown" else (args.directions,)
    res = frequency_response(args.fmu, params, omegas, dirs, ic, args.transient,
                             args.transient_cont, args.keep, args.samples, args.workers,
                             args.scheduler, progress(args))
    res["summary"] = summary(res["records"])
    prefix = out_prefix(args, os.path.join("results", f"response-{args.load}-xi{xi:g}"))
    write_study(prefix, res, CSV_COLUMNS, csv_rows(res))
    figures.frequency_response(res, prefix + ".png",
                               title=f"Frequency response, {args.load} load "
                                     f"(Fh = {params['Fh']:g}), xi = {xi:g}: sweep up (red) "
                                     f"and down (blue)")
    sm = res["summary"]
    print(f"{len(res['records'])} points in {res['meta']['seconds']} s; largest DTE "
          f"peak-to-peak {sm['max_x_pp']:.4f}; up and down differ at "
          f"{len(sm['hysteresis_omegas'])} omega values"
          + (f" ({sm['hysteresis_omegas'][0]:.3f}–{sm['hysteresis_omegas'][-1]:.3f})"
             if sm["hysteresis_omegas"] else ""))
    for r in (r for r in res["records"] if abs(r["omega"] - 1.0) < 1e-9):
        print(f"omega = 1, {r['mode']}: {r['class']}, {r['impact']}, x_pp {r['x_pp']:.4f}")
    print(f"wrote {prefix}.json, {prefix}.csv, {prefix}.png")
    return 0


COMMAND = Command("frequency response: omega swept up and down with continuation "
                  "(DTE, dynamic factor, class, impact type)", add_arguments, run)
