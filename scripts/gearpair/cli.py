"""gearpair: analyses of the GearPair FMU (a spur-gear pair with backlash).

Subcommands (gearpair SUBCOMMAND --help: each one's options and defaults):

  sweep       bifurcation diagram: one parameter swept (fixed IC, continuation, several ICs)
  point       one parameter point in detail: class, exponent, four panels
  response    frequency response: omega swept up and down with continuation
  basins      basins of attraction on a grid of initial conditions
  map         motion class and Lyapunov exponent over two parameters
  reproduce   the paper's analyses, figures and results/REPRODUCTION.md
  report      regenerate REPRODUCTION.md from a results directory

Examples:

  gearpair sweep --load light --n 401 -o results/sweep-light.json --png results/b.png
  gearpair point --load heavy --xi 0.032 --png results/p.png
  gearpair response --load heavy --xi 0.032
  gearpair basins --load light --xi 0.11 --grid 101
  gearpair map --load light --x xi --y omega --nx 200 --ny 200 --scheduler tcp://host:8786
  gearpair orbits --load light --zoom 0.104 0.118
  gearpair curves --load light --param xi --range 0.09 0.13 --param2 Fh --range2 0.2 0.4
  gearpair reproduce --out results

Model parameters: --set name=value (repeatable) for any parameter of the FMU (xi, eps, b, Fm,
Fh, omega, phi, stepsPerPeriod, locateContacts); --load sets the paper's base case first.
Without installing the package: PYTHONPATH=scripts python -m gearpair ...
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

from .driver import LOADS, FMUError, InputError, default_fmu_path

PROG = "gearpair"
STUDY_XI = {"light": 0.11, "heavy": 0.032}      # coexisting attractors (REPRODUCTION.md)


class UsageError(InputError):
    """Bad command-line input: one line on stderr, exit code 2."""


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``gearpair sweep: error: ...``) and exit code 2."""

    def error(self, message):
        raise UsageError(f"{self.prog}: error: {message} (see {self.prog} --help)")


class Formatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """Descriptions kept as written; '(default: ...)' added where there is a real default."""

    def _get_help_string(self, action):
        h = action.help or ""
        if "%(default)" in h or action.default in (None, False, argparse.SUPPRESS) or \
                not action.option_strings or isinstance(action.default, list):
            return h
        return h + " (default: %(default)s)"


# ------------------------------------------------------------------------------------------
# argument types
def _count(lo: int = 1):
    def parse(text):
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if n < lo:
            raise argparse.ArgumentTypeError(f"{n} is below the minimum {lo}")
        return n
    return parse


def _number(text):
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def _assignment(text):
    name, sep, value = text.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise argparse.ArgumentTypeError(f"{text!r} is not name=value")
    return name.strip(), value.strip()


def parse_ics(text: str) -> list[tuple[float, float]]:
    """'x0,v0;x0,v0' or a grid 'grid:xmin:xmax:nx:vmin:vmax:nv'."""
    usage = ("expected 'x0,v0' or 'x0,v0;x0,v0;...' or 'grid:xmin:xmax:nx:vmin:vmax:nv'")
    try:
        if text.startswith("grid:"):
            a = text.split(":")[1:]
            if len(a) != 6:
                raise ValueError
            nx, nv = int(a[2]), int(a[5])
            if nx < 1 or nv < 1:
                raise ValueError
            xs = np.linspace(float(a[0]), float(a[1]), nx)
            vs = np.linspace(float(a[3]), float(a[4]), nv)
            out = [(float(x), float(v)) for x in xs for v in vs]
        else:
            out = []
            for item in text.split(";"):
                if not item.strip():
                    continue
                parts = item.split(",")
                if len(parts) != 2:
                    raise ValueError
                out.append((float(parts[0]), float(parts[1])))
        if not out or not all(math.isfinite(u) for ic in out for u in ic):
            raise ValueError
        return out
    except ValueError:
        raise UsageError(f"malformed --ic {text!r}: {usage}") from None


