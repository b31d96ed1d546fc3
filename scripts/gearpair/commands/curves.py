"""``gearpair curves``: bifurcation curves in two parameters (period doublings, folds, grazings)."""

from __future__ import annotations

import argparse
import os

from . import Command
from .common import (
    STUDY_XI,
    UsageError,
    add_model,
    add_out,
    add_parallel,
    check_range,
    count,
    model_params,
    number,
    out_prefix,
    parse_ics,
    progress,
)

#: the parameters a curve can be continued in
PARAMETERS = ("xi", "omega", "Fh", "Fm", "eps", "b")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``gearpair curves`` (the model options shared by every subcommand)."""
    from .. import orbits as orb
    from ..curves import (
        CURVE_KINDS,
        DEFAULT_DS,
        DEFAULT_DS_MAX,
        DEFAULT_MAX_PERIOD,
        DEFAULT_MAX_POINTS,
    )

    add_model(parser)
    parser.add_argument("--xi", type=number, default=None,
                        help="damping ratio when it is not one of the two parameters "
                             "(default: 0.11 light, 0.032 heavy)")
    parser.add_argument("--param", required=True, choices=PARAMETERS,
                        help="P: the parameter of the one-parameter study that locates the "
                             "seeds (horizontal axis)")
    parser.add_argument("--range", nargs=2, type=number, default=None,
                        metavar=("LO", "HI"),
                        help="range of P (default: xi 0.01 0.2, omega 0.3 2.0)")
    parser.add_argument("--param2", required=True, choices=PARAMETERS,
                        help="Q: the second parameter (vertical axis); its base value (the "
                             "load case, --xi, --Fh, ... or --set) must lie in --range2")
    parser.add_argument("--range2", nargs=2, type=number, required=True,
                        metavar=("LO", "HI"), help="range of Q")
    parser.add_argument("--at", type=number, action="append", default=None,
                        metavar="Q",
                        help="run the one-parameter study also at this value of Q (repeatable): "
                             "seeds of curves that do not reach the base value")
    parser.add_argument("--max-period", type=count(1), default=DEFAULT_MAX_PERIOD,
                        help="longest period whose bifurcations are continued")
    parser.add_argument("--kind", action="append", default=None, choices=CURVE_KINDS,
                        help="only curves of this kind (repeatable; default: all three)")
    parser.add_argument("--seed", action="append", default=None, metavar="VALUE,X0,V0,N",
                        help="an extra starting guess of the one-parameter study: a "
                             "period-N orbit near (X0, V0) at t = 0 at P = VALUE (repeatable)")
    parser.add_argument("--n", type=count(1), default=orb.DEFAULT_SWEEP_N,
                        help="values of the one-parameter study's brute-force sweep")
    parser.add_argument("--ic", default="0,0",
                        help="initial condition(s) of that sweep 'x0,v0;x0,v0'")
    parser.add_argument("--ds", type=number, default=DEFAULT_DS,
                        help="first step (arclength in x, v and both parameters divided by "
                             "half their ranges)")
    parser.add_argument("--ds-max", type=number, default=DEFAULT_DS_MAX,
                        help="largest step")
    parser.add_argument("--max-points", type=count(2), default=DEFAULT_MAX_POINTS,
                        help="points per direction of a curve at most")
    parser.add_argument("--no-follow", action="store_true",
                        help="do not start curves at the codimension-2 points where a curve of "
                             "another kind passes (e.g. the grazing curve through a point where "
                             "a fold curve grazes)")
    parser.add_argument("--no-criticality", action="store_true",
                        help="skip the criticality of period doublings (no generalized period "
                             "doublings)")
    parser.add_argument("--zoom", nargs=4, type=number, default=None,
                        metavar=("PLO", "PHI", "QLO", "QHI"),
                        help="also write PREFIX-zoom.png over this part of the box")
    parser.add_argument("--map", default=None, metavar="MAP.json",
                        help="a 'gearpair map' result over the same two parameters to draw "
                             "the curves over")
    add_parallel(parser)
    add_out(parser, "results/curves-LOAD-P-Q")


def run(args: argparse.Namespace) -> int:
    """``gearpair curves``: the study, its files and a summary on stdout."""
    from .. import orbits as orb
    from ..curves import CURVE_KINDS, summary_lines, two_parameter_curves, write
    from ..figures import params_text
    from ..output import read_json

    p_name, q_name = args.param, args.param2
    if p_name == q_name:
        raise UsageError("--param and --param2 must be different parameters")
    params = model_params(args)
    params.setdefault("xi", STUDY_XI[args.load])     # the base xi when it is not P
    if args.range is None:
        if p_name not in orb.DEFAULT_RANGES:
            raise UsageError(f"--range LO HI is required when --param is {p_name}")
        args.range = list(orb.DEFAULT_RANGES[p_name])
    check_range("--range", args.range)
    check_range("--range2", args.range2)
    if args.zoom is not None:
        check_range("--zoom", args.zoom[:2])
        check_range("--zoom", args.zoom[2:])
    for opt, v in (("--ds", args.ds), ("--ds-max", args.ds_max)):
        if not v > 0:
            raise UsageError(f"{opt} must be positive, got {v:g}")
    if args.ds > args.ds_max:
        raise UsageError(f"--ds {args.ds:g} is above --ds-max {args.ds_max:g}")
    map_result = None
    if args.map:
        try:
            map_result = read_json(args.map)
            axes = {map_result["meta"]["x"], map_result["meta"]["y"]}
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise UsageError(f"cannot read the map {args.map}: {type(e).__name__}: "
                                 f"{e}") from None
        if axes != {p_name, q_name}:
            raise UsageError(f"the map {args.map} is over {' and '.join(sorted(axes))}, "
                                 f"not {p_name} and {q_name}")
    orbit_seeds = [orb.parse_seed(t) for t in args.seed or []]
    ics = parse_ics(args.ic)
    show_progress = progress(args)
    res = two_parameter_curves(args.fmu, params, p_name, args.range, q_name, args.range2,
                               max_period=args.max_period, at=args.at or (),
                               kinds=tuple(args.kind) if args.kind else CURVE_KINDS,
                               orbit_seeds=orbit_seeds, n_sweep=args.n, ics=ics,
                               ds=args.ds, ds_max=args.ds_max, max_points=args.max_points,
                               criticality=not args.no_criticality,
                               follow=not args.no_follow, workers=args.workers,
                               scheduler=args.scheduler, progress=show_progress)
    prefix = out_prefix(args, os.path.join("results",
                                               f"curves-{args.load}-{p_name}-{q_name}"))
    note = (f"Fixed: {params_text(res['meta']['params'], skip=(p_name, q_name))}. Curves: "
            f"P^n(y) = y with det(M − I) = 0 (fold), det(M + I) = 0 (period doubling) or an "
            f"extremum of x on ±b (grazing), M from the FMU's state-transition matrix, "
            f"continued by pseudo-arclength from the events of a one-parameter study in "
            f"{p_name} at {q_name} = "
            + ", ".join(f"{v:g}" for v in [res['meta']['base'][q_name]] + res['meta']['at'])
            + " (×).")
    title = (f"Bifurcation curves, {args.load} load: {p_name} × {q_name}"
             + (" over the map of motion classes" if map_result else ""))
    written = write(res, prefix, map_result, title=title, note=note, zoom=args.zoom)
    m = res["meta"]
    print(f"{len(m['curves'])} curves, {len(res['records'])} records in {m['seconds']} s "
          f"(one-parameter study {m['seconds_orbits']} s, curves {m['seconds_curves']} s, "
          f"{m['evaluations']} FMU runs)")
    for line in summary_lines(res):
        print(line)
    print("wrote " + ", ".join(written))
    return 0


COMMAND = Command(
    "bifurcation curves in two parameters: the period doublings, folds and grazings of a "
    "one-parameter study continued in (P, Q), with cusps and other codimension-2 points",
    add_arguments, run)
