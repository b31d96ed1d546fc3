"""Command line: ``python -m gearpair {sweep,point,reproduce,report} ...``

Run from scripts/ or with PYTHONPATH=scripts. Examples::

    python -m gearpair sweep --load light --n 401 --mode fixed -o results/sweep-light.json
    python -m gearpair sweep --load heavy --param Fh --range 0.05 0.3 --n 51 --mode updown
    python -m gearpair point --load heavy --xi 0.032 --png results/p.png
    python -m gearpair reproduce --out results
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from .driver import LOADS, default_fmu_path


def _params(args):
    p = dict(LOADS[args.load])
    for name in ("xi", "eps", "b", "Fm", "Fh", "omega", "phi"):
        v = getattr(args, name, None)
        if v is not None:
            p[name] = v
    if getattr(args, "steps", None):
        p["stepsPerPeriod"] = args.steps
    if getattr(args, "plain_rk4", False):
        p["locateContacts"] = False
    return p


def _ics(text):
    """'x0,v0;x0,v0' or a grid 'grid:xmin:xmax:nx:vmin:vmax:nv'."""
    if text.startswith("grid:"):
        a = text.split(":")[1:]
        xs = np.linspace(float(a[0]), float(a[1]), int(a[2]))
        vs = np.linspace(float(a[3]), float(a[4]), int(a[5]))
        return [(float(x), float(v)) for x in xs for v in vs]
    return [tuple(float(u) for u in item.split(",")) for item in text.split(";") if item]


def _common(sp):
    sp.add_argument("--fmu", default=default_fmu_path(), help="path of GearPair.fmu")
    sp.add_argument("--load", choices=sorted(LOADS), default="light",
                    help="base parameters: light (Fh=0.3) or heavy (Fh=0.1)")
    for name in ("eps", "b", "Fm", "Fh", "omega", "phi"):
        sp.add_argument(f"--{name}", type=float, default=None)
    sp.add_argument("--steps", type=int, default=None, help="stepsPerPeriod (default 200)")
    sp.add_argument("--plain-rk4", action="store_true",
                    help="locateContacts=false: plain RK4 as in the paper")
    sp.add_argument("--transient", type=int, default=None, help="transient periods")
    sp.add_argument("--keep", type=int, default=None, help="kept periods")


def _parallel(sp):
    sp.add_argument("--workers", type=int, default=None, help="local processes (default: all "
                                                              "cores)")
    sp.add_argument("--scheduler", default=None, help="Dask scheduler, e.g. tcp://host:8786")
    sp.add_argument("--no-progress", action="store_true")


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m gearpair", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)

    s = sub.add_parser("sweep", help="sweep one tunable parameter")
    _common(s)
    _parallel(s)
    s.add_argument("--param", default="xi", choices=["xi", "Fh", "eps", "Fm", "b"])
    s.add_argument("--xi", type=float, default=None, help="xi when another parameter is swept")
    s.add_argument("--range", nargs=2, type=float, default=None, metavar=("LO", "HI"),
                   help="parameter range (default 0.01 0.2 for xi)")
    s.add_argument("--n", type=int, default=401, help="number of values")
    s.add_argument("--mode", default="fixed", choices=["fixed", "up", "down", "updown", "ics"])
    s.add_argument("--ic", default="0,0", help="initial condition(s) 'x0,v0;x0,v0' or "
                                               "'grid:xmin:xmax:nx:vmin:vmax:nv'")
    s.add_argument("--transient-cont", type=int, default=None,
                   help="periods after each continuation step")
    s.add_argument("-o", "--out", default=None, help="JSON file (default: stdout summary only)")
    s.add_argument("--png", default=None, help="bifurcation diagram PNG")

    p = sub.add_parser("point", help="one parameter point: class, exponent, four panels")
    _common(p)
    p.add_argument("--xi", type=float, required=True)
    p.add_argument("--ic", default="0,0")
    p.add_argument("--png", default=None)
    p.add_argument("-o", "--out", default=None, help="JSON file")

    r = sub.add_parser("reproduce", help="the paper's analyses, figures and REPRODUCTION.md")
    r.add_argument("--fmu", default=default_fmu_path())
    r.add_argument("--out", default="results")
    r.add_argument("--n", type=int, default=401, help="xi values per main sweep (>= 400)")
    r.add_argument("--n-extra", type=int, default=201,
                   help="xi values for the initial-condition and phase sweeps")
    r.add_argument("--transient", type=int, default=None)
    r.add_argument("--keep", type=int, default=None)
    r.add_argument("--transient-cont", type=int, default=None)
    r.add_argument("--no-extra", action="store_true",
                   help="skip continuation, initial-condition and phase sweeps")
    _parallel(r)

    rep = sub.add_parser("report", help="regenerate REPRODUCTION.md from a results directory")
    rep.add_argument("--out", default="results")

    args = ap.parse_args(argv)
    from . import sweep as S

    if args.cmd == "report":
        from .report import write_report

        rows = write_report(args.out)
        for cid, _, _, verdict, _ in rows:
            print(f"{cid:4s} {verdict}")
        return 0

    if not os.path.isfile(args.fmu):
        print(f"FMU not found: {args.fmu} (build it with ./scripts/build-fmu)", file=sys.stderr)
        return 2
    tr = args.transient if args.transient is not None else S.DEFAULT_TRANSIENT
    keep = args.keep if args.keep is not None else S.DEFAULT_KEEP

    if args.cmd == "sweep":
        params = _params(args)
        lo, hi = args.range or ((0.01, 0.2) if args.param == "xi" else None)
        values = np.linspace(lo, hi, args.n)
        tc = args.transient_cont if args.transient_cont is not None else S.DEFAULT_TRANSIENT_CONT
        res = S.sweep(args.fmu, params, args.param, values, mode=args.mode, ics=_ics(args.ic),
                      transient=tr, keep=keep, transient_cont=tc, workers=args.workers,
                      scheduler=args.scheduler, progress=not args.no_progress)
        if args.out:
            os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
            with open(args.out, "w") as f:
                json.dump(res, f, separators=(",", ":"))
        if args.png:
            from .figures import bifurcation

            bifurcation(res["records"], args.png,
                        title=f"{args.load} load, {args.mode}, {args.param}")
        from .report import fmt_runs, runs

        print(f"{len(res['records'])} records in {res['meta']['seconds']} s")
        for mode in sorted({r["mode"] for r in res["records"]}):
            print(f"{mode}: " + fmt_runs(runs([r for r in res["records"] if r["mode"] == mode])))
        return 0

    if args.cmd == "point":
        from .point import analyse_point, spectral_peaks

        (x0, v0), = _ics(args.ic)[:1]
        pt = analyse_point(args.fmu, _params(args), x0, v0, transient=tr,
                           poincare=args.keep or 1024)
        pt["spectral_peaks"] = spectral_peaks(pt["spectrum"]["f_over_omega"],
                                              pt["spectrum"]["amplitude"])
        print(f"xi = {args.xi}: {pt['class']}, lyapunov {pt['lyapunov']:+.5f} ± "
              f"{pt['lyapunov_stderr']:.5f}, clusters {pt['clusters']}, settle "
              f"{pt['settle_periods']}, spectral peaks {pt['spectral_peaks'][:10]}")
        if args.png:
            from .figures import four_panels

            four_panels(pt, args.png, title=f"{args.load} load, xi = {args.xi}, IC ({x0}, {v0})")
        if args.out:
            with open(args.out, "w") as f:
                json.dump(pt, f, separators=(",", ":"))
        return 0

    if args.cmd == "reproduce":
        from .reproduce import reproduce

        if args.n < 400:
            print(f"note: --n {args.n} is below the paper's resolution (400)", file=sys.stderr)
        info = reproduce(args.fmu, args.out, n_xi=args.n, n_xi_extra=args.n_extra,
                         transient=tr, keep=keep,
                         transient_cont=(args.transient_cont if args.transient_cont is not None
                                         else S.DEFAULT_TRANSIENT_CONT),
                         workers=args.workers, scheduler=args.scheduler,
                         progress=not args.no_progress, extra=not args.no_extra)
        print(json.dumps(info["timing_seconds"]))
        print(f"wrote {os.path.join(args.out, 'REPRODUCTION.md')}")
        return 0
    return 1