# ------------------------------------------------------------------------------------------
def _params(args) -> dict:
    """The paper's load case, then the named options, then --set name=value."""
    p = dict(LOADS[args.load])
    for name in ("xi", "eps", "b", "Fm", "Fh", "omega", "phi"):
        v = getattr(args, name, None)
        if v is not None:
            p[name] = v
    if getattr(args, "steps", None) is not None:
        p["stepsPerPeriod"] = args.steps
    if getattr(args, "plain_rk4", False):
        p["locateContacts"] = False
    for name, value in getattr(args, "set", None) or []:
        p[name] = value
    return p


def _model_params(fmu: str, params: dict) -> dict:
    """Names checked against the FMU's model description and typed (ParameterError if not)."""
    from .sweep import get_driver

    return get_driver(fmu).check_parameters(params)


def _common(sp, xi=True):
    sp.add_argument("--fmu", default=default_fmu_path(),
                    help="path of GearPair.fmu (or set GEARPAIR_FMU)")
    sp.add_argument("--load", choices=sorted(LOADS), default="light",
                    help="base parameters: light (Fh = 0.3) or heavy (Fh = 0.1), Fm = 0.1, "
                         "eps = 0.1, b = 0.5")
    for name, what in (("eps", "stiffness fluctuation"), ("b", "half backlash"),
                       ("Fm", "mean load"), ("Fh", "excitation amplitude (overrides --load)"),
                       ("omega", "mesh frequency ratio (default 1)"),
                       ("phi", "transmission-error phase (default 0)")):
        sp.add_argument(f"--{name}", type=_number, default=None, help=what)
    sp.add_argument("--set", action="append", type=_assignment, default=None,
                    metavar="NAME=VALUE",
                    help="any model parameter, e.g. --set stepsPerPeriod=400 --set "
                         "locateContacts=false (repeatable)")
    sp.add_argument("--steps", type=int, default=None,
                    help="stepsPerPeriod, RK4 sub-steps per mesh period (default 200)")
    sp.add_argument("--plain-rk4", action="store_true",
                    help="locateContacts=false: plain RK4 as in the paper")


def _periods(sp, transient, keep, cont=None):
    sp.add_argument("--transient", type=_count(0), default=transient,
                    help="transient periods dropped")
    sp.add_argument("--keep", type=_count(8), default=keep, help="kept periods")
    sp.add_argument("--full-transient", action="store_true",
                    help="run every transient to its end (by default a transient ends early "
                         "once the orbit repeats to 1e-6 of its size with a negative exponent: "
                         "the class does not change with more periods)")
    if cont is not None:
        sp.add_argument("--transient-cont", type=_count(0), default=cont,
                        help="periods dropped after each continuation step")


def _parallel(sp):
    sp.add_argument("--workers", type=_count(1), default=None,
                    help="local worker processes (default: all cores)")
    sp.add_argument("--scheduler", default=None,
                    help="Dask scheduler address, e.g. tcp://host:8786 (workers need the "
                         "package installed: pip install ./scripts)")
    sp.add_argument("--no-progress", action="store_true", help="no progress bar")


def _out(sp, what):
    sp.add_argument("-o", "--out", default=None, metavar="PREFIX",
                    help=f"write PREFIX.json, PREFIX.csv and PREFIX.png (default: {what})")


