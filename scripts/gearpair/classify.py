"""Classification of a steady motion from its Poincaré section and largest Lyapunov exponent.

Inputs are the kept Poincaré points p_k = (x, v)(t0 + k·T), k = 0..K-1, taken once per mesh period
T after a transient, and the largest Lyapunov exponent lambda (per unit time) over the same window,
optionally with its standard error from block estimates.

Decision rules (in this order; all thresholds are module constants, never tuned per point):

1. **Scale.** ``size = max(ptp(x), ptp(v))`` over the kept points, floored at ``ABS_SCALE``
   (= 1e-3, a thousandth of the half backlash b = 0.5 used by the paper) so that a period-1 orbit,
   whose points all coincide, still has a finite tolerance. The return tolerance is
   ``tol = RTOL_RETURN * size`` with ``RTOL_RETURN = 1e-3``.
2. **Period-n** (n = 1..``MAX_PERIOD`` = 64): the smallest n such that every n-step return in the
   kept window closes, ``max_k |p_{k+n} - p_k|_inf <= tol`` over all k with k + n < K. At least
   ``MIN_RETURNS`` (= 4) returns are required, so K must exceed n + 4; with the default 256 kept
   periods every n up to 64 is tested on 192 or more returns. The class is ``"P<n>"``. Periodicity
   wins over the exponent: a cycle that closes to 1e-3 of the attractor size for hundreds of periods
   is periodic, whatever a finite-time exponent says (the exponent is reported next to it, and a
   period-n class with a clearly positive exponent is flagged in ``notes``).
3. If no period closes:
   - **chaos** when ``lambda > max(LYAP_CHAOS, 3 * stderr)`` with ``LYAP_CHAOS = 2e-3`` per unit
     time (about 1.3 % growth per mesh period at omega = 1);
   - **quasi-periodic** only with positive evidence: ``|lambda| <= max(LYAP_CHAOS, 3 * stderr)``
     (zero within its error) *and* the points lie on n closed invariant curves
     (:func:`invariant_curves`, n = 1..``MAX_QP_FOLD`` = 8): the points p_j, p_{j+n}, p_{j+2n}, ...
     of each residue j, ordered by angle around their centroid, form a closed curve with small
     gaps, and the n-th return map keeps their cyclic order (a circle map with a well-defined
     rotation number). The number of curves n is reported as ``curves`` and the rotation number
     of the n-th return map as ``rotation_number``;
   - **unresolved** otherwise: lambda clearly negative although the points do not repeat (an
     attracting orbit of period > 64 or a transient that has not died out), or lambda ~ 0 without
     a closed invariant curve. Such points are reported as such and should be re-run with a
     longer transient; they are never forced into another class.

:func:`count_clusters` counts connected groups of Poincaré points by single linkage with a gap of
``RGAP_CLUSTER`` (= 5 %) of the attractor size: n points for period-n, one or a few patches for
chaos. It is descriptive evidence for the report, not part of the decision.

Closed-curve test of one set of m >= ``MIN_CURVE_POINTS`` (= 16) points (coordinates scaled by
their range per axis, so the test does not depend on the units of x and v): order the points by
angle around their centroid and join them into a closed polygon of length L. It is a closed
curve when (a) L <= ``CURVE_LENGTH_RATIO`` (= 1.5) times the perimeter of the convex hull (a cloud
or a folded band ordered by angle zig-zags and is many times longer), (b) the largest gap is at
most ``CURVE_MAX_GAP`` (= 0.15) of L (an open arc has a large closing gap), and (c) the n-th return
map preserves the cyclic order: for at least ``CURVE_ORDER`` (= 90 %) of the pairs of neighbours
on the curve, the images are neighbours again in the same orientation (at most 3 places apart).
For n > 1 the n curves must also be apart: their mutual distance exceeds twice their largest gap.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

RTOL_RETURN = 1e-3
ABS_SCALE = 1e-3
MAX_PERIOD = 64
MIN_RETURNS = 4
LYAP_CHAOS = 2e-3
RGAP_CLUSTER = 0.05
MAX_QP_FOLD = 8
MIN_CURVE_POINTS = 16
CURVE_LENGTH_RATIO = 1.5
CURVE_MAX_GAP = 0.15
CURVE_ORDER = 0.9

QP = "quasi-periodic"
CHAOS = "chaos"
UNRESOLVED = "unresolved"


@dataclass
class Classification:
    cls: str                      # "P<n>", "quasi-periodic", "chaos" or "unresolved"
    period: int | None            # n for period-n, else None
    size: float                   # attractor size used for the tolerance
    tol: float                    # return tolerance used
    residual: float               # max n-return distance / size for the chosen n (or best n)
    best_n: int                   # n with the smallest return residual (even if not closing)
    clusters: int                 # single-linkage cluster count of the points
    lyapunov: float
    lyapunov_stderr: float
    notes: list[str] = field(default_factory=list)
    curves: int | None = None     # closed invariant curves of a quasi-periodic motion
    rotation_number: float | None = None   # of the n-th return map on its curves

    def to_dict(self) -> dict[str, Any]:
        """The fields by name ("class" for ``cls``), the notes a list of their own (the
        fields are numbers, text and that list: ``dataclasses.asdict``'s deep walk took a
        tenth of a sweep's analysis)."""
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["notes"] = list(self.notes)
        d["class"] = d.pop("cls")
        return d


def attractor_size(points: np.ndarray, abs_scale: float = ABS_SCALE) -> float:
    """max(ptp(x), ptp(v)) of the points, at least ``abs_scale``."""
    p = np.asarray(points, dtype=float)
    if p.size == 0:
        return abs_scale
    return float(max(np.ptp(p[:, 0]), np.ptp(p[:, 1]), abs_scale))


#: the longest record whose residuals :func:`return_residuals` takes for all periods at once
#: (longer ones period by period: faster there)
_RESIDUAL_WINDOW = 512


def return_residuals(points: np.ndarray, max_period: int = MAX_PERIOD,
                     min_returns: int = MIN_RETURNS) -> np.ndarray:
    """r[n-1] = max_k |p_{k+n} - p_k|_inf for n = 1..max_period (inf where too few returns)."""
    p = np.asarray(points, dtype=float)
    k = len(p)
    r = np.full(max_period, np.inf)
    # the periods with enough returns: n = 1..last (k - n >= min_returns)
    last = min(max_period, k - min_returns)
    if last < 1:
        return r
    p = p.reshape(k, -1)
    if k > _RESIDUAL_WINDOW or not np.isfinite(p).all():
        # a long record (or one that holds NaN, which must win the maximum): period by period
        for n in range(1, last + 1):
            r[n - 1] = np.abs(p[n:] - p[:-n]).max()
        return r
    # All periods at once: row j of window c holds coordinate c at j .. j + last of the record
    # padded with `last` NaNs, so column n - 1 of the differences holds |p_{j+n} - p_j|, NaN
    # where j + n is past the end; fmax passes over those NaNs (differences of finite numbers
    # are never NaN). The maximum of the same numbers: the same residuals to the bit.
    m = p.shape[1]
    q = np.full((m, k + last), np.nan)
    q[:, :k] = p.T
    step = q.itemsize
    windows = np.ndarray((m, k, last + 1), float, q, 0, (step * (k + last), step, step))
    most = np.fmax.reduce(np.abs(windows[:, :, 1:] - windows[:, :, :1]), axis=1)
    r[:last] = np.maximum.reduce(most, axis=0)
    return r


def detect_period(points: np.ndarray, rtol: float = RTOL_RETURN, abs_scale: float = ABS_SCALE,
                  max_period: int = MAX_PERIOD, min_returns: int = MIN_RETURNS
                  ) -> tuple[int | None, float, float, np.ndarray]:
    """Smallest n whose n-step returns all close within ``rtol * size``; None if none does.

    Returns (n or None, size, tol, residuals)."""
    size = attractor_size(points, abs_scale)
    tol = rtol * size
    r = return_residuals(points, max_period, min_returns)
    ok = np.nonzero(r <= tol)[0]
    n = int(ok[0]) + 1 if ok.size else None
    return n, size, tol, r


def count_clusters(points: np.ndarray, rgap: float = RGAP_CLUSTER,
                   abs_scale: float = ABS_SCALE) -> int:
    """Number of single-linkage groups with a linking gap of ``rgap * size`` (Chebyshev
    distance of points normalised by the common attractor size, so a flat attractor stays flat).
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    n = len(p)
    if n <= 1:
        return n
    q = p / attractor_size(p, abs_scale)
    return _linked_groups(q[:, 0], q[:, 1], np.arange(n), rgap, 0, False)


def _linked_groups(x: np.ndarray, v: np.ndarray, idx: np.ndarray, rgap: float, axis: int,
                   other_unsplit: bool) -> int:
    """Single-linkage groups of the points ``idx``. Exact shortcuts first (floating-point
    differences are monotone, so they hold for the computed distances too): points whose
    extent is within ``rgap`` on both axes are one group, and points on either side of a gap
    wider than ``rgap`` along an axis are never linked (each side counted alone, along the
    other axis next). What no shortcut splits is linked pair by pair."""
    xs, vs = x[idx], v[idx]
    if xs.max() - xs.min() <= rgap and vs.max() - vs.min() <= rgap:
        return 1
    along = xs if axis == 0 else vs
    order = np.argsort(along, kind="stable")
    cuts = np.nonzero(np.diff(along[order]) > rgap)[0] + 1
    if cuts.size:
        return sum(_linked_groups(x, v, part, rgap, 1 - axis, False)
                   for part in np.split(idx[order], cuts))
    if not other_unsplit:
        return _linked_groups(x, v, idx, rgap, 1 - axis, True)
    return _pairwise_groups(xs, vs, rgap)


def _pairwise_groups(x: np.ndarray, v: np.ndarray, rgap: float) -> int:
    """Single-linkage groups by comparing every pair (a breadth-first search over them)."""
    n = len(x)
    # all linked pairs at once (one 2-D comparison per axis: faster than a reduction over a
    # trailing axis of length 2)
    linked = (np.abs(x[:, None] - x[None, :]) <= rgap) & (np.abs(v[:, None] - v[None, :]) <= rgap)
    unvisited = np.ones(n, bool)
    groups = 0
    for seed in range(n):
        if not unvisited[seed]:
            continue
        groups += 1
        unvisited[seed] = False
        frontier = np.array([seed])
        while frontier.size:
            hit = np.nonzero(linked[frontier].any(axis=0) & unvisited)[0]
            unvisited[hit] = False
            frontier = hit
    return groups


def _hull_perimeter(q: np.ndarray) -> float:
    """Perimeter of the convex hull of 2-D points (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.round(q, 15))))
    if len(pts) < 3:
        return 2.0 * float(np.hypot(*np.subtract(pts[-1], pts[0]))) if len(pts) == 2 else 0.0

    def cross(o: tuple[float, ...], a: tuple[float, ...], b: tuple[float, ...]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, ...]] = []
    upper: list[tuple[float, ...]] = []
    for pt in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], pt) <= 0:
            lower.pop()
        lower.append(pt)
    for pt in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], pt) <= 0:
            upper.pop()
        upper.append(pt)
    hull = np.array(lower[:-1] + upper[:-1])
    return float(np.hypot(*(np.roll(hull, -1, axis=0) - hull).T).sum())


