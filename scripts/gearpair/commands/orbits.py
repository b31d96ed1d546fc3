"""``gearpair orbits``: periodic orbits, stable and unstable, continued in xi or omega."""

from __future__ import annotations

import argparse
import os
from typing import Any

from . import Command
from .common import (
    STUDY_XI,
    UsageError,
    add_model,
    add_out,
    add_parallel,
    add_periods,
    check_range,
    count,
    model_params,
    number,
    out_prefix,
    parse_ics,
    progress,
    write_study,
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from .. import continuation as C
    from .. import orbits as orb

    add_model(p)
    p.add_argument("--param", default="xi", choices=sorted(orb.DEFAULT_RANGES),
                   help="the branch parameter (omega is a fixed FMU parameter: every "
                        "evaluation re-initialises the instance, as every shooting run does "
                        "anyway)")
    p.add_argument("--xi", type=number, default=None,
                   help="damping ratio when omega is the parameter (default: 0.11 light, "
                        "0.032 heavy)")
    p.add_argument("--range", nargs=2, type=number, default=None, metavar=("LO", "HI"),
                   help="parameter range (default: xi 0.01 0.2, omega 0.3 2.0)")
    p.add_argument("--period", type=count(1), action="append", default=None, metavar="N",
                   help="only seeds of period N (repeatable; default: every period up to "
                        "--max-period)")
    p.add_argument("--max-period", type=count(1), default=C.DEFAULT_MAX_PERIOD,
                   help="longest period followed (seeds and period doublings)")
    p.add_argument("--no-doubling", action="store_true",
                   help="do not switch to the doubled branch at period doublings")
    p.add_argument("--no-halving", action="store_true",
                   help="no period-halving guesses (midpoints of a sweep's period-2m orbit "
                        "as seeds of the unstable period-m orbit)")
    p.add_argument("--seed", action="append", default=None, metavar="VALUE,X0,V0,N",
                   help="an extra starting guess: period-N orbit near (X0, V0) at t = 0 at "
                        "this parameter value (repeatable)")
    p.add_argument("--from-sweep", default=None, metavar="JSON",
                   help="seeds and background from a 'gearpair sweep -o' JSON of the same "
                        "parameter instead of running a sweep")
    p.add_argument("--n", type=count(1), default=orb.DEFAULT_SWEEP_N,
                   help="values of the brute-force sweep")
    p.add_argument("--ic", default="0,0",
                   help="initial condition(s) of the brute-force sweep 'x0,v0;x0,v0' or "
                        "'grid:xmin:xmax:nx:vmin:vmax:nv'")
    add_periods(p, orb.DEFAULT_TRANSIENT, orb.DEFAULT_KEEP)
    p.add_argument("--ds", type=number, default=C.DEFAULT_DS,
                   help="first continuation step (arclength in x, v and the parameter divided "
                        "by half its range)")
    p.add_argument("--ds-max", type=number, default=C.DEFAULT_DS_MAX,
                   help="largest continuation step")
    p.add_argument("--max-points", type=count(2), default=C.DEFAULT_MAX_POINTS,
                   help="points per branch at most")
    p.add_argument("--max-multiplier", type=number, default=C.DEFAULT_MAX_MULTIPLIER,
                   help="a branch ends where its largest |multiplier| exceeds this")
    p.add_argument("--zoom", nargs=2, type=number, default=None, metavar=("LO", "HI"),
                   help="also write PREFIX-zoom.png over this parameter interval, with an "
                        "extra sweep of 61 values there (continuation up and down for xi: "
                        "the coexisting attractors)")
    add_parallel(p)
    add_out(p, "results/orbits-LOAD-PARAM")


def _sweep_file(path: str, name: str) -> dict[str, Any]:
    """A ``gearpair sweep -o`` result with records of ``name``."""
    from ..output import load

    try:
        result = load(path)
    except (OSError, ValueError) as e:
        raise UsageError(f"cannot read the sweep {path}: {type(e).__name__}: {e}") from None
    if not any(isinstance(r, dict) and r.get("param") == name for r in result["records"]):
        raise UsageError(f"the sweep {path} has no records of {name}")
    return result


def run(args: argparse.Namespace) -> int:
    from .. import figures
    from .. import orbits as orb
    from ..output import write_csv

    params = model_params(args)
    name = args.param
    if name == "omega":
        params.setdefault("xi", STUDY_XI[args.load])
    check_range("--range", args.range)
    lo, hi = args.range or orb.DEFAULT_RANGES[name]
    if args.zoom is not None:
        check_range("--zoom", args.zoom)
    for opt, v in (("--ds", args.ds), ("--ds-max", args.ds_max),
                   ("--max-multiplier", args.max_multiplier)):
        if not v > 0:
            raise UsageError(f"{opt} must be positive, got {v:g}")
    if args.ds > args.ds_max:
        raise UsageError(f"--ds {args.ds:g} is above --ds-max {args.ds_max:g}")
    seeds = [orb.parse_seed(t) for t in args.seed or []]
    sweep_result = _sweep_file(args.from_sweep, name) if args.from_sweep else None
    ics = parse_ics(args.ic)
    res = orb.periodic_orbits(
        args.fmu, params, name, (lo, hi), sweep_result=sweep_result, n_sweep=args.n, ics=ics,
        transient=args.transient, keep=args.keep, settle=not args.full_transient,
        zoom=args.zoom, seeds=seeds, periods=args.period, halving=not args.no_halving,
        max_period=args.max_period, doubling=not args.no_doubling, ds=args.ds,
        ds_max=args.ds_max, max_points=args.max_points, max_multiplier=args.max_multiplier,
        workers=args.workers, scheduler=args.scheduler, progress=progress(args))
    prefix = out_prefix(args, os.path.join("results", f"orbits-{args.load}-{name}"))
    written = write_study(prefix, res, orb.CSV_COLUMNS, res["records"])
    written.append(write_csv(prefix + "-events.csv", orb.event_rows(res), orb.EVENT_COLUMNS))
    sw = res["sweep"]["meta"]
    how = (f"brute-force sweep (grey dots): {len(res['sweep']['records'])} records"
           + (f", {sw.get('transient')} transient + {sw.get('keep')} kept periods"
              if sw.get("transient") is not None else "")
           + (f", IC {ics[0]}" if len(ics) == 1 and not args.from_sweep else "")
           + (f", and {orb.DEFAULT_ZOOM_N} values in [{args.zoom[0]:g}, {args.zoom[1]:g}]"
              + (" by continuation up and down" if name != "omega" else "")
              if args.zoom is not None else ""))
    note = (f"Fixed: {figures.params_text(params, skip=(name,))}. Branches: fixed points of "
            f"P^n (Newton with the FMU's monodromy matrix, residual <= 1e-11) continued by "
            f"pseudo-arclength, period doublings switched to up to P{args.max_period}; "
            f"{how}. Lower panel: the multiplier of largest modulus (signed when real).")
    title = (f"Periodic orbits, {args.load} load (Fh = {params['Fh']:g}), continued in {name}: "
             f"stable solid, unstable dashed")
    figures.orbit_branches(res, prefix + ".png", title=title, note=note)
    written.append(prefix + ".png")
    if args.zoom is not None:
        figures.orbit_branches(res, prefix + "-zoom.png", title=title, note=note,
                               xlim=tuple(args.zoom))
        written.append(prefix + "-zoom.png")
    m = res["meta"]
    print(f"{len(res['branches'])} branches, {len(res['events'])} events in {m['seconds']} s "
          f"(sweep {m['seconds_sweep']} s, continuation {m['seconds_continuation']} s, "
          f"{m['evaluations']} FMU runs)")
    for line in orb.summary_lines(res):
        print(line)
    print("wrote " + ", ".join(written))
    return 0


COMMAND = Command(
    "periodic orbits, stable and unstable, continued in xi or omega: Floquet multipliers, "
    "period doublings, folds", add_arguments, run,
    description="periodic orbits, stable and unstable: shooting on the FMU's Poincaré map "
                "(monodromy from its state-transition matrix) and pseudo-arclength "
                "continuation in xi or omega with the Floquet multipliers, period doublings "
                "and folds located, over the brute-force diagram (the brute-force sweeps run "
                "on --workers or --scheduler, the continuation in this process)")
