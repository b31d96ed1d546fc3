"""Basins of attraction: a grid of initial conditions (x0, v0) coloured by the attractor reached.

Each grid point starts at t = 0 from (x0, v0) and runs in chunks of ``chunk`` periods until its
Poincaré points have converged onto a periodic orbit — the last ``window`` points repeat with
some period n <= 64 (the rule of ``classify.detect_period``) *and* every n-return among them
closes to ``conv_atol`` (absolute, default 1e-7, so the points are within about
conv_atol / (1 - |mu|) of the orbit) — or until ``max_periods``. The final window is classified
(``classify.classify``, with the Lyapunov exponent over the window).

Attractors are identified by their Poincaré points and matched to a list of distinct attractors
(:func:`group_attractors`): two periodic results are the same attractor when they have the same
period and every point of each lies within ``match_tol`` of a point of the other (so the same
orbit reached at another phase of its cycle matches); two non-periodic results (chaos,
quasi-periodic, unresolved) are the same when they have the same class and at least 80 % of the
points of each lie within 5 % of the attractor's extent of the other's points. Grid points that did
not converge keep the class of their final window; the figure and the JSON say how many.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from . import parallel
from .classify import (
    MAX_PERIOD,
    MIN_RETURNS,
    RTOL_RETURN,
    class_order,
    classify,
    detect_period,
    lyapunov_stderr,
)
from .driver import Driver, InputError, Run
from .lockstep import Program, Start, drive, run_programs
from .output import Record, Result, envelope, study_meta
from .parallel import FMU, Progress
from .sweep import settle_periods, validate

DEFAULT_GRID = 101
DEFAULT_X_RANGE = (-2.0, 2.0)
DEFAULT_V_RANGE = (-2.0, 2.0)
DEFAULT_CHUNK = 200
DEFAULT_WINDOW = 128
DEFAULT_MAX_PERIODS = 4000
DEFAULT_CONV_ATOL = 1e-7
DEFAULT_MATCH_TOL = 1e-3
SETTLE_ATOL = 1e-4             # "settled": every later n-return closes within this
CLOUD_SHARE = 0.8
CLOUD_RTOL = 0.05

#: Poincaré points: an (n, 2) array or nested lists of (x, v)
Points = np.ndarray | Sequence[Any]

CSV_COLUMNS = ("i", "j", "x0", "v0", "attractor", "class", "period", "converged", "periods",
               "settle", "lyapunov")


def converge(gp: Driver, params: Mapping[str, Any], x0: float, v0: float,
             chunk: int = DEFAULT_CHUNK, window: int = DEFAULT_WINDOW,
             max_periods: int = DEFAULT_MAX_PERIODS, conv_atol: float = DEFAULT_CONV_ATOL
             ) -> Record:
    """Run one initial condition until its Poincaré points converge (see the module docstring)
    on a single-point driver."""
    gp.start(params, x0, v0)
    result: Record = drive(gp, converge_program(x0, v0, chunk, window, max_periods, conv_atol))
    return result


def converge_program(x0: float, v0: float, chunk: int = DEFAULT_CHUNK,
                     window: int = DEFAULT_WINDOW, max_periods: int = DEFAULT_MAX_PERIODS,
                     conv_atol: float = DEFAULT_CONV_ATOL) -> Program:
    """Lane program of one initial condition (x0, v0), started at t = 0: chunks of periods
    until its Poincaré points converge or ``max_periods``, then the final window classified."""
    xs: list[np.ndarray] = []
    Ss: list[np.ndarray] = []
    ts: list[np.ndarray] = []
    total = 0
    period = 0          # of the orbit converged onto (0: none)
    converged = False
    while total < max_periods:
        run = yield min(chunk, max_periods - total)
        total += len(run.t)
        xs.append(run.xv)
        Ss.append(run.S)
        ts.append(run.t)
        if total < window:
            continue
        tail = np.concatenate(xs)[-window:]
        n, size, tol, r = detect_period(tail, RTOL_RETURN)
        if n is not None and r[n - 1] <= conv_atol:
            period, converged = n, True
            break
    run = Run(np.concatenate(ts), np.concatenate(xs), np.concatenate(Ss), 0.0, 0.0)
    xv = run.xv
    w = min(window, len(xv))
    k0 = len(xv) - w
    lam = run.lyapunov(k0)
    blocks = run.block_exponents(k0, 8)
    c = classify(xv[k0:], lam, lyapunov_stderr(blocks))
    settle = settle_periods(xv, period, SETTLE_ATOL) if converged else None
    if converged:
        pts = xv[-period:]
    elif c.period:
        pts = xv[-c.period:]
    else:
        pts = xv[k0:]
    return {"x0": float(x0), "v0": float(v0), "class": c.cls, "period": c.period,
            "curves": c.curves, "converged": converged, "periods": int(total),
            "settle": settle,
            "lyapunov": c.lyapunov, "lyapunov_stderr": c.lyapunov_stderr,
            "points": np.round(pts, 12).tolist()}


def run_basin_points(fmu: FMU, items: Sequence[tuple[int, int, float, float]],
                     params: Mapping[str, Any], chunk: int = DEFAULT_CHUNK,
                     window: int = DEFAULT_WINDOW, max_periods: int = DEFAULT_MAX_PERIODS,
                     conv_atol: float = DEFAULT_CONV_ATOL,
                     progress: Progress | None = None) -> list[Record]:
    """Work unit: items are (i, j, x0, v0) grid points; on the ensemble's lanes (a lane that
    has converged stops) or one after the other on a single FMU."""
    starts = [Start(params, x0, v0) for _, _, x0, v0 in items]

    def program(k: int, _params: dict[str, Any]) -> Program:
        _, _, x0, v0 = items[k]
        return converge_program(x0, v0, chunk, window, max_periods, conv_atol)

    out: list[Record] = run_programs(fmu, starts, program, progress)
    for (i, j, _, _), r in zip(items, out):
        r["i"], r["j"] = int(i), int(j)
    return out


# ------------------------------------------------------------------------------------------
# attractors
def same_orbit(a: Points, b: Points, tol: float) -> bool:
    """Two finite point sets (periodic orbits) are the same set within ``tol`` (Chebyshev)."""
    a = np.asarray(a, float).reshape(-1, 2)
    b = np.asarray(b, float).reshape(-1, 2)
    d = np.abs(a[:, None, :] - b[None, :, :]).max(axis=2)
    return bool(d.min(axis=1).max() <= tol and d.min(axis=0).max() <= tol)


def same_cloud(a: Points, b: Points, share: float = CLOUD_SHARE,
               rtol: float = CLOUD_RTOL) -> bool:
    """Two point clouds cover each other: at least ``share`` of each within ``rtol`` of the
    combined extent of a point of the other."""
    a = np.asarray(a, float).reshape(-1, 2)
    b = np.asarray(b, float).reshape(-1, 2)
    both = np.r_[a, b]
    tol = rtol * max(float(np.ptp(both, axis=0).max()), 1e-12)
    d = np.abs(a[:, None, :] - b[None, :, :]).max(axis=2)
    return bool((d.min(axis=1) <= tol).mean() >= share and (d.min(axis=0) <= tol).mean() >= share)


def group_attractors(results: list[Record], match_tol: float = DEFAULT_MATCH_TOL
                     ) -> list[Record]:
    """Distinct attractors among grid results; sets ``r["attractor"]`` (index into the returned
    list, ordered by basin size, largest first). Each attractor: id, class, period, points,
    count, share, converged (grid points that converged onto it)."""
    atts: list[Record] = []
    for r in results:
        hit = None
        for k, a in enumerate(atts):
            if a["class"] != r["class"]:
                continue
            if r["period"]:
                if a["period"] == r["period"] and same_orbit(a["points"], r["points"],
                                                             match_tol):
                    hit = k
                    break
            elif same_cloud(a["points"], r["points"]):
                hit = k
                break
        if hit is None:
            atts.append({"class": r["class"], "period": r["period"], "curves": r.get("curves"),
                         "points": r["points"], "count": 0, "converged": 0,
                         "lyapunov": r["lyapunov"]})
            hit = len(atts) - 1
        atts[hit]["count"] += 1
        atts[hit]["converged"] += int(bool(r["converged"]))
        r["attractor"] = hit
    order = sorted(range(len(atts)), key=lambda k: (-atts[k]["count"],
                                                   class_order(atts[k]["class"])))
    new = {old: i for i, old in enumerate(order)}
    for r in results:
        r["attractor"] = new[r["attractor"]]
    n = max(1, len(results))
    out = []
    for i, old in enumerate(order):
        a = dict(atts[old], id=i)
        a["share"] = a["count"] / n
        out.append(a)
    return out


def basins(fmu: str, params: Mapping[str, Any], x_range: Sequence[float] = DEFAULT_X_RANGE,
           v_range: Sequence[float] = DEFAULT_V_RANGE, nx: int = DEFAULT_GRID,
           nv: int | None = None, chunk: int = DEFAULT_CHUNK, window: int = DEFAULT_WINDOW,
           max_periods: int = DEFAULT_MAX_PERIODS, conv_atol: float = DEFAULT_CONV_ATOL,
           match_tol: float = DEFAULT_MATCH_TOL, workers: int | None = None,
           scheduler: Any = None, progress: bool = True, chunks_per_worker: int = 8) -> Result:
    """Basins of attraction on an nx × nv grid of (x0, v0). Returns {"meta", "attractors",
    "records"} (records in grid order, x fastest)."""
    nv = nv or nx
    if nx < 1 or nv < 1:
        raise InputError("the grid needs at least one point per axis")
    if window < MIN_RETURNS + 2 * 1 or window > max_periods:
        raise InputError(f"window {window} must be between {MIN_RETURNS + 2} and max_periods")
    xs = np.linspace(float(x_range[0]), float(x_range[1]), nx)
    vs = np.linspace(float(v_range[0]), float(v_range[1]), nv)
    fmu = os.path.abspath(fmu)
    validate(fmu, params, None, (), [(xs[0], vs[0]), (xs[-1], vs[-1])])
    items = [(i, j, float(xs[i]), float(vs[j])) for j in range(nv) for i in range(nx)]
    t0 = time.time()
    n_chunks = parallel.n_workers(workers) * chunks_per_worker
    units = [parallel.unit(fmu, "gearpair.basins:run_basin_points", ch, live=True,
                           params=dict(params), chunk=chunk, window=window,
                           max_periods=max_periods, conv_atol=conv_atol)
             for ch in parallel.chunks(items, n_chunks)]
    res = parallel.execute(units, workers, scheduler, progress, desc="basins")
    records = [r for part in res for r in part]
    records.sort(key=lambda r: (r["j"], r["i"]))
    atts = group_attractors(records, match_tol)
    meta = study_meta("basins", fmu, params,
                      x_range=[float(xs[0]), float(xs[-1])], v_range=[float(vs[0]), float(vs[-1])],
                      nx=nx, nv=nv, chunk=chunk, window=window, max_periods=max_periods,
                      conv_atol=conv_atol, match_tol=match_tol, max_period=MAX_PERIOD,
                      seconds=round(time.time() - t0, 2),
                      converged=int(sum(r["converged"] for r in records)),
                      median_periods=float(np.median([r["periods"] for r in records])),
                      scheduler=str(scheduler) if scheduler is not None else None,
                      workers=workers or os.cpu_count())
    return envelope(meta, records, attractors=atts)


def csv_rows(result: Result) -> list[Record]:
    """The CSV rows (:data:`CSV_COLUMNS`): one per grid point."""
    return list(result["records"])


def grid(result: Result) -> np.ndarray:
    """(nv, nx) array of attractor indices (row j = v0 index)."""
    m = result["meta"]
    g = np.full((m["nv"], m["nx"]), -1, int)
    for r in result["records"]:
        g[r["j"], r["i"]] = r["attractor"]
    return g


def interior_points(result: Result, attractor: int, k: int = 2) -> list[Record]:
    """Up to k grid records of ``attractor`` whose 8 neighbours all reached the same attractor
    (far from a basin boundary), spread over the basin; for spot checks."""
    g = grid(result)
    nv, nx = g.shape
    by = {(r["i"], r["j"]): r for r in result["records"]}
    cand = []
    for j in range(1, nv - 1):
        for i in range(1, nx - 1):
            if np.all(g[j - 1:j + 2, i - 1:i + 2] == attractor):
                cand.append(by[(i, j)])
    if len(cand) <= k:
        return cand
    idx = np.linspace(0, len(cand) - 1, k).round().astype(int)
    return [cand[i] for i in idx]


def attractor_distance(points: Points, attractor_points: Points) -> float:
    """Largest Chebyshev distance from any of ``points`` to the nearest attractor point."""
    a = np.asarray(points, float).reshape(-1, 2)
    b = np.asarray(attractor_points, float).reshape(-1, 2)
    return float(np.abs(a[:, None, :] - b[None, :, :]).max(axis=2).min(axis=1).max())


def describe(result: Result) -> str:
    """One line per attractor: id, class, share of the grid, points."""
    lines = []
    for a in result["attractors"]:
        pts = np.asarray(a["points"], float).reshape(-1, 2)
        where = ", ".join(f"({x:+.4f}, {v:+.4f})" for x, v in pts[:4]) + \
            (" …" if len(pts) > 4 else "")
        lines.append(f"A{a['id'] + 1}: {a['class']}, {a['share'] * 100:.1f} % of the grid "
                     f"({a['count']} points, {a['converged']} converged), λ = "
                     f"{a['lyapunov']:+.4f}; Poincaré points {where}")
    return "\n".join(lines)