@dataclass
class CurveTest:
    """Evidence that points lie on one closed invariant curve (see the module docstring)."""
    closed: bool
    points: int
    length_ratio: float      # polygon length / convex hull perimeter
    max_gap: float           # largest gap / polygon length
    order_kept: float        # share of neighbour pairs whose images are neighbours again
    rotation_number: float   # mean angle advance per return / 2 pi, in [0, 1)
    gap_abs: float           # largest gap in the scaled coordinates

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def closed_curve(points: np.ndarray, length_ratio: float = CURVE_LENGTH_RATIO,
                 max_gap: float = CURVE_MAX_GAP, order: float = CURVE_ORDER) -> CurveTest:
    """Closed-curve test of one set of points in orbit order (point k+1 is the return of k)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    m = len(p)
    span = np.ptp(p, axis=0)
    if m < 3 or np.any(span <= 0):
        return CurveTest(False, m, math.inf, 1.0, 0.0, math.nan, math.inf)
    q = (p - p.min(axis=0)) / span
    c = q.mean(axis=0)
    theta = np.arctan2(q[:, 1] - c[1], q[:, 0] - c[0])
    idx = np.argsort(theta, kind="stable")
    ring = q[idx]
    d = np.hypot(*(np.roll(ring, -1, axis=0) - ring).T)
    L = float(d.sum())
    hull = _hull_perimeter(q)
    ratio = L / hull if hull > 0 else math.inf
    gap = float(d.max() / L) if L > 0 else 1.0
    # cyclic order kept by the return map: neighbours (a, b) on the ring -> (a+1, b+1)
    rank = np.empty(m, int)
    rank[idx] = np.arange(m)
    a, b = idx, np.roll(idx, -1)
    ok = (a < m - 1) & (b < m - 1)
    step = (rank[b[ok] + 1] - rank[a[ok] + 1]) % m
    kept = float(np.mean((step >= 1) & (step <= 3))) if ok.any() else 0.0
    adv = np.mod(np.diff(np.unwrap(theta)), 2 * np.pi)
    rho = float(np.mean(adv) / (2 * np.pi))
    closed = bool(ratio <= length_ratio and gap <= max_gap and kept >= order)
    return CurveTest(closed, m, float(ratio), gap, kept, rho, float(d.max()))


def invariant_curves(points: np.ndarray, max_fold: int = MAX_QP_FOLD,
                     min_points: int = MIN_CURVE_POINTS) -> tuple[int, list[CurveTest]] | None:
    """Smallest n <= max_fold such that the points lie on n closed invariant curves visited in
    turn (points j, j+n, j+2n, ... on curve j), or None. Returns (n, [CurveTest per curve])."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    for n in range(1, max_fold + 1):
        subsets = [p[j::n] for j in range(n)]
        if min(len(s) for s in subsets) < min_points:
            break
        tests = [closed_curve(s) for s in subsets]
        if not all(t.closed for t in tests):
            continue
        if n > 1:
            scale = attractor_size(p)
            gap = 2 * max(t.gap_abs * float(np.ptp(s, axis=0).max()) for t, s in
                          zip(tests, subsets))
            apart = all(np.abs(subsets[i][:, None, :] - subsets[j][None, :, :]).max(axis=2)
                        .min() > max(gap, 1e-9 * scale)
                        for i in range(n) for j in range(i + 1, n))
            if not apart:
                continue
        return n, tests
    return None


