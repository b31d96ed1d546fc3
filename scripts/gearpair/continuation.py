"""Pseudo-arclength continuation of periodic orbits of the GearPair FMU in one parameter.

A branch is a curve of solutions (y, p) of F(y, p) = P^n(y; p) − y = 0, where P^n is the
n-fold Poincaré map of :mod:`gearpair.shooting` (y = (x, v) at t = 0, forcing phase 0) and p the
branch parameter (xi or omega, or any other model parameter). Unknowns are scaled as
u = (x, v, p / scale) so that the arclength weighs the state and the parameter alike.

- **Predictor**: the unit tangent t of the branch, the null vector of the 2 × 3 Jacobian
  [M − I, ∂F/∂p] (M from the FMU's state-transition matrix, ∂F/∂p by central differences of the
  FMU's map), oriented like the previous tangent; u_pred = u + ds·t.
- **Corrector**: Newton on (F(u) = 0, t·(u − u_pred) = 0), the parameter column frozen at the
  predictor, until max |F| <= tol·max(1, ||M||).
- **Step size**: grows ×1.4 after a corrector of <= 3 iterations, shrinks ×0.6 after >= 6;
  halved and retried when the corrector fails, the tangent turns by more than ``max_angle`` or
  the point jumps further than 2·ds; the branch ends below ``ds_min``. A turn above
  ``max_angle`` over a step of at most ``CORNER_DS`` is accepted and reported as a *corner*:
  where an orbit point grazes a contact boundary x = ±b the map is only piecewise smooth (its
  Jacobian changes like the square root of the distance to grazing), and the branch turns
  sharply there.
- **Events** between two points, from sign changes of the test functions
  g_pd = det(M + I) (a multiplier crossing −1: period doubling), g_fold = det(M − I) (crossing
  +1) and the parameter component of the tangent (the branch turns): a fold is g_fold = 0 where
  the branch turns, a branch point g_fold = 0 where it does not. Each is located by the Illinois
  variant of regula falsi on the arclength from the earlier point (every trial point corrected
  onto the branch) to |g| <= 1e-10. A test function that jumps across zero instead of passing
  through it (the map is only piecewise smooth: a grazing contact) is reported as such.
- **Grazings**: the extrema of x over each orbit (:func:`gearpair.grazing.orbit_extrema`) are
  matched between neighbouring points (same kind, same boundary, nearby times); where the
  signed gap of an extremum to its boundary x = ±b changes sign, the orbit grazes the boundary
  in between, located like the other events with the gap measured from every sub-step around
  the extremum (:func:`gearpair.grazing.refine`) as the test function, to |gap| <= 1e-10.
- **Branch switching** at a period doubling: period-2n shooting from the doubling point moved
  along the eigenvector of the multiplier −1 (the doubled orbit's two halves), the first
  tangent that eigenvector; so cascades are followed up to ``max_period``. A branch of even
  period n whose P^(n/2)(y) − y changes sign has passed through a period-n/2 orbit: a doubled
  branch returning to its parent at another period doubling (a "bubble"). It ends there,
  joined to that located period doubling, which is then not switched to a second time.
- **Ends**: the range of the parameter, |μ| above ``max_multiplier``, a closed branch (an
  isola), the point budget, or a corrector failing at ``ds_min``; each branch says which.

Every FMU evaluation restarts the instance at t = 0 with the parameter of the point (omega is a
fixed parameter of the FMU, settable only before initialisation: each evaluation re-initialises
anyway, so continuation in omega costs the same as in xi).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .driver import FMUError, InputError
from .parallel import FMU
from .shooting import (
    DEFAULT_TOL,
    PoincareMap,
    ShootingError,
    State,
    minimal_period,
    multiplier_kind,
    newton,
    scale_of,
    sorted_multipliers,
)

if TYPE_CHECKING:
    from .grazing import Extremum

DEFAULT_DS = 0.02             # first step (scaled arclength)
DEFAULT_DS_MIN = 1e-5
DEFAULT_DS_MAX = 0.02
DEFAULT_MAX_POINTS = 400      # per branch
DEFAULT_MAX_PERIOD = 16       # branch switching at period doublings up to this period
DEFAULT_MAX_MULTIPLIER = 1e3   # a branch ends where its orbit gets this unstable
MAX_CORRECTOR = 8
MAX_ANGLE = 0.5               # radians between consecutive tangents
CORNER_DS = 1e-3              # below this step a larger turn is accepted as a corner
EVENT_TOL = 1e-10             # |g| at a located event
MATCH_TOL = 1e-6              # two orbits are the same when their points agree to this

PD, FOLD, BRANCH_POINT, CORNER = "period doubling", "fold", "branch point", "corner"
GRAZING = "grazing"
GRAZING_SHIFT = 0.25          # extrema of neighbouring orbits match within this many periods


@dataclass
class Point:
    """One orbit on a branch."""

    value: float                 # the branch parameter
    y: np.ndarray                # (x, v) at t = 0
    monodromy: np.ndarray        # DP^n(y)
    residual: float              # max |P^n(y) − y|
    tangent: np.ndarray          # unit tangent in scaled coordinates (x, v, p / scale)
    points: np.ndarray           # (n, 2) the orbit's Poincaré points, y first
    extrema: list[Extremum] | None = field(default=None, repr=False)   # when asked (grazing)

    @property
    def multipliers(self) -> np.ndarray:
        return sorted_multipliers(self.monodromy)

    @property
    def stable(self) -> bool:
        return bool(np.abs(self.multipliers).max() < 1.0)

    @property
    def g_pd(self) -> float:
        """det(M + I) = (1 + μ1)(1 + μ2): zero where a multiplier is −1."""
        return float(np.linalg.det(self.monodromy + np.eye(2)))

    @property
    def g_fold(self) -> float:
        """det(M − I) = (1 − μ1)(1 − μ2): zero where a multiplier is +1."""
        return float(np.linalg.det(self.monodromy - np.eye(2)))


#: an event as Tracer locates it: (kind, point before, point after, located point, test, smooth)
LocatedEvent = tuple[str, "Point", "Point", "Point", float, bool]
#: an event as Tracer finds it: a located one; a grazing with its extremum
#: (grazing.Extremum.to_dict()) as a seventh item
RawEvent = LocatedEvent | tuple[str, "Point", "Point", "Point", float, bool, dict[str, Any]]


@dataclass
class Event:
    """A located bifurcation on a branch."""

    kind: str                    # PD, FOLD, BRANCH_POINT, CORNER or GRAZING
    branch: int
    n: int
    value: float
    point: Point
    bracket: tuple[float, float]  # parameter values of the two branch points around it
    test: float                  # the test function at the located point (CORNER: the turn;
    #                              GRAZING: the gap of the extremum to its boundary)
    smooth: bool                 # False: the test function jumped across zero (grazing)
    eigenvector: np.ndarray | None = None     # of the multiplier −1 (period doubling)
    child: int | None = None     # the doubled branch switched to here
    extremum: dict[str, Any] | None = None   # GRAZING: the grazing extremum (time, x, kind,
    #                                          boundary, gap)

    def to_dict(self) -> dict[str, Any]:
        mu = self.point.multipliers
        return {"kind": self.kind, "branch": self.branch, "n": self.n, "value": self.value,
                "y": self.point.y.tolist(), "points": self.point.points.tolist(),
                "multipliers": [[float(m.real), float(m.imag)] for m in mu],
                "bracket": [float(b) for b in self.bracket], "test": self.test,
                "smooth": self.smooth, "child": self.child,
                "eigenvector": None if self.eigenvector is None else
                [float(u) for u in self.eigenvector],
                "extremum": self.extremum}


@dataclass
class Branch:
    """A continued branch of period-n orbits, ordered along its arclength."""

    id: int
    n: int
    param: str
    points: list[Point] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    origin: str = ""
    parent: int | None = None
    ends: list[str] = field(default_factory=lambda: ["", ""])
    evaluations: int = 0

    def to_dict(self) -> dict[str, Any]:
        mus = [p.multipliers for p in self.points]
        return {"id": self.id, "n": self.n, "param": self.param, "origin": self.origin,
                "parent": self.parent, "ends": list(self.ends),
                "evaluations": self.evaluations,
                "values": [p.value for p in self.points],
                "y": [p.y.tolist() for p in self.points],
                "points": [p.points.tolist() for p in self.points],
                "multipliers": [[[float(m.real), float(m.imag)] for m in mu] for mu in mus],
                "stable": [bool(np.abs(mu).max() < 1.0) for mu in mus],
                "kind": [multiplier_kind(mu) for mu in mus],
                "residual": [p.residual for p in self.points],
                "events": [e.to_dict() for e in self.events]}


class Tracer:
    """Continuation of the fixed points of one n-fold map in one parameter (see the module
    docstring). ``bounds`` = (lo, hi) of the parameter; ``scale`` its unit in the arclength."""

    def __init__(self, pmap: PoincareMap, name: str, bounds: tuple[float, float], scale: float,
                 tol: float = DEFAULT_TOL, ds_min: float = DEFAULT_DS_MIN,
                 ds_max: float = DEFAULT_DS_MAX, max_angle: float = MAX_ANGLE,
                 max_multiplier: float = DEFAULT_MAX_MULTIPLIER, grazing: bool = True) -> None:
        self.pmap, self.name = pmap, name
        self.grazing = bool(grazing)
        self.max_multiplier = float(max_multiplier)
        self.lo, self.hi = float(bounds[0]), float(bounds[1])
        self.scale = float(scale)
        self.tol, self.ds_min, self.ds_max, self.max_angle = tol, ds_min, ds_max, max_angle
        self.crossing: tuple[Point, Point] | None = None   # around a period-n/2 orbit: trace

    @property
    def n(self) -> int:
        return self.pmap.n

    # -- coordinates ----------------------------------------------------------------------
    def at(self, p: float) -> dict[str, Any]:
        """The keyword arguments of a map evaluation at parameter value p."""
        return {self.name: p}

    def u(self, y: State, p: float) -> np.ndarray:
        return np.array([y[0], y[1], p / self.scale])

    def split(self, u: np.ndarray) -> tuple[np.ndarray, float]:
        return u[:2].copy(), float(u[2] * self.scale)

    def residual(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        y, p = self.split(u)
        return self.pmap.residual(y, **self.at(p))

    def column(self, u: np.ndarray, value: float | None = None) -> np.ndarray:
        """∂F/∂p in scaled units (the FMU's map by central differences)."""
        y, p = self.split(u)
        p = p if value is None else value
        derivative: np.ndarray = self.pmap.parameter_derivative(y, self.name, p) * self.scale
        return derivative

    @staticmethod
    def null_vector(jac: np.ndarray, ref: np.ndarray | None = None) -> np.ndarray:
        """Unit null vector of the 2 × 3 Jacobian, oriented along ``ref``."""
        t = np.cross(jac[0], jac[1])
        norm = float(np.linalg.norm(t))
        if not norm > 0.0:
            raise ShootingError("the branch's Jacobian is rank deficient (a branch point)")
        t /= norm
        if ref is not None and float(t @ ref) < 0.0:
            t = -t
        return t

    def make_point(self, u: np.ndarray, f: np.ndarray, m: np.ndarray, ref: np.ndarray | None,
                   value: float | None = None) -> Point:
        """A Point at the corrected u: exact parameter column, tangent, orbit points
        (``value``: the parameter exactly, when u's scaled coordinate rounds it)."""
        y, p = self.split(u)
        if value is not None:
            p = float(value)
            u = self.u(y, p)
        col = self.column(u, p)
        jac = np.c_[m - np.eye(2), col]
        t = self.null_vector(jac, ref)
        pts = self.pmap.points(y, **self.at(p))
        return Point(value=p, y=y, monodromy=m, residual=float(np.abs(f).max()), tangent=t,
                     points=pts[:-1])

    # -- corrector ------------------------------------------------------------------------
    def correct(self, u_ref: np.ndarray, t: np.ndarray, sigma: float,
                max_iter: int = MAX_CORRECTOR
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int] | None:
        """Newton on F(u) = 0, t·(u − u_ref) = sigma from u_ref + sigma·t. Returns
        (u, F, M, iterations) or None."""
        u = np.asarray(u_ref, float) + sigma * t
        try:
            f, m = self.residual(u)
            col = self.column(u)
        except FMUError:
            return None
        for it in range(1, max_iter + 1):
            g = np.r_[f, t @ (u - u_ref) - sigma]
            a = np.vstack([np.c_[m - np.eye(2), col], t])
            try:
                du = np.linalg.solve(a, -g)
            except np.linalg.LinAlgError:
                return None
            if not np.all(np.isfinite(du)):
                return None
            u = u + du
            try:
                f, m = self.residual(u)
            except FMUError:
                return None
            if float(np.abs(f).max()) <= self.tol * scale_of(m):
                return u, f, m, it
        return None

    def fixed_value(self, guess_u: np.ndarray, p: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The branch point at parameter p from a guess (Newton at fixed p). Returns
        (u, F, M) or None."""
        y, _ = self.split(guess_u)
        try:
            y, m, r, _ = newton(self.pmap, y, self.tol, **self.at(p))
        except ShootingError:
            return None
        u = self.u(y, p)
        f, m = self.residual(u)
        return u, f, m

    # -- tracing --------------------------------------------------------------------------
    def step(self, a: Point, ds: float) -> tuple[Point, int, float] | None:
        """One predictor-corrector step from a; returns (Point, corrector iterations, the
        angle between the two tangents) or None."""
        ua = self.u(a.y, a.value)
        got = self.correct(ua, a.tangent, ds)
        if got is None:
            return None
        u, f, m, it = got
        if float(np.abs(u - ua).max()) > 2.0 * ds:
            return None
        try:
            b = self.make_point(u, f, m, a.tangent)
        except (FMUError, ShootingError):
            return None
        angle = math.acos(float(np.clip(b.tangent @ a.tangent, -1.0, 1.0)))
        if angle > self.max_angle and ds > CORNER_DS:
            return None
        return b, it, angle

    def trace(self, start: Point, ds: float, max_points: int, first_segment_folds: bool = True,
              progress: Callable[[], object] | None = None,
              known: Callable[[Point], int | None] | None = None
              ) -> tuple[list[Point], list[RawEvent], str]:
        """Points from ``start`` along its tangent until the parameter leaves its bounds, the
        orbit's period collapses, the branch closes, the step gets too small, the largest
        multiplier exceeds ``max_multiplier`` (a strongly unstable orbit: the corrector needs
        ever smaller steps there, and such an orbit shapes no observable motion) or
        ``max_points``; or where ``known(point)`` names a branch already computed that
        holds the orbit (the rest of the way is that branch). Returns (points, events as
        (kind, a, b, located point, test, smooth), reason)."""
        pts = [start]
        events: list[RawEvent] = []
        self.crossing = None
        ds = min(ds, self.ds_max)
        while len(pts) < max_points:
            a = pts[-1]
            got = self.step(a, ds)
            if got is None:
                ds *= 0.5
                if ds < self.ds_min:
                    return pts, events, (f"corrector failed (step below {self.ds_min:g}) at "
                                         f"{self.name} = {a.value:.6g}")
                continue
            b, it, angle = got
            if not self.lo <= b.value <= self.hi:
                edge = self.edge_point(a, b)
                if edge is not None:
                    self.detect(a, edge, events, first_segment_folds or len(pts) > 1)
                    pts.append(edge)
                bound = self.hi if b.value > self.hi else self.lo
                return pts, events, f"reached {self.name} = {bound:g}"
            ha, hb = self.halves(a), self.halves(b)
            if ha is not None and (hb is None or float(ha @ hb) < 0.0):
                # P^(n/2)(y) - y changed sign: the branch went through a period-n/2 orbit, a
                # period doubling of the period-n/2 branch, where a doubled branch ends. That
                # point is a branch point of P^n (singular for the corrector): the branch
                # stops before it (the caller joins it to the located period doubling)
                self.crossing = (a, b)
                return pts, events, (f"meets the period-{self.n // 2} branch at a period "
                                     f"doubling between {self.name} = {a.value:.6g} and "
                                     f"{b.value:.6g}")
            d = minimal_period(np.vstack([b.points, b.points[:1]]))
            if d < self.n:
                return pts, events, (f"the orbit became period-{d} at {self.name} = "
                                     f"{b.value:.6g} (the branch meets a period-{d} branch)")
            self.detect(a, b, events, first_segment_folds or len(pts) > 1)
            if angle > self.max_angle:
                # a corner: the tangent turned this much over a step of at most CORNER_DS
                events.append((CORNER, a, b, b, angle, False))
            pts.append(b)
            if progress is not None:
                progress()
            big = float(np.abs(b.multipliers).max())
            if big > self.max_multiplier:
                return pts, events, (f"|μ| = {big:.3g} above {self.max_multiplier:g} at "
                                     f"{self.name} = {b.value:.6g}")
            if len(pts) > 4 and self.closes(start, b, ds):
                return pts, events, "the branch closed on itself (an isola)"
            other = known(b) if known is not None else None
            if other is not None:
                return pts, events, f"joins branch {other} at {self.name} = {b.value:.6g}"
            if it <= 3:
                ds = min(ds * 1.4, self.ds_max)
            elif it >= 6:
                ds *= 0.6
        return pts, events, f"point budget ({max_points}) used up"

    def halves(self, q: Point) -> np.ndarray | None:
        """P^(n/2)(y) − y of an even period n (None for odd n or where it vanishes)."""
        if self.n % 2:
            return None
        h = q.points[self.n // 2] - q.points[0]
        return h if float(np.abs(h).max()) > 1e-9 else None

    def closes(self, start: Point, b: Point, ds: float) -> bool:
        """b is back at the start orbit (at any of its phase points) near the same value."""
        if abs(b.value - start.value) / self.scale > ds:
            return False
        d = np.abs(start.points - b.y).max(axis=1).min()
        return bool(d < ds)

    def edge_point(self, a: Point, b: Point) -> Point | None:
        """The branch point at the bound between a (inside) and b (outside)."""
        bound = self.hi if b.value > self.hi else self.lo
        w = (bound - a.value) / (b.value - a.value)
        ua, ub = self.u(a.y, a.value), self.u(b.y, b.value)
        got = self.fixed_value(ua + w * (ub - ua), bound)
        if got is None:
            return None
        u, f, m = got
        try:
            return self.make_point(u, f, m, a.tangent, value=bound)
        except (FMUError, ShootingError):
            return None

    # -- events ---------------------------------------------------------------------------
    def detect(self, a: Point, b: Point, events: list[RawEvent], folds: bool = True) -> None:
        """Sign changes of the test functions between a and b, located."""
        if a.g_pd * b.g_pd < 0:
            events.append(self.locate(a, b, lambda q: q.g_pd, PD))
        turn = a.tangent[2] * b.tangent[2] < 0
        if folds and a.g_fold * b.g_fold < 0:
            events.append(self.locate(a, b, lambda q: q.g_fold, FOLD if turn else BRANCH_POINT))
        elif folds and turn:
            events.append(self.locate(a, b, lambda q: q.tangent[2], FOLD))
        if self.grazing:
            self.detect_grazings(a, b, events)

    # -- grazing --------------------------------------------------------------------------
    def extrema_of(self, q: Point) -> list[Extremum]:
        """The extrema of x over the orbit of q (computed once, kept on the point)."""
        if q.extrema is None:
            from .grazing import orbit_extrema

            q.extrema = orbit_extrema(self.pmap.driver, self.params_at(q.value), q.y, self.n)
        return q.extrema

    def params_at(self, value: float) -> dict[str, Any]:
        return dict(self.pmap.params, **{self.name: value})

    def detect_grazings(self, a: Point, b: Point, events: list[RawEvent]) -> None:
        """An extremum of x whose gap to its boundary changes sign between a and b: a grazing,
        located on the branch with the refined gap as the test function."""
        from .grazing import crossings

        period = 2.0 * math.pi / float(self.params_at(a.value)["omega"])
        lap = self.n * period
        try:
            pairs = crossings(self.extrema_of(a), self.extrema_of(b), lap,
                              GRAZING_SHIFT * period)
        except FMUError:
            return
        for e, _f in pairs:
            tracker = ExtremumTracker(self, e.time, e.kind)
            got = self.locate(a, b, tracker.gap, GRAZING)
            if tracker.last is None:
                continue
            q = got[3]
            ext = tracker.at(q)
            events.append(got + (ext.to_dict(),))

    def locate(self, a: Point, b: Point, g: Callable[[Point], float], kind: str
               ) -> LocatedEvent:
        """Zero of g along the branch between a and b (Illinois regula falsi on the arclength
        from a); every trial point is corrected onto the branch."""
        ua = self.u(a.y, a.value)
        s0, s1 = 0.0, float(a.tangent @ (self.u(b.y, b.value) - ua))
        g0, g1 = g(a), g(b)
        best = (abs(g0), a) if abs(g0) < abs(g1) else (abs(g1), b)
        side = 0
        failed, s_fail = 0, 0.0
        for _ in range(60):
            if failed:
                near = s0 if abs(s_fail - s0) < abs(s_fail - s1) else s1
                s = 0.5 * (near + s_fail)
            else:
                s = s1 - g1 * (s1 - s0) / (g1 - g0) if g1 != g0 else 0.5 * (s0 + s1)
                if not min(s0, s1) < s < max(s0, s1):
                    s = 0.5 * (s0 + s1)
            got = self.correct(ua, a.tangent, s)
            if got is None:
                # next to a grazing the FMU's map jumps by ~1e-9 where a sub-step first lands
                # in a shallow contact, and the corrector cannot meet its tolerance there:
                # retry halfway towards the nearer end of the bracket
                failed += 1
                s_fail = s
                if failed > 6:
                    break
                continue
            failed = 0
            u, f, m, _ = got
            try:
                q = self.make_point(u, f, m, a.tangent)
            except (FMUError, ShootingError):
                break
            gq = g(q)
            if abs(gq) < best[0]:
                best = (abs(gq), q)
            if abs(gq) <= EVENT_TOL or abs(s1 - s0) <= 1e-13:
                break
            if gq * g1 < 0:
                s0, g0 = s1, g1
                side = 0
            else:
                g0 = g0 * 0.5 if side == 1 else g0     # Illinois: halve the stale end
                side = 1
            s1, g1 = s, gq
        q = best[1]
        smooth = best[0] <= max(1e-6, 1e-3 * min(abs(g(a)), abs(g(b))))
        return kind, a, b, q, float(g(q)), bool(smooth)


class ExtremumTracker:
    """The gap of one extremum of x (its kind, near a time that follows it along the branch)
    as a test function of branch points (:class:`gearpair.grazing.Follower` on the point's
    orbit); NaN where it cannot be measured."""

    def __init__(self, tracer: Tracer, time: float, kind: str) -> None:
        from .grazing import Follower

        self.tracer = tracer
        self.follower = Follower(tracer.pmap.driver, tracer.n, time, kind)

    @property
    def last(self) -> Extremum | None:
        return self.follower.last

    def at(self, q: Point) -> Extremum:
        return self.follower.at(self.tracer.params_at(q.value), q.y)

    def gap(self, q: Point) -> float:
        try:
            return self.at(q).gap
        except (ValueError, FMUError):
            return math.nan


# ------------------------------------------------------------------------------------------
@dataclass
class Seed:
    """A starting guess: an orbit of period n near y at parameter value."""

    value: float
    y: tuple[float, float]
    n: int
    note: str = ""


def seeds_from_sweep(records: Iterable[Mapping[str, Any]],
                     max_period: int = DEFAULT_MAX_PERIOD,
                     periods: Sequence[int] | None = None,
                     halving: bool = True) -> list[Seed]:
    """Starting guesses from a brute-force sweep (``gearpair.sweep`` records): the last
    Poincaré point of every periodic record of period n <= max_period (and in ``periods`` if
    given), with its period; with ``halving``, for an even n = 2m also the midpoint of the
    orbit's points k and k + m as a guess of the period-m orbit it may have doubled from (then
    unstable, invisible to the sweep). Sorted by period, then by value."""
    out = []
    for r in records:
        n = r.get("period")
        if not n or not r.get("poincare"):
            continue
        pts = np.asarray(r["poincare"], float).reshape(-1, 2)
        where = f"{r['class']} at {r['param']} = {r['value']:.6g}"
        if n <= max_period and (not periods or n in periods):
            out.append(Seed(float(r["value"]), (float(pts[-1, 0]), float(pts[-1, 1])), int(n),
                            f"sweep {r.get('mode', '')} {where}".replace("  ", " ")))
        m = n // 2
        if halving and n % 2 == 0 and len(pts) > m and (not periods or m in periods):
            mid = 0.5 * (pts[-1] + pts[-1 - m])
            out.append(Seed(float(r["value"]), (float(mid[0]), float(mid[1])), m,
                            f"period-halving guess from the sweep's {where}"))
    out.sort(key=lambda s: (s.n, s.value))
    return out


def orbit_distance(a: np.ndarray | Sequence[Any], b: np.ndarray | Sequence[Any]) -> float:
    """Distance of two orbits given by their Poincaré points (any phase, any order): the
    larger of the two directed Hausdorff distances in the max norm."""
    a = np.asarray(a, float).reshape(-1, 2)
    b = np.asarray(b, float).reshape(-1, 2)
    d = np.abs(a[:, None, :] - b[None, :, :]).max(axis=2)
    return float(max(d.min(axis=1).max(), d.min(axis=0).max()))


def same_orbit(a: np.ndarray | Sequence[Any], b: np.ndarray | Sequence[Any],
               tol: float) -> bool:
    """Two orbits given by their Poincaré points (any phase) agree to tol."""
    return orbit_distance(a, b) <= tol


def _interpolated(branch: Branch, value: float) -> list[tuple[int, np.ndarray]]:
    """Orbit points linearly interpolated on every segment of the branch around value."""
    out: list[tuple[int, np.ndarray]] = []
    pts = branch.points
    for i in range(len(pts) - 1):
        a, b = pts[i], pts[i + 1]
        lo, hi = min(a.value, b.value), max(a.value, b.value)
        slack = 1e-12 * max(1.0, abs(value))
        if lo - slack <= value <= hi + slack and a.value != b.value:
            w = (value - a.value) / (b.value - a.value)
            out.append((i, (1 - w) * a.points + w * b.points))
        elif a.value == b.value == value:
            out.append((i, a.points))
    return out


class Continuation:
    """Branches of periodic orbits in one parameter from seeds, with period-doubling cascades.

    Use :func:`continue_orbits`; this class keeps the state (branches, the FMU map, the
    settings) so that tests and the CLI can ask for orbits on the branches afterwards
    (:meth:`orbits_at`)."""

    def __init__(self, fmu: FMU, params: Mapping[str, Any], name: str = "xi",
                 value_range: Sequence[float] = (0.01, 0.2),
                 max_period: int = DEFAULT_MAX_PERIOD, doubling: bool = True,
                 ds: float = DEFAULT_DS, ds_min: float = DEFAULT_DS_MIN,
                 ds_max: float = DEFAULT_DS_MAX, max_points: int = DEFAULT_MAX_POINTS,
                 scale: float | None = None, tol: float = DEFAULT_TOL,
                 max_multiplier: float = DEFAULT_MAX_MULTIPLIER, grazing: bool = True) -> None:
        lo, hi = map(float, value_range)
        if not lo < hi:
            raise InputError(f"the range of {name} needs LO < HI, got {lo:g} {hi:g}")
        if max_period < 1:
            raise InputError(f"max_period must be at least 1, not {max_period}")
        self.fmu, self.name = fmu, name
        self.params = dict(params)
        self.lo, self.hi = lo, hi
        self.max_period, self.doubling = int(max_period), bool(doubling)
        self.ds, self.ds_min, self.ds_max = float(ds), float(ds_min), float(ds_max)
        self.max_points, self.tol = int(max_points), float(tol)
        self.max_multiplier = float(max_multiplier)
        self.grazing = bool(grazing)
        self.scale = float(scale) if scale else (hi - lo) / 2.0
        self.pmap = PoincareMap(fmu, self.params, 1)
        self.params = dict(self.pmap.params)
        self.branches: list[Branch] = []
        self.seed_log: list[dict[str, Any]] = []
        self.seconds: float | None = None

    def tracer(self, n: int) -> Tracer:
        return Tracer(self.pmap.with_period(n), self.name, (self.lo, self.hi), self.scale,
                      self.tol, self.ds_min, self.ds_max, max_multiplier=self.max_multiplier,
                      grazing=self.grazing)

    # -- seeds ----------------------------------------------------------------------------
    def match(self, n: int, value: float, points: np.ndarray
              ) -> tuple[int | None, float, float]:
        """The period-n branch nearest the orbit with these Poincaré points at ``value``, the
        distance between the points (max norm, any phase) and the largest |multiplier| of the
        branch's orbit there: Newton at fixed value from the branch interpolated there.
        (None, inf, nan) when no branch passes within 0.05."""
        best: tuple[int | None, float, float] = (None, math.inf, math.nan)
        for br in self.branches:
            if br.n != n:
                continue
            for _, guess in _interpolated(br, value):
                if orbit_distance(guess, points) > 0.05:
                    continue
                got = self._correct_at(br.n, guess[0], value)
                if got is None:
                    continue
                d = orbit_distance(got[1], points)
                if d < best[1]:
                    best = (br.id, d, float(np.abs(sorted_multipliers(got[2])).max()))
        return best

    def find_on_branches(self, n: int, value: float, points: np.ndarray,
                         tol: float = MATCH_TOL) -> Branch | None:
        """The branch of period n holding the orbit with these points at value, or None."""
        bid, d, _ = self.match(n, value, points)
        return self.branches[bid] if bid is not None and d <= tol else None

    def _correct_at(self, n: int, y: State, value: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float] | None:
        pm = self.pmap.with_period(n)
        at: dict[str, Any] = {self.name: value}
        try:
            y, m, r, _ = newton(pm, y, self.tol, **at)
        except ShootingError:
            return None
        pts = pm.points(y, **at)
        return y, pts[:-1], m, r

    def orbits_at(self, value: float) -> list[dict[str, Any]]:
        """Every orbit of every branch at parameter ``value`` (Newton at fixed value from the
        branch interpolated there): dicts with branch, n, y, points, multipliers, stable."""
        out: list[dict[str, Any]] = []
        for br in self.branches:
            for i, guess in _interpolated(br, value):
                got = self._correct_at(br.n, guess[0], value)
                if got is None:
                    continue
                y, pts, m, r = got
                if any(o["branch"] == br.id and same_orbit(o["points"], pts, MATCH_TOL)
                       for o in out):
                    continue
                mu = sorted_multipliers(m)
                out.append({"branch": br.id, "n": br.n, "segment": i, "y": y, "points": pts,
                            "multipliers": mu, "stable": bool(np.abs(mu).max() < 1.0),
                            "residual": r})
        return out

    # -- branches -------------------------------------------------------------------------
    def add_seed(self, seed: Seed, progress: Callable[[], object] | None = None
                 ) -> dict[str, Any]:
        """Shoot from the seed; if its orbit is on no branch yet, continue it both ways (and
        its period doublings). Returns the seed's log entry."""
        entry: dict[str, Any] = {"value": seed.value, "y": list(seed.y), "n": seed.n,
                                 "note": seed.note}
        self.seed_log.append(entry)
        if not self.lo <= seed.value <= self.hi:
            entry["status"] = "outside the range"
            return entry
        got = self._correct_at(seed.n, seed.y, seed.value)
        if got is None:
            entry["status"] = "shooting did not converge"
            return entry
        y, pts, m, r = got
        d = minimal_period(np.vstack([pts, pts[:1]]))
        n = d
        pts = pts[:d]
        entry["minimal_period"] = d
        if n > self.max_period:
            entry["status"] = f"period {n} above max_period"
            return entry
        br = self.find_on_branches(n, seed.value, pts)
        if br is not None:
            entry["status"] = f"on branch {br.id}"
            return entry
        br = self.new_branch(n, y, seed.value, f"seed: {seed.note}" if seed.note else "seed",
                             progress=progress)
        entry["status"] = f"new branch {br.id}" if br is not None else "continuation failed"
        if br is not None and self.doubling:
            self.follow_doublings(br, progress)
        return entry

    def new_branch(self, n: int, y: State, value: float, origin: str,
                   progress: Callable[[], object] | None = None) -> Branch | None:
        """Continue the period-n orbit through (y, value) in both directions."""
        tr = self.tracer(n)
        before = self.pmap.evaluations
        u = tr.u(y, value)
        try:
            f, m = tr.residual(u)
            p0 = tr.make_point(u, f, m, np.array([0.0, 0.0, 1.0]))
        except (FMUError, ShootingError):
            return None
        known = self._known(n)
        fwd, ev_f, why_f = tr.trace(p0, self.ds, self.max_points, progress=progress,
                                    known=known)
        end_f = self._doubling_end(tr, n)
        ev_b: list[RawEvent] = []
        end_b: tuple[Event, Point] | None = None
        if why_f.startswith("the branch closed"):         # an isola: nothing left behind
            bwd, why_b = [p0], why_f
        else:
            back = Point(p0.value, p0.y, p0.monodromy, p0.residual, -p0.tangent, p0.points)
            bwd, ev_b, why_b = tr.trace(back, self.ds, self.max_points, progress=progress,
                                        known=known)
            end_b = self._doubling_end(tr, n)
        fwd = fwd + ([end_f[1]] if end_f else [])
        bwd = bwd + ([end_b[1]] if end_b else [])
        pts = [Point(q.value, q.y, q.monodromy, q.residual, -q.tangent, q.points)
               for q in bwd[:0:-1]] + fwd
        br = Branch(id=len(self.branches), n=n, param=self.name, points=pts, origin=origin,
                    ends=[why_b, why_f])
        self._add_events(br, ev_b + ev_f)
        for end in (end_f, end_b):
            if end is not None and end[0].child is None:
                end[0].child = br.id
        br.evaluations = self.pmap.evaluations - before
        self.branches.append(br)
        return br

    def _add_events(self, br: Branch, raw: list[RawEvent]) -> None:
        for kind, a, b, q, g, smooth, *extra in raw:
            ev = Event(kind=kind, branch=br.id, n=br.n, value=q.value, point=q,
                       bracket=(min(a.value, b.value), max(a.value, b.value)), test=g,
                       smooth=smooth, extremum=extra[0] if extra else None)
            if kind == PD:
                ev.eigenvector = flip_vector(q.monodromy)
            br.events.append(ev)
        br.events.sort(key=lambda e: e.value)

    def follow_doublings(self, br: Branch, progress: Callable[[], object] | None = None
                         ) -> None:
        """Switch to the doubled branch at every smooth period doubling of ``br`` (and of the
        branches found so), up to max_period."""
        queue = [br]
        while queue:
            b = queue.pop(0)
            for ev in b.events:
                if ev.kind != PD or not ev.smooth or 2 * b.n > self.max_period:
                    continue
                if ev.child is not None:
                    continue
                known = self.find_on_branches(2 * b.n, ev.value,
                                              np.vstack([ev.point.points, ev.point.points]),
                                              tol=1e-4)
                if known is not None:
                    ev.child = known.id
                    continue
                child = self.switch(b, ev, progress)
                if child is not None:
                    ev.child = child.id
                    queue.append(child)

    def switch(self, parent: Branch, ev: Event, progress: Callable[[], object] | None = None
               ) -> Branch | None:
        """The period-2n branch born at the period doubling ``ev`` of ``parent``."""
        tr = self.tracer(2 * parent.n)
        before = self.pmap.evaluations
        e = ev.eigenvector
        if e is None:
            return None
        t0 = np.array([e[0], e[1], 0.0])
        t0 /= np.linalg.norm(t0)
        u0 = tr.u(ev.point.y, ev.value)
        try:
            f0, m0 = tr.residual(u0)
        except FMUError:
            return None
        start = Point(ev.value, ev.point.y, m0, float(np.abs(f0).max()), t0,
                      np.vstack([ev.point.points, ev.point.points]))
        first = None
        for h in (0.25 * self.ds, 0.05 * self.ds, 0.01 * self.ds, self.ds):
            got = tr.correct(u0, t0, h)
            if got is None:
                continue
            u, f, m, _ = got
            try:
                q = tr.make_point(u, f, m, t0)
            except (FMUError, ShootingError):
                continue
            if minimal_period(np.vstack([q.points, q.points[:1]])) == 2 * parent.n:
                first = q
                break
        if first is None:
            return None
        pts, raw, why = tr.trace(first, self.ds, self.max_points, progress=progress,
                                 known=self._known(2 * parent.n))
        end = self._doubling_end(tr, 2 * parent.n)
        if end is not None:
            pts.append(end[1])
        br = Branch(id=len(self.branches), n=2 * parent.n, param=self.name,
                    points=[start] + pts, parent=parent.id,
                    origin=f"period doubling of branch {parent.id} (P{parent.n}) at "
                           f"{self.name} = {ev.value:.6g}",
                    ends=[f"born at the period doubling of branch {parent.id}", why])
        if len(pts) > 1:     # the segment start -> first is tested too (no fold test there)
            tr.detect(start, first, raw, folds=False)
        self._add_events(br, raw)
        if end is not None and end[0].child is None:
            end[0].child = br.id
        br.evaluations = self.pmap.evaluations - before
        self.branches.append(br)
        return br

    def _known(self, n: int) -> Callable[[Point], int | None]:
        """known(point) for Tracer.trace: the id of a computed period-n branch holding the
        point's orbit (Newton at its value from that branch), else None."""
        def known(q: Point) -> int | None:
            bid, d, _ = self.match(n, q.value, q.points)
            return bid if bid is not None and d <= MATCH_TOL else None
        return known

    def _doubling_end(self, tr: Tracer, n: int) -> tuple[Event, Point] | None:
        """After a trace that stopped at a crossing of a period-n/2 orbit (``tr.crossing``):
        the located period doubling of a period-n/2 branch there, and the branch point to
        end on (the doubled orbit, its points twice). None if no such event is known."""
        if tr.crossing is None or n % 2:
            return None
        a, b = tr.crossing
        lo, hi = sorted((a.value, b.value))
        slack = (hi - lo) + self.ds_max * self.scale     # b may have jumped off the branch
        mid = 0.5 * (a.points[: n // 2] + a.points[n // 2:])
        near = [ev for br in self.branches if br.n == n // 2 for ev in br.events
                if ev.kind == PD and lo - slack <= ev.value <= hi + slack
                and orbit_distance(ev.point.points, mid) < 0.05]
        if not near:
            return None
        ev = min(near, key=lambda e: abs(e.value - a.value))      # the nearest doubling
        q = ev.point
        f, m = tr.residual(tr.u(q.y, q.value))
        return ev, Point(q.value, q.y, m, float(np.abs(f).max()), a.tangent,
                         np.vstack([q.points, q.points]))

    def events(self) -> list[Event]:
        return sorted((e for b in self.branches for e in b.events), key=lambda e: e.value)

    def to_dict(self) -> dict[str, Any]:
        seconds = self.seconds
        return {"meta": {"study": "periodic orbits: shooting and continuation",
                         "param": self.name, "range": [self.lo, self.hi],
                         "params": dict(self.params), "max_period": self.max_period,
                         "doubling": self.doubling, "ds": self.ds, "ds_min": self.ds_min,
                         "ds_max": self.ds_max, "max_points": self.max_points,
                         "scale": self.scale, "tol": self.tol,
                         "max_multiplier": self.max_multiplier, "grazing": self.grazing,
                         "evaluations": self.pmap.evaluations, "seconds": seconds,
                         "fmu": self.fmu if isinstance(self.fmu, str) else None},
                "branches": [b.to_dict() for b in self.branches],
                "events": [e.to_dict() for e in self.events()],
                "seeds": self.seed_log}


def flip_vector(m: np.ndarray) -> np.ndarray:
    """Unit eigenvector of the real eigenvalue of m nearest −1."""
    w, v = np.linalg.eig(np.asarray(m, float))
    k = int(np.argmin(np.abs(w + 1.0)))
    e = np.real(v[:, k])
    unit: np.ndarray = e / np.linalg.norm(e)
    return unit


def continue_orbits(fmu: FMU, params: Mapping[str, Any], name: str = "xi",
                    value_range: Sequence[float] = (0.01, 0.2), seeds: Iterable[Seed] = (), *,
                    max_period: int = DEFAULT_MAX_PERIOD, doubling: bool = True,
                    ds: float = DEFAULT_DS, ds_min: float = DEFAULT_DS_MIN,
                    ds_max: float = DEFAULT_DS_MAX, max_points: int = DEFAULT_MAX_POINTS,
                    scale: float | None = None, tol: float = DEFAULT_TOL,
                    max_multiplier: float = DEFAULT_MAX_MULTIPLIER, grazing: bool = True,
                    progress: bool = True) -> Continuation:
    """Branches of periodic orbits of the FMU in parameter ``name`` over ``value_range``.

    ``seeds``: :class:`Seed` guesses (e.g. :func:`seeds_from_sweep` of a brute-force sweep, or
    a guess of an unstable orbit); each is shot at its value, and an orbit that lies on no
    branch yet is continued both ways, its period doublings switched to (``doubling``) up to
    ``max_period``; with ``grazing``, the grazings of every branch are located too. Returns
    the :class:`Continuation` (``.branches``, ``.events()``,
    ``.to_dict()``, ``.orbits_at(value)``)."""
    from tqdm import tqdm

    fmu = os.path.abspath(fmu) if isinstance(fmu, str) else fmu
    c = Continuation(fmu, params, name, value_range, max_period, doubling, ds, ds_min, ds_max,
                     max_points, scale, tol, max_multiplier, grazing)
    seeds = list(seeds)
    t0 = time.time()
    bar = tqdm(total=len(seeds), desc=f"orbits in {name}", unit="seed", disable=not progress)
    points = [0]

    def tick() -> None:
        points[0] += 1
        if points[0] % 20 == 0:
            bar.set_postfix(branches=len(c.branches), points=points[0], refresh=False)
            bar.refresh()

    try:
        for s in seeds:
            c.add_seed(s, progress=tick)
            bar.set_postfix(branches=len(c.branches), points=points[0], refresh=False)
            bar.update(1)
    finally:
        bar.close()
    c.seconds = round(time.time() - t0, 2)
    return c
