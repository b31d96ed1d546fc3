"""Periodic orbits along a parameter, stable and unstable: the study behind ``gearpair orbits``.

1. A brute-force sweep (:func:`gearpair.sweep.sweep`, or one read from a file) gives the
   attracting periodic orbits it settles on.
2. Their Poincaré points are the seeds (:func:`gearpair.continuation.seeds_from_sweep`; with
   period-halving guesses, the midpoints of a period-2m orbit's points k and k + m, from which
   unstable period-m orbits are found), plus any given seeds.
3. Each seed is shot (:mod:`gearpair.shooting`); an orbit on no branch yet is continued both
   ways by pseudo-arclength continuation (:mod:`gearpair.continuation`) with its Floquet
   multipliers, period doublings and folds located, and the doubled branches followed.
4. Every stable periodic orbit of the sweep is looked up on the branches
   (:func:`compare_with_sweep`): the same Poincaré points to ``match_tol``.

The result is an envelope (:mod:`gearpair.output`): ``meta``, ``records`` (one per branch
point: :data:`CSV_COLUMNS`), and the sections ``branches``, ``events``, ``seeds``, ``sweep`` (its
records with their last ``store_points`` Poincaré points) and ``comparison``.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from .continuation import (
    DEFAULT_DS,
    DEFAULT_DS_MAX,
    DEFAULT_DS_MIN,
    DEFAULT_MAX_MULTIPLIER,
    DEFAULT_MAX_PERIOD,
    DEFAULT_MAX_POINTS,
    Continuation,
    Seed,
    continue_orbits,
    seeds_from_sweep,
)
from .driver import InputError
from .output import Record, Result, study_meta
from .shooting import DEFAULT_TOL

DEFAULT_RANGES = {"xi": (0.01, 0.2), "omega": (0.3, 2.0)}
DEFAULT_SWEEP_N = 101
DEFAULT_ZOOM_N = 61           # values of the extra sweep over a zoom interval
DEFAULT_TRANSIENT = 2000
DEFAULT_KEEP = 256
DEFAULT_MATCH_TOL = 1e-5      # a sweep orbit is on a branch when its points agree to this
STORE_POINTS = 64

CSV_COLUMNS = ("branch", "n", "value", "x", "v", "stable", "kind", "mu1_re", "mu1_im",
               "mu2_re", "mu2_im", "mu_max_modulus", "lyapunov", "residual")
EVENT_COLUMNS = ("kind", "branch", "n", "value", "x", "v", "mu1", "mu2", "bracket_lo",
                 "bracket_hi", "smooth", "child")


def compare_with_sweep(cont: Continuation, records: Iterable[Record],
                       tol: float = DEFAULT_MATCH_TOL) -> dict[str, Any]:
    """Is every periodic orbit of the sweep (period <= the continuation's max_period, value in
    its range) on a branch? Its last n Poincaré points against the orbit of each period-n
    branch at that value (Newton there). The sweep's points are only as close to their orbit
    as its convergence: a record whose n-returns still close only to r (the classifier's
    residual) lies about r / (1 − |μ|) from its orbit, which near a period doubling or a fold
    (|μ| -> 1) exceeds ``tol``; a record is on a branch when its distance is at most
    max(tol, 3·r / (1 − |μ|)), and both numbers are reported. Returns {"tol", "checked",
    "on_branch", "records"}."""
    rows = []
    for r in records:
        n = r.get("period")
        v = float(r["value"])
        if not n or n > cont.max_period or not cont.lo <= v <= cont.hi:
            continue
        pts = np.asarray(r["poincare"], float).reshape(-1, 2)
        returns = float(np.abs(pts[n:] - pts[:-n]).max()) if len(pts) > n else 0.0
        bid, d, mu = cont.match(n, v, pts[-n:])
        expected = returns / max(1.0 - mu, 1e-9) if mu < 1.0 else math.inf
        ok = bid is not None and d <= max(tol, 3.0 * expected)
        rows.append({"value": v, "mode": r.get("mode"), "class": r["class"], "n": n,
                     "initial_condition": r.get("initial_condition"),
                     "branch": bid if ok else None, "nearest_branch": bid, "distance": d,
                     "n_return_residual": returns, "mu_max": mu,
                     "expected_error": expected, "lyapunov": r.get("lyapunov")})
    return {"tol": tol, "checked": len(rows),
            "on_branch": sum(1 for x in rows if x["branch"] is not None),
            "within_tol": sum(1 for x in rows if x["distance"] <= tol), "records": rows}


def periodic_orbits(fmu: str, params: Mapping[str, Any], name: str = "xi",
                    value_range: Sequence[float] | None = None, *,
                    sweep_result: Result | None = None, n_sweep: int = DEFAULT_SWEEP_N,
                    ics: Sequence[Sequence[float]] = ((0.0, 0.0),),
                    transient: int = DEFAULT_TRANSIENT, keep: int = DEFAULT_KEEP,
                    settle: bool = True, zoom: Sequence[float] | None = None,
                    n_zoom: int = DEFAULT_ZOOM_N, seeds: Iterable[Seed] = (),
                    periods: Sequence[int] | None = None, halving: bool = True,
                    max_period: int = DEFAULT_MAX_PERIOD, doubling: bool = True,
                    ds: float = DEFAULT_DS, ds_min: float = DEFAULT_DS_MIN,
                    ds_max: float = DEFAULT_DS_MAX, max_points: int = DEFAULT_MAX_POINTS,
                    max_multiplier: float = DEFAULT_MAX_MULTIPLIER, tol: float = DEFAULT_TOL,
                    match_tol: float = DEFAULT_MATCH_TOL, grazing: bool = True,
                    workers: int | None = None, scheduler: Any = None, progress: bool = True,
                    store_points: int | None = STORE_POINTS) -> Result:
    """Branches of periodic orbits in ``name`` over ``value_range`` (see the module docstring).

    sweep_result: a ``gearpair.sweep`` result to take the seeds from (default: a sweep of
    ``n_sweep`` values from ``ics`` is run here, on ``workers`` processes or a Dask
    ``scheduler``). zoom: (lo, hi) of an extra sweep of ``n_zoom`` values, continuation up
    and down from the first IC (for xi and other tunable parameters; from every IC for omega,
    a fixed parameter), which finds the coexisting attractors there for the seeds and the
    figure. seeds: extra :class:`Seed` guesses (e.g. of an unstable orbit). periods: only
    seeds of these periods (and the branches they lead to). grazing: locate where an orbit's
    extremum of x touches ±b (events of kind "grazing")."""
    from .sweep import sweep, validate

    if value_range is None:
        if name not in DEFAULT_RANGES:
            raise InputError(f"a range is needed for {name}")
        value_range = DEFAULT_RANGES[name]
    lo, hi = map(float, value_range)
    if not lo < hi:
        raise InputError(f"the range of {name} needs LO < HI, got {lo:g} {hi:g}")
    if zoom is not None:
        zlo, zhi = map(float, zoom)
        if not lo <= zlo < zhi <= hi:
            raise InputError(f"the zoom interval {zlo:g} {zhi:g} must lie inside the range "
                             f"{lo:g} {hi:g} with LO < HI")
    fmu = os.path.abspath(fmu)
    t0 = time.time()
    if sweep_result is None:
        if n_sweep < 1:
            raise InputError("the sweep needs at least one value")
        values = np.linspace(lo, hi, n_sweep)
        ics = [tuple(map(float, ic)) for ic in ics] or [(0.0, 0.0)]
        validate(fmu, params, name, values, ics)
        sweep_result = sweep(fmu, params, name, values, mode="fixed" if len(ics) == 1 else "ics",
                             ics=ics, transient=transient, keep=keep, workers=workers,
                             scheduler=scheduler, progress=progress, settle=settle)
    else:
        validate(fmu, params, name, (lo, hi))
    records = [r for r in sweep_result["records"] if r.get("param", name) == name]
    if zoom is not None:
        ics = [tuple(map(float, ic)) for ic in ics] or [(0.0, 0.0)]
        tunable = name not in ("omega", "phi", "stepsPerPeriod", "locateContacts")
        extra = sweep(fmu, params, name, np.linspace(zlo, zhi, n_zoom),
                      mode="updown" if tunable else ("fixed" if len(ics) == 1 else "ics"),
                      ics=ics[:1] if tunable else ics, transient=transient,
                      transient_cont=transient, keep=keep,
                      workers=workers, scheduler=scheduler, progress=progress, settle=settle)
        records = records + extra["records"]
        sweep_result = dict(sweep_result, zoom_meta=extra["meta"])
    if not records and not seeds:
        raise InputError(f"the sweep has no records of {name} and no seeds were given")
    t_sweep = time.time() - t0
    all_seeds = list(seeds) + seeds_from_sweep(records, max_period, periods, halving)
    cont = continue_orbits(fmu, params, name, (lo, hi), all_seeds, max_period=max_period,
                           doubling=doubling, ds=ds, ds_min=ds_min, ds_max=ds_max,
                           max_points=max_points, tol=tol, max_multiplier=max_multiplier,
                           grazing=grazing, progress=progress)
    t_cont = time.time() - t0 - t_sweep
    comparison = compare_with_sweep(cont, records, match_tol)
    out = cont.to_dict()
    stored = []
    for r in records:
        r = dict(r)
        if store_points is not None and len(r.get("poincare", [])) > store_points:
            r["poincare"] = r["poincare"][-store_points:]
        stored.append(r)
    out["sweep"] = {"meta": sweep_result.get("meta", {}), "records": stored,
                    "zoom_meta": sweep_result.get("zoom_meta")}
    out["comparison"] = comparison
    fields = {k: v for k, v in out["meta"].items() if k not in ("study", "params", "fmu")}
    fields.update({"seconds": round(time.time() - t0, 2), "seconds_sweep": round(t_sweep, 2),
                   "seconds_continuation": round(t_cont, 2), "n_seeds": len(all_seeds),
                   "halving": halving, "periods": list(periods) if periods else None,
                   "zoom": list(zoom) if zoom is not None else None, "match_tol": match_tol})
    out["meta"] = study_meta("orbits", fmu, params, **fields)
    out["records"] = branch_rows(out)          # the envelope's records: one per branch point
    return out


# ------------------------------------------------------------------------------------------
# rows and summaries
def _lyapunov(mu_max: float, n: int, omega: float) -> float:
    return math.log(mu_max) / (n * 2 * math.pi / omega) if mu_max > 0 else -math.inf


def branch_rows(result: Result) -> list[Record]:
    """One row per branch point (CSV_COLUMNS)."""
    rows = []
    name = result["meta"]["param"]
    omega0 = float(result["meta"]["params"].get("omega", 1.0))
    for b in result["branches"]:
        for v, y, mu, st, kind, res in zip(b["values"], b["y"], b["multipliers"], b["stable"],
                                           b["kind"], b["residual"]):
            mods = [math.hypot(*m) for m in mu]
            omega = v if name == "omega" else omega0
            rows.append({"branch": b["id"], "n": b["n"], "value": v, "x": y[0], "v": y[1],
                         "stable": st, "kind": kind, "mu1_re": mu[0][0], "mu1_im": mu[0][1],
                         "mu2_re": mu[1][0], "mu2_im": mu[1][1], "mu_max_modulus": max(mods),
                         "lyapunov": _lyapunov(max(mods), b["n"], omega), "residual": res})
    return rows


def event_rows(result: Result) -> list[Record]:
    """One row per located event (EVENT_COLUMNS)."""
    return [{"kind": e["kind"], "branch": e["branch"], "n": e["n"], "value": e["value"],
             "x": e["y"][0], "v": e["y"][1],
             "mu1": complex(*e["multipliers"][0]), "mu2": complex(*e["multipliers"][1]),
             "bracket_lo": e["bracket"][0], "bracket_hi": e["bracket"][1],
             "smooth": e["smooth"], "child": e["child"]} for e in result["events"]]


def stable_intervals(branch: Record) -> list[tuple[float, float]]:
    """Parameter intervals where the branch is stable (between neighbouring branch points)."""
    out = []
    vals, st = branch["values"], branch["stable"]
    i = 0
    while i < len(vals):
        if st[i]:
            j = i
            while j + 1 < len(vals) and st[j + 1]:
                j += 1
            a = vals[i - 1] if i > 0 else vals[i]
            b = vals[j + 1] if j + 1 < len(vals) else vals[j]
            out.append((min(a, b, vals[i], vals[j]), max(a, b, vals[i], vals[j])))
            i = j + 1
        else:
            i += 1
    return out


def summary_lines(result: Result) -> list[str]:
    """Human-readable lines: one per branch, one per event, the comparison with the sweep."""
    name = result["meta"]["param"]
    lines = []
    for b in result["branches"]:
        vals = b["values"]
        stab = [e for e in b["events"]]
        st = sum(b["stable"])
        lines.append(f"branch {b['id']}: P{b['n']}, {len(vals)} points, {name} "
                     f"{min(vals):.5g}–{max(vals):.5g}, {st} stable; {b['origin']}; ends: "
                     f"{b['ends'][0]} / {b['ends'][1]}"
                     + (f"; {len(stab)} events" if stab else ""))
    for e in result["events"]:
        mu = e["multipliers"]
        if e["kind"] == "corner":
            lines.append(f"corner of P{e['n']} (branch {e['branch']}) at {name} = "
                         f"{e['value']:.6f}: the tangent turns {math.degrees(e['test']):.0f}° "
                         f"over a step below 1e-3 (an orbit point grazes x = ±b)")
            continue
        if e["kind"] == "grazing":
            x = e.get("extremum") or {}
            side = "+b" if x.get("boundary", 1) > 0 else "-b"
            lines.append(f"grazing of P{e['n']} (branch {e['branch']}) at {name} = "
                         f"{e['value']:.6f}: the {x.get('kind', '')}imum of x at t = "
                         f"{x.get('time', math.nan):.4f} touches x = {side} (gap "
                         f"{e['test']:.1e}), multipliers "
                         + (f"{mu[0][0]:+.4f}, {mu[1][0]:+.4f}" if mu[0][1] == 0 else
                            f"{mu[0][0]:+.4f} ± {abs(mu[0][1]):.4f}i"))
            continue
        extra = "" if e["smooth"] else " (the test function jumps: a grazing contact)"
        child = f" -> branch {e['child']}" if e["child"] is not None else ""
        lines.append(f"{e['kind']} of P{e['n']} (branch {e['branch']}) at {name} = "
                     f"{e['value']:.6f}, multipliers {mu[0][0]:+.4f}, {mu[1][0]:+.4f}"
                     f"{child}{extra}")
    c = result.get("comparison")
    if c:
        off = [r for r in c["records"] if r["branch"] is None]
        slow = c["on_branch"] - c.get("within_tol", c["on_branch"])
        lines.append(f"{c['on_branch']} of {c['checked']} periodic sweep orbits lie on a "
                     f"continued branch (points within {c['tol']:g}"
                     + (f", or for {slow} slowly converging ones near |μ| = 1 within 3× their "
                        f"own convergence error" if slow > 0 else "") + ")"
                     + (": not found " + ", ".join(f"{r['class']} at {r['value']:.5g} "
                                                   f"(distance {r['distance']:.2g})"
                                                   for r in off[:6]) if off else ""))
    return lines


def parse_seed(text: str) -> Seed:
    """'VALUE,X0,V0,N' -> Seed."""
    parts = text.split(",")
    try:
        if len(parts) != 4:
            raise ValueError
        value, x0, v0 = (float(p) for p in parts[:3])
        n = int(parts[3])
        if n < 1 or not all(math.isfinite(u) for u in (value, x0, v0)):
            raise ValueError
    except ValueError:
        raise InputError(f"malformed seed {text!r}: expected VALUE,X0,V0,N (N >= 1)") from None
    return Seed(value, (x0, v0), n, f"given seed {text}")
