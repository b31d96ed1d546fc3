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
   - **quasi-periodic** when ``|lambda| <= max(LYAP_CHAOS, 3 * stderr)`` (zero within its error);
     the points then do not repeat but lie on closed curves; the number of curves is estimated by
     :func:`count_clusters`;
   - **unresolved** when lambda is clearly negative although the points do not repeat: an attracting
     orbit of period > 64 or a transient that has not died out. Such points are reported as such and
     should be re-run with a longer transient; they are never forced into another class.

:func:`count_clusters` counts connected groups of Poincaré points by single linkage with a gap of
``RGAP_CLUSTER`` (= 5 %) of the attractor size: n points for period-n, n closed curves for an
n-fold quasi-periodic motion (if they are sampled densely enough), and one or a few patches for
chaos. It is descriptive evidence for the report, not part of the decision.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

RTOL_RETURN = 1e-3
ABS_SCALE = 1e-3
MAX_PERIOD = 64
MIN_RETURNS = 4
LYAP_CHAOS = 2e-3
RGAP_CLUSTER = 0.05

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

    def to_dict(self):
        d = asdict(self)
        d["class"] = d.pop("cls")
        return d


def attractor_size(points: np.ndarray, abs_scale: float = ABS_SCALE) -> float:
    """max(ptp(x), ptp(v)) of the points, at least ``abs_scale``."""
    p = np.asarray(points, dtype=float)
    if p.size == 0:
        return abs_scale
    return float(max(np.ptp(p[:, 0]), np.ptp(p[:, 1]), abs_scale))


def return_residuals(points: np.ndarray, max_period: int = MAX_PERIOD,
                     min_returns: int = MIN_RETURNS) -> np.ndarray:
    """r[n-1] = max_k |p_{k+n} - p_k|_inf for n = 1..max_period (inf where too few returns)."""
    p = np.asarray(points, dtype=float)
    k = len(p)
    r = np.full(max_period, np.inf)
    for n in range(1, max_period + 1):
        if k - n < min_returns:
            break
        d = np.abs(p[n:] - p[:-n]).max()
        r[n - 1] = d
    return r


def detect_period(points: np.ndarray, rtol: float = RTOL_RETURN, abs_scale: float = ABS_SCALE,
                  max_period: int = MAX_PERIOD, min_returns: int = MIN_RETURNS):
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
    """Number of single-linkage groups with a linking gap of ``rgap * size``."""
    p = np.asarray(points, dtype=float)
    if len(p) == 0:
        return 0
    if len(p) == 1:
        return 1
    size = attractor_size(p, abs_scale)
    # distances normalised by the common size (not per axis: a flat attractor stays flat),
    # Chebyshev metric like the return test
    from scipy.cluster.hierarchy import fcluster, linkage
    z = linkage(p / size, method="single", metric="chebyshev")
    labels = fcluster(z, t=rgap, criterion="distance")
    return int(labels.max())


def lyapunov_stderr(block_exponents) -> float:
    """Standard error of the mean of per-block exponents (blocks of equal length)."""
    b = np.asarray(block_exponents, dtype=float)
    b = b[np.isfinite(b)]
    if len(b) < 2:
        return 0.0
    return float(b.std(ddof=1) / math.sqrt(len(b)))


def classify(points, lyapunov: float, stderr: float = 0.0, *, rtol: float = RTOL_RETURN,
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
    if lyapunov > zero_band:
        cls = CHAOS
    elif lyapunov >= -zero_band:
        cls = QP
    else:
        cls = UNRESOLVED
        notes.append("exponent negative but no period <= %d closes: longer transient needed"
                     % max_period)
    return Classification(cls, None, size, tol, resid, best_n, clusters, float(lyapunov),
                          float(stderr), notes)


def class_order(cls: str) -> tuple:
    """Sort key: P1, P2, ..., P64, quasi-periodic, chaos, unresolved, other."""
    if cls.startswith("P") and cls[1:].isdigit():
        return (0, int(cls[1:]))
    return ({QP: 1, CHAOS: 2, UNRESOLVED: 3}.get(cls, 4), 0)