def build_parser() -> Parser:
    ap = Parser(prog=PROG, description=__doc__, formatter_class=Formatter)
    sub = ap.add_subparsers(dest="cmd", required=True, metavar="SUBCOMMAND")

    def add(name, help_):
        return sub.add_parser(name, help=help_, description=help_, formatter_class=Formatter)

    s = add("sweep", "sweep one parameter: bifurcation diagram with Lyapunov exponents")
    _common(s)
    _periods(s, 2000, 256, 500)
    _parallel(s)
    s.add_argument("--param", default="xi", choices=["xi", "Fh", "eps", "Fm", "b"],
                   help="the swept (tunable) parameter")
    s.add_argument("--xi", type=_number, default=None,
                   help="xi when another parameter is swept (default 0.05)")
    s.add_argument("--range", nargs=2, type=_number, default=None, metavar=("LO", "HI"),
                   help="parameter range (default 0.01 0.2 for xi; required for the others)")
    s.add_argument("--n", type=_count(1), default=401, help="number of values")
    s.add_argument("--mode", default="fixed", choices=["fixed", "up", "down", "updown", "ics"],
                   help="fixed IC, continuation up/down/both, or several ICs")
    s.add_argument("--ic", default="0,0", help="initial condition(s) 'x0,v0;x0,v0' or "
                                               "'grid:xmin:xmax:nx:vmin:vmax:nv'")
    s.add_argument("-o", "--out", default=None, help="JSON file (default: summary only)")
    s.add_argument("--csv", default=None, help="CSV file, one row per record")
    s.add_argument("--png", default=None, help="bifurcation diagram PNG")

    p = add("point", "one parameter point: class, exponent, time history, phase portrait, "
                     "spectrum, Poincaré section")
    _common(p)
    p.add_argument("--xi", type=_number, required=True, help="damping ratio")
    p.add_argument("--ic", default="0,0", help="initial condition 'x0,v0'")
    p.add_argument("--transient", type=_count(0), default=2000, help="transient periods dropped")
    p.add_argument("--keep", type=_count(8), default=1024,
                   help="kept periods (Poincaré section, exponent, spectrum)")
    p.add_argument("--png", default=None, help="four-panel PNG")
    p.add_argument("-o", "--out", default=None, help="JSON file")

    from . import basins as B
    from . import maps as M
    from . import response as R

    f = add("response", "frequency response: omega swept up and down with continuation "
                        "(DTE, dynamic factor, class, impact type)")
    _common(f)
    f.add_argument("--xi", type=_number, default=None,
                   help="damping ratio (default: 0.11 light, 0.032 heavy)")
    f.add_argument("--range", nargs=2, type=_number, default=list(R.DEFAULT_RANGE),
                   metavar=("LO", "HI"), help="omega range (default: 0.3 2.0)")
    f.add_argument("--n", type=_count(1), default=R.DEFAULT_N, help="number of omega values")
    f.add_argument("--directions", default="updown", choices=["up", "down", "updown"],
                   help="which branches")
    f.add_argument("--ic", default="0,0", help="initial condition 'x0,v0' of each branch")
    _periods(f, R.DEFAULT_TRANSIENT, R.DEFAULT_KEEP, R.DEFAULT_TRANSIENT_CONT)
    f.add_argument("--samples", type=_count(1), default=R.DEFAULT_SAMPLES,
                   help="dense samples per period for the statistics (divides stepsPerPeriod)")
    _parallel(f)
    _out(f, "results/response-LOAD-xiXI")

    b = add("basins", "basins of attraction: a grid of initial conditions coloured by the "
                      "attractor reached")
    _common(b)
    b.add_argument("--xi", type=_number, default=None,
                   help="damping ratio (default: 0.11 light, 0.032 heavy)")
    b.add_argument("--x-range", nargs=2, type=_number, default=list(B.DEFAULT_X_RANGE),
                   metavar=("LO", "HI"), help="x0 range (default: -2 2)")
    b.add_argument("--v-range", nargs=2, type=_number, default=list(B.DEFAULT_V_RANGE),
                   metavar=("LO", "HI"), help="v0 range (default: -2 2)")
    b.add_argument("--grid", type=_count(1), default=B.DEFAULT_GRID,
                   help="grid points per axis")
    b.add_argument("--chunk", type=_count(1), default=B.DEFAULT_CHUNK,
                   help="periods between convergence checks")
    b.add_argument("--window", type=_count(8), default=B.DEFAULT_WINDOW,
                   help="Poincaré points tested for convergence and classified")
    b.add_argument("--max-periods", type=_count(8), default=B.DEFAULT_MAX_PERIODS,
                   help="periods at most per initial condition")
    b.add_argument("--conv-atol", type=_number, default=B.DEFAULT_CONV_ATOL,
                   help="converged when every n-return of the window closes to this")
    b.add_argument("--match-tol", type=_number, default=B.DEFAULT_MATCH_TOL,
                   help="periodic attractors are the same when their points agree to this")
    _parallel(b)
    _out(b, "results/basins-LOAD-xiXI")

    m = add("map", "two-parameter map: motion class and largest Lyapunov exponent")
    _common(m)
    m.add_argument("--x", default="xi", choices=sorted(M.DEFAULT_RANGES),
                   help="parameter on the horizontal axis")
    m.add_argument("--y", default="omega", choices=sorted(M.DEFAULT_RANGES),
                   help="parameter on the vertical axis")
    m.add_argument("--x-range", nargs=2, type=_number, default=None, metavar=("LO", "HI"),
                   help="range of --x (default: xi 0.01 0.2, omega 0.3 2.0, Fh 0.05 0.4, ...)")
    m.add_argument("--y-range", nargs=2, type=_number, default=None, metavar=("LO", "HI"),
                   help="range of --y (defaults as --x-range)")
    m.add_argument("--nx", type=_count(1), default=M.DEFAULT_N, help="values of --x")
    m.add_argument("--ny", type=_count(1), default=M.DEFAULT_N, help="values of --y")
    m.add_argument("--xi", type=_number, default=None,
                   help="xi when it is not an axis (default 0.05)")
    m.add_argument("--ic", default="0,0", help="initial condition 'x0,v0' of every point")
    _periods(m, M.DEFAULT_TRANSIENT, M.DEFAULT_KEEP)
    _parallel(m)
    _out(m, "results/map-LOAD-X-Y")

    from . import continuation as C
    from . import orbits as orb

    o = add("orbits", "periodic orbits, stable and unstable: shooting on the FMU's Poincaré map "
                      "(monodromy from its state-transition matrix) and pseudo-arclength "
                      "continuation in xi or omega with the Floquet multipliers, period "
                      "doublings and folds located, over the brute-force diagram (the "
                      "brute-force sweeps run on --workers or --scheduler, the continuation in "
                      "this process)")
    _common(o)
    o.add_argument("--param", default="xi", choices=sorted(orb.DEFAULT_RANGES),
                   help="the branch parameter (omega is a fixed FMU parameter: every "
                        "evaluation re-initialises the instance, as every shooting run does "
                        "anyway)")
    o.add_argument("--xi", type=_number, default=None,
                   help="damping ratio when omega is the parameter (default: 0.11 light, "
                        "0.032 heavy)")
    o.add_argument("--range", nargs=2, type=_number, default=None, metavar=("LO", "HI"),
                   help="parameter range (default: xi 0.01 0.2, omega 0.3 2.0)")
    o.add_argument("--period", type=_count(1), action="append", default=None, metavar="N",
                   help="only seeds of period N (repeatable; default: every period up to "
                        "--max-period)")
    o.add_argument("--max-period", type=_count(1), default=C.DEFAULT_MAX_PERIOD,
                   help="longest period followed (seeds and period doublings)")
    o.add_argument("--no-doubling", action="store_true",
                   help="do not switch to the doubled branch at period doublings")
    o.add_argument("--no-halving", action="store_true",
                   help="no period-halving guesses (midpoints of a sweep's period-2m orbit "
                        "as seeds of the unstable period-m orbit)")
    o.add_argument("--seed", action="append", default=None, metavar="VALUE,X0,V0,N",
                   help="an extra starting guess: period-N orbit near (X0, V0) at t = 0 at "
                        "this parameter value (repeatable)")
    o.add_argument("--from-sweep", default=None, metavar="JSON",
                   help="seeds and background from a 'gearpair sweep -o' JSON of the same "
                        "parameter instead of running a sweep")
    o.add_argument("--n", type=_count(1), default=orb.DEFAULT_SWEEP_N,
                   help="values of the brute-force sweep")
    o.add_argument("--ic", default="0,0",
                   help="initial condition(s) of the brute-force sweep 'x0,v0;x0,v0' or "
                        "'grid:xmin:xmax:nx:vmin:vmax:nv'")
    _periods(o, orb.DEFAULT_TRANSIENT, orb.DEFAULT_KEEP)
    o.add_argument("--ds", type=_number, default=C.DEFAULT_DS,
                   help="first continuation step (arclength in x, v and the parameter divided "
                        "by half its range)")
    o.add_argument("--ds-max", type=_number, default=C.DEFAULT_DS_MAX,
                   help="largest continuation step")
    o.add_argument("--max-points", type=_count(2), default=C.DEFAULT_MAX_POINTS,
                   help="points per branch at most")
    o.add_argument("--max-multiplier", type=_number, default=C.DEFAULT_MAX_MULTIPLIER,
                   help="a branch ends where its largest |multiplier| exceeds this")
    o.add_argument("--zoom", nargs=2, type=_number, default=None, metavar=("LO", "HI"),
                   help="also write PREFIX-zoom.png over this parameter interval, with an "
                        "extra sweep of 61 values there (continuation up and down for xi: "
                        "the coexisting attractors)")
    _parallel(o)
    _out(o, "results/orbits-LOAD-PARAM")

    from . import curves as CU

    CU.add_arguments(add("curves", "bifurcation curves in two parameters: the period "
                                   "doublings, folds and grazings of a one-parameter study "
                                   "continued in (P, Q), with cusps and other codimension-2 "
                                   "points"))

    r = add("reproduce", "the paper's analyses, figures and REPRODUCTION.md")
    r.add_argument("--fmu", default=default_fmu_path(), help="path of GearPair.fmu")
    r.add_argument("--out", default="results", help="results directory")
    r.add_argument("--n", type=_count(2), default=401, help="xi values per main sweep (>= 400)")
    r.add_argument("--n-extra", type=_count(2), default=201,
                   help="xi values for the initial-condition and phase sweeps")
    _periods(r, 2000, 256, 500)
    r.add_argument("--no-extra", action="store_true",
                   help="skip continuation, initial-condition and phase sweeps")
    _parallel(r)

    rep = add("report", "regenerate REPRODUCTION.md from a results directory")
    rep.add_argument("--out", default="results", help="results directory")
    return ap