def lyapunov_stderr(block_exponents: np.ndarray | list[float]) -> float:
    """Standard error of the mean of per-block exponents (blocks of equal length)."""
    b = np.asarray(block_exponents, dtype=float)
    b = b[np.isfinite(b)]
    if len(b) < 2:
        return 0.0
    return float(b.std(ddof=1) / math.sqrt(len(b)))


def classify(points: np.ndarray, lyapunov: float, stderr: float = 0.0, *, rtol: float = RTOL_RETURN,
             abs_scale: float = ABS_SCALE, max_period: int = MAX_PERIOD,
             min_returns: int = MIN_RETURNS, lyap_chaos: float = LYAP_CHAOS,
             rgap: float = RGAP_CLUSTER) -> Classification:
    """Classify the motion; see the module docstring for the rules and thresholds."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    notes: list[str] = []
    if not np.all(np.isfinite(p)) or not math.isfinite(lyapunov):
        return Classification("diverged", None, float("nan"), float("nan"), float("nan"), 0, 0,
                              float(lyapunov), float(stderr), ["non-finite values"])
    n, size, tol, r = detect_period(p, rtol, abs_scale, max_period, min_returns)
    finite = np.isfinite(r)
    best_n = int(np.argmin(np.where(finite, r, np.inf))) + 1 if finite.any() else 0
    clusters = count_clusters(p, rgap, abs_scale)
    zero_band = max(lyap_chaos, 3.0 * stderr)
    if n is not None:
        if lyapunov > zero_band:
            notes.append("period closes but exponent clearly positive")
        return Classification(f"P{n}", n, size, tol, float(r[n - 1] / size), n, clusters,
                              float(lyapunov), float(stderr), notes)
    resid = float(r[best_n - 1] / size) if best_n else float("nan")
    curves = rho = None
    if lyapunov > zero_band:
        cls = CHAOS
    elif lyapunov >= -zero_band:
        qp = invariant_curves(p)
        if qp is not None:
            cls = QP
            curves = qp[0]
            rho = float(np.mean([t.rotation_number for t in qp[1]]))
        else:
            cls = UNRESOLVED
            notes.append("exponent ~ 0 but the points lie on no closed invariant curve: not "
                         "claimed quasi-periodic")
    else:
        cls = UNRESOLVED
        notes.append(f"exponent negative but no period <= {max_period} closes: longer "
                     "transient needed")
    return Classification(cls, None, size, tol, resid, best_n, clusters, float(lyapunov),
                          float(stderr), notes, curves, rho)


def class_order(cls: str) -> tuple[int, int]:
    """Sort key: P1, P2, ..., P64, quasi-periodic, chaos, unresolved, other."""
    if cls.startswith("P") and cls[1:].isdigit():
        return (0, int(cls[1:]))
    return ({QP: 1, CHAOS: 2, UNRESOLVED: 3}.get(cls, 4), 0)
