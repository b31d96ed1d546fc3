"""``gearpair reproduce``: the paper's analyses, figures and REPRODUCTION.md."""

from __future__ import annotations

import argparse
import json
import os
import sys

from . import Command
from .common import add_fmu, add_parallel, add_periods, count, progress, require_fmu


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_fmu(p)
    p.add_argument("--out", default="results", help="results directory")
    p.add_argument("--n", type=count(2), default=401, help="xi values per main sweep (>= 400)")
    p.add_argument("--n-extra", type=count(2), default=201,
                   help="xi values for the initial-condition and phase sweeps")
    add_periods(p, 2000, 256, 500)
    p.add_argument("--no-extra", action="store_true",
                   help="skip continuation, initial-condition and phase sweeps")
    add_parallel(p)


def run(args: argparse.Namespace) -> int:
    from ..reproduce import reproduce

    fmu = require_fmu(args)
    if args.n < 400:
        print(f"note: --n {args.n} is below the paper's resolution (400)", file=sys.stderr)
    info = reproduce(fmu, args.out, n_xi=args.n, n_xi_extra=args.n_extra,
                     transient=args.transient, keep=args.keep,
                     transient_cont=args.transient_cont, workers=args.workers,
                     scheduler=args.scheduler, progress=progress(args), extra=not args.no_extra,
                     settle=not args.full_transient)
    print(json.dumps(info["timing_seconds"]))
    print(f"wrote {os.path.join(args.out, 'REPRODUCTION.md')}")
    return 0


COMMAND = Command("the paper's analyses, figures and results/REPRODUCTION.md", add_arguments,
                  run)