# ------------------------------------------------------------------------------------------
def _prefix(args, default):
    prefix = args.out or default
    os.makedirs(os.path.dirname(os.path.abspath(prefix)), exist_ok=True)
    return prefix


def _check_range(name, rng):
    if rng is not None and not rng[0] < rng[1]:
        raise UsageError(f"{name} needs LO < HI, got {rng[0]:g} {rng[1]:g}")


def _one_ic(text):
    ics = parse_ics(text)
    if len(ics) != 1:
        raise UsageError(f"--ic needs one initial condition 'x0,v0' here, got "
                         f"{len(ics)}")
    return ics[0]


def _run(args) -> int:
    from . import sweep as S

    if args.cmd == "report":
        from .report import write_report

        if not os.path.isdir(args.out):
            raise UsageError(f"no results directory {args.out} (run gearpair reproduce first)")

        rows = write_report(args.out)
        for cid, _, _, verdict, _ in rows:
            print(f"{cid:4s} {verdict}")
        return 0

    if not os.path.isfile(args.fmu):
        raise UsageError(f"FMU not found: {args.fmu} (build it with ./scripts/build-fmu, or pass "
                         "--fmu / set GEARPAIR_FMU)")
    progress = not getattr(args, "no_progress", False)

    if args.cmd == "reproduce":
        from .reproduce import reproduce

        if args.n < 400:
            print(f"note: --n {args.n} is below the paper's resolution (400)", file=sys.stderr)
        info = reproduce(args.fmu, args.out, n_xi=args.n, n_xi_extra=args.n_extra,
                         transient=args.transient, keep=args.keep,
                         transient_cont=args.transient_cont, workers=args.workers,
                         scheduler=args.scheduler, progress=progress, extra=not args.no_extra,
                         settle=not args.full_transient)
        print(json.dumps(info["timing_seconds"]))
        print(f"wrote {os.path.join(args.out, 'REPRODUCTION.md')}")
        return 0

    params = _model_params(args.fmu, _params(args))
    S.validate(args.fmu, params)                # the FMU's own checks, before any work

    if args.cmd == "sweep":
        if args.range is None and args.param != "xi":
            raise UsageError(f"--range LO HI is required when --param is "
                             f"{args.param}")
        _check_range("--range", args.range)
        lo, hi = args.range or (0.01, 0.2)
        values = np.linspace(lo, hi, args.n)
        ics = parse_ics(args.ic)
        S.validate(args.fmu, params, args.param, values, ics)
        res = S.sweep(args.fmu, params, args.param, values, mode=args.mode, ics=ics,
                      transient=args.transient, keep=args.keep,
                      transient_cont=args.transient_cont, workers=args.workers,
                      scheduler=args.scheduler, progress=progress,
                      settle=not args.full_transient)
        if args.out:
            from .output import write_json

            write_json(args.out, res)
        if args.csv:
            from .output import write_csv

            write_csv(args.csv, res["records"], ("mode", "param", "value", "class", "period",
                                                 "curves", "clusters", "lyapunov",
                                                 "lyapunov_stderr", "initial_condition"))
        if args.png:
            from .figures import bifurcation, params_text

            bifurcation(res["records"], args.png,
                        title=f"{args.load} load, {args.mode}, {args.param} swept",
                        note=f"Fixed: {params_text(params, skip=(args.param,))}; "
                             f"{args.transient} transient + {args.keep} kept periods per value; "
                             f"IC {ics[0] if len(ics) == 1 else f'{len(ics)} ICs'}.")
        from .report import fmt_runs, runs

        print(f"{len(res['records'])} records in {res['meta']['seconds']} s")
        for mode in sorted({r["mode"] for r in res["records"]}):
            print(f"{mode}: " + fmt_runs(runs([r for r in res["records"] if r["mode"] == mode])))
        return 0

    if args.cmd == "point":
        from .point import analyse_point, spectral_peaks

        x0, v0 = _one_ic(args.ic)
        pt = analyse_point(args.fmu, params, x0, v0, transient=args.transient,
                           poincare=args.keep)
        pt["spectral_peaks"] = spectral_peaks(pt["spectrum"]["f_over_omega"],
                                              pt["spectrum"]["amplitude"])
        extra = f" ({pt['curves']} closed curves)" if pt.get("curves") else ""
        print(f"xi = {args.xi}: {pt['class']}{extra}, lyapunov {pt['lyapunov']:+.5f} ± "
              f"{pt['lyapunov_stderr']:.5f}, clusters {pt['clusters']}, settle "
              f"{pt['settle_periods']}, spectral peaks {pt['spectral_peaks'][:10]}")
        if args.png:
            from .figures import four_panels, params_text

            four_panels(pt, args.png, title=f"{args.load} load, xi = {args.xi}, IC ({x0}, {v0})",
                        note=f"{params_text(params)}; {args.transient} transient periods, "
                             f"{args.keep} kept (all panels from the same kept periods).")
        if args.out:
            from .output import write_json

            write_json(args.out, pt)
        return 0

    if args.cmd == "response":
        from . import figures
        from .output import write_csv, write_json
        from .response import CSV_COLUMNS, frequency_response, summary

        xi = params.setdefault("xi", STUDY_XI[args.load])
        _check_range("--range", args.range)
        ic = _one_ic(args.ic)
        omegas = np.linspace(args.range[0], args.range[1], args.n)
        dirs = ("up", "down") if args.directions == "updown" else (args.directions,)
        res = frequency_response(args.fmu, params, omegas, dirs, ic, args.transient,
                                 args.transient_cont, args.keep, args.samples, args.workers,
                                 args.scheduler, progress)
        res["summary"] = summary(res["records"])
        prefix = _prefix(args, os.path.join("results", f"response-{args.load}-xi{xi:g}"))
        write_json(prefix + ".json", res)
        rows = [dict(r, x0=r["initial_condition"][0], v0=r["initial_condition"][1])
                for r in res["records"]]
        write_csv(prefix + ".csv", rows, CSV_COLUMNS)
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
        at1 = [r for r in res["records"] if abs(r["omega"] - 1.0) < 1e-9]
        for r in at1:
            print(f"omega = 1, {r['mode']}: {r['class']}, {r['impact']}, x_pp {r['x_pp']:.4f}")
        print(f"wrote {prefix}.json, {prefix}.csv, {prefix}.png")
        return 0

    if args.cmd == "basins":
        from . import figures
        from .basins import CSV_COLUMNS, basins, describe
        from .output import write_csv, write_json

        xi = params.setdefault("xi", STUDY_XI[args.load])
        _check_range("--x-range", args.x_range)
        _check_range("--v-range", args.v_range)
        res = basins(args.fmu, params, args.x_range, args.v_range, args.grid, args.grid,
                     args.chunk, args.window, args.max_periods, args.conv_atol, args.match_tol,
                     args.workers, args.scheduler, progress)
        prefix = _prefix(args, os.path.join("results", f"basins-{args.load}-xi{xi:g}"))
        write_json(prefix + ".json", res)
        write_csv(prefix + ".csv", res["records"], CSV_COLUMNS)
        figures.basins(res, prefix + ".png",
                       title=f"Basins of attraction, {args.load} load (Fh = {params['Fh']:g}), "
                             f"xi = {xi:g}")
        print(f"{len(res['records'])} initial conditions in {res['meta']['seconds']} s")
        print(describe(res))
        print(f"wrote {prefix}.json, {prefix}.csv, {prefix}.png")
        return 0

    if args.cmd == "orbits":
        return _orbits(args, params, progress)

    if args.cmd == "curves":
        from .curves import run

        return run(args)

    if args.cmd == "map":
        from . import figures
        from .maps import CSV_COLUMNS, DEFAULT_RANGES, shares, two_parameter_map
        from .output import write_csv, write_json

        if args.x == args.y:
            raise UsageError("--x and --y must be different parameters")
        rng = {}
        for axis, name, given in (("x", args.x, args.x_range), ("y", args.y, args.y_range)):
            if given is None and name not in DEFAULT_RANGES:
                raise UsageError(f"--{axis}-range LO HI is required for {name}")
            _check_range(f"--{axis}-range", given)
            rng[axis] = given or DEFAULT_RANGES[name]
        xs = np.linspace(*rng["x"], args.nx)
        ys = np.linspace(*rng["y"], args.ny)
        ic = _one_ic(args.ic)
        res = two_parameter_map(args.fmu, params, args.x, xs, args.y, ys, ic, args.transient,
                                args.keep, args.workers, args.scheduler, progress)
        prefix = _prefix(args, os.path.join("results", f"map-{args.load}-{args.x}-{args.y}"))
        write_json(prefix + ".json", res)
        rows = [dict(r, **{args.x: r["x_value"], args.y: r["y_value"]}) for r in res["records"]]
        write_csv(prefix + ".csv", rows, ("i", "j", args.x, args.y) + CSV_COLUMNS[4:])
        lines = [("omega", 1.0, "omega = 1 (the paper)"),
                 ("Fh", float(LOADS["light"]["Fh"]), "light load Fh = 0.3"),
                 ("Fh", float(LOADS["heavy"]["Fh"]), "heavy load Fh = 0.1")]
        figures.parameter_map(res, prefix + ".png",
                              title=f"Motion class and largest Lyapunov exponent over "
                                    f"{args.x} and {args.y} ({args.load} load base case, "
                                    f"Fh = {params['Fh']:g} unless an axis)",
                              paper_lines=lines)
        sh = shares(res)
        from .classify import class_order

        big = {k: v for k, v in sh.items() if v >= 0.005}
        rest = 1 - sum(big.values())
        print(f"{len(res['records'])} points in {res['meta']['seconds']} s; "
              + ", ".join(f"{k} {v * 100:.1f} %" for k, v in
                          sorted(big.items(), key=lambda kv: class_order(kv[0])))
              + (f", {len(sh) - len(big)} other classes {rest * 100:.1f} %" if rest > 0 else ""))
        print(f"wrote {prefix}.json, {prefix}.csv, {prefix}.png")
        return 0
    return 1


