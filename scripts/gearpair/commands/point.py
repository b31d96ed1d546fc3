"""``gearpair point``: one parameter point in detail (four panels)."""

from __future__ import annotations

import argparse

from . import Command
from .common import add_model, count, model_params, number, one_ic


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_model(p)
    p.add_argument("--xi", type=number, required=True, help="damping ratio")
    p.add_argument("--ic", default="0,0", help="initial condition 'x0,v0'")
    p.add_argument("--transient", type=count(0), default=2000, help="transient periods dropped")
    p.add_argument("--keep", type=count(8), default=1024,
                   help="kept periods (Poincaré section, exponent, spectrum)")
    p.add_argument("--png", default=None, help="four-panel PNG")
    p.add_argument("-o", "--out", default=None,
                   help="JSON file (one record: the point, its dense time history and spectrum)")


def run(args: argparse.Namespace) -> int:
    from ..figures import four_panels, params_text
    from ..output import envelope, study_meta, write_json
    from ..point import analyse_point, spectral_peaks

    params = model_params(args)
    x0, v0 = one_ic(args.ic)
    pt = analyse_point(args.fmu, params, x0, v0, transient=args.transient, poincare=args.keep)
    pt["spectral_peaks"] = spectral_peaks(pt["spectrum"]["f_over_omega"],
                                          pt["spectrum"]["amplitude"])
    extra = f" ({pt['curves']} closed curves)" if pt.get("curves") else ""
    print(f"xi = {args.xi}: {pt['class']}{extra}, lyapunov {pt['lyapunov']:+.5f} ± "
          f"{pt['lyapunov_stderr']:.5f}, clusters {pt['clusters']}, settle "
          f"{pt['settle_periods']}, spectral peaks {pt['spectral_peaks'][:10]}")
    if args.png:
        four_panels(pt, args.png, title=f"{args.load} load, xi = {args.xi}, IC ({x0}, {v0})",
                    note=f"{params_text(params)}; {args.transient} transient periods, "
                         f"{args.keep} kept (all panels from the same kept periods).")
    if args.out:
        meta = study_meta("point", args.fmu, params, initial_condition=[x0, v0],
                          transient=args.transient, keep=args.keep)
        write_json(args.out, envelope(meta, [pt]))
    return 0


COMMAND = Command("one parameter point: class, exponent, time history, phase portrait, "
                  "spectrum, Poincaré section", add_arguments, run)