def _orbits(args, params: dict, progress: bool) -> int:
    from . import figures
    from . import orbits as orb
    from .output import read_json, write_csv, write_json

    name = args.param
    if name == "omega":
        params.setdefault("xi", STUDY_XI[args.load])
    _check_range("--range", args.range)
    lo, hi = args.range or orb.DEFAULT_RANGES[name]
    if args.zoom is not None:
        _check_range("--zoom", args.zoom)
    for opt, v in (("--ds", args.ds), ("--ds-max", args.ds_max),
                   ("--max-multiplier", args.max_multiplier)):
        if not v > 0:
            raise UsageError(f"{opt} must be positive, got {v:g}")
    if args.ds > args.ds_max:
        raise UsageError(f"--ds {args.ds:g} is above --ds-max {args.ds_max:g}")
    seeds = [orb.parse_seed(t) for t in args.seed or []]
    sweep_result = None
    if args.from_sweep:
        try:
            sweep_result = read_json(args.from_sweep)
            records = sweep_result["records"]
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise UsageError(f"cannot read the sweep {args.from_sweep}: "
                             f"{type(e).__name__}: {e}") from None
        if not any(r.get("param") == name for r in records):
            raise UsageError(f"the sweep {args.from_sweep} has no records of {name}")
    ics = parse_ics(args.ic)
    res = orb.periodic_orbits(
        args.fmu, params, name, (lo, hi), sweep_result=sweep_result, n_sweep=args.n, ics=ics,
        transient=args.transient, keep=args.keep, settle=not args.full_transient,
        zoom=args.zoom, seeds=seeds, periods=args.period, halving=not args.no_halving,
        max_period=args.max_period, doubling=not args.no_doubling, ds=args.ds,
        ds_max=args.ds_max, max_points=args.max_points, max_multiplier=args.max_multiplier,
        workers=args.workers, scheduler=args.scheduler, progress=progress)
    prefix = _prefix(args, os.path.join("results", f"orbits-{args.load}-{name}"))
    write_json(prefix + ".json", res)
    write_csv(prefix + ".csv", orb.branch_rows(res), orb.CSV_COLUMNS)
    write_csv(prefix + "-events.csv", orb.event_rows(res), orb.EVENT_COLUMNS)
    from .figures import params_text

    sw = res["sweep"]["meta"]
    how = (f"brute-force sweep (grey dots): {len(res['sweep']['records'])} records"
           + (f", {sw.get('transient')} transient + {sw.get('keep')} kept periods"
              if sw.get("transient") is not None else "")
           + (f", IC {ics[0]}" if len(ics) == 1 and not args.from_sweep else "")
           + (f", and {orb.DEFAULT_ZOOM_N} values in [{args.zoom[0]:g}, {args.zoom[1]:g}]"
              + (" by continuation up and down" if name != "omega" else "")
              if args.zoom is not None else ""))
    note = (f"Fixed: {params_text(params, skip=(name,))}. Branches: fixed points of P^n "
            f"(Newton with the FMU's monodromy matrix, residual <= 1e-11) continued by "
            f"pseudo-arclength, period doublings switched to up to P{args.max_period}; "
            f"{how}. Lower panel: the multiplier of largest modulus (signed when real).")
    title = (f"Periodic orbits, {args.load} load (Fh = {params['Fh']:g}), continued in {name}: "
             f"stable solid, unstable dashed")
    figures.orbit_branches(res, prefix + ".png", title=title, note=note)
    written = [prefix + ".json", prefix + ".csv", prefix + "-events.csv", prefix + ".png"]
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


def main(argv=None) -> int:
    from .sweep import WorkerSetupError

    try:
        args = build_parser().parse_args(argv)
        return _run(args)
    except (InputError, FMUError, WorkerSetupError) as e:
        msg = " ".join(str(e).split())           # one line
        if not msg.startswith(PROG):
            msg = f"{PROG}: error: {msg}"
        print(msg, file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
