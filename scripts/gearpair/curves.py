"""Bifurcation curves in two parameters: the study behind ``gearpair curves``.

A period doubling, a fold or a grazing of a period-n orbit located on a branch in one parameter
P (:mod:`gearpair.orbits`) is a point of a curve in the plane of two parameters (P, Q). The
curve is continued as the solution set of an *extended system* in the four unknowns
u = (x, v, P / s_P, Q / s_Q) (s_P, s_Q: half the two ranges, so that the arclength weighs the
state and both parameters alike):

    F(y, P, Q) = P^n(y; P, Q) − y = 0        (the orbit: a fixed point of the n-fold map)
    g(y, P, Q) = 0                            (the bifurcation)

with g = det(M − I) for a fold (a multiplier at +1), g = det(M + I) for a period doubling (a
multiplier at −1), M = DP^n(y) the monodromy matrix from the FMU's state-transition matrix, and
for a grazing g = the signed gap between one extremum of x on the orbit and its boundary ±b
(:func:`gearpair.grazing.refine`, measured from every sub-step around the extremum).

**Jacobian.** The 3 × 4 Jacobian is [M − I, ∂F/∂P, ∂F/∂Q; ∂g/∂y, ∂g/∂P, ∂g/∂Q]: M is the
FMU's matrix, every other entry a central difference of FMU runs (state ± h, each parameter
± h·max(1, |value|), h = ``FD_STEP`` = 1e-6; forward differences where a parameter would go
below zero). ∂g/∂y for a fold or a period doubling differences the FMU's M itself (its second
derivative is not an FMU output). Their accuracy is controlled where each curve starts: the
Jacobian is formed again with h/10, and the largest difference of the g-row and of the
parameter columns, relative to the row's size, is the curve's ``fd_check`` (a central
difference's truncation error is 100× smaller at h/10 and its rounding error 10× larger, so
the difference bounds the error at h as long as rounding stays small at h/10). Measured on the
paper's orbits, the differences of the FMU's matrix are smooth to 1e-9 relative down to
h = 1e-7; ``fd_check`` is below 2e-8 on the fold and period-doubling curves of ANALYSIS.md and
up to 1e-3 on grazing curves, where M changes like the square root of the distance to the
grazing. The points themselves do not depend on h: the Jacobian only steers Newton's method,
which stops on the residuals of F and g (max |F| <= 1e-11·max(1, ||M||),
|g| <= 1e-10·max(1, ||M||)).

**Continuation.** Pseudo-arclength: the predictor u + ds·t along the unit null vector t of the
Jacobian (oriented like the previous one); the corrector Newton on (F, g, t·(u − u_pred)) with
the Jacobian of every iterate; the step grows ×1.4 after a corrector of <= 3 iterations,
shrinks ×0.6 after >= 6, is halved and retried when the corrector fails, the tangent turns
by more than ``MAX_ANGLE`` or the point jumps further than 2·ds; the curve ends below
``ds_min``, where it leaves the box [P range] × [Q range] (the point on the edge is solved
with that parameter fixed), where it closes on itself, or at the point budget.

**Codimension-2 points**, located on the curve (Illinois regula falsi on the arclength, every
trial point corrected onto the curve):

- *cusp* (fold curves): the (P, Q) part of the tangent reverses, i.e. it vanishes and the
  projected curve has a cusp: two fold curves meet there and end (in the extended space it is
  one smooth curve, and the continuation goes through onto the second fold curve). Test
  function: the (P, Q) part of the tangent along its direction before the cusp.
- *generalized period doubling* (period-doubling curves): the doubling changes from
  supercritical (the period-2n orbits are born on the side where the period-n orbit is
  unstable) to subcritical. At every point the period-2n orbit at amplitude ε =
  ``GPD_AMPLITUDE`` and ε/2 along the flip eigenvector is solved for the more transversal
  parameter r (Newton on P^2n(y) = y with the amplitude fixed); its parameter offset is c·ε²
  (Richardson over the two), and κ = c·d|μ|/dr (> 0 supercritical) is the criticality, left
  out where the doubled orbit's contacts differ from the period-n orbit's; a GPD is where κ
  changes sign.
- *meets grazing*: where an extremum of x of the curve's orbit touches ±b (its gap changes
  sign between two points), e.g. "period doubling meets grazing"; on grazing curves also where
  det(M − I) or det(M + I) changes sign ("grazing meets fold", "grazing meets period
  doubling") or a second extremum grazes ("double grazing").

A point whose test function did not reach ``LOCATED`` (relative) is kept with
``located: false``. Through every located point where a curve of another kind passes (not a
double grazing), that curve is continued too (:meth:`CurveStudy.follow_specials`, two
generations), started ``FOLLOW_OFFSET`` to either side of the point, where the map is smooth.

**Across a grazing** the FMU's map is continuous (every contact is located, however short)
but not smooth: M changes like the square root of the contact's depth, so a fold or
period-doubling curve has a corner where it meets a grazing curve, and Newton's method cannot
pass it (its iterates alternate between the sides). Where the corrector fails next to a
grazing, :meth:`CurveTracer.turn_corner` locates the corner on the grazing curve, where the
curve's condition g is smooth (:meth:`CurveTracer.meets_grazing`: a secant on g along the
grazing curve), records it as a located "fold meets grazing" / "period doubling meets
grazing", and continues from it onto the other arm. A grazing whose gap changes sign between
two points of a curve is located the same way (regula falsi on the gap along the curve if that
fails). Only where no corner is found, the older fallbacks: :meth:`CurveTracer.jump` tries
steps of ``JUMP_STEPS`` along the tangent and :meth:`CurveTracer.jump_by_branch` a
one-parameter branch beside the point on which the bifurcation is located again; the point
crossed is then recorded as a special point of kind "crosses grazing" (not a located
codimension-2 point).

The divergence of the vector field is −2ξ, so det M = exp(−2ξnT) < 1 for every orbit: the
codimension-2 points that need both multipliers on the unit circle (Bogdanov–Takens at
(+1, +1), the 1:2 resonance at (−1, −1), fold–flip at (+1, −1), Neimark–Sacker points) cannot
occur in this model, and none is looked for.

**Seeds** come from a one-parameter study in P at the base value of Q and at every value of
``at`` (:func:`gearpair.orbits.periodic_orbits`: its located folds, period doublings and
grazings of period <= ``max_period``); a seed on a curve already traced (the second fold of a
pair joined through a cusp) starts none.

The result (:func:`two_parameter_curves`) is the package's envelope: ``meta`` (parameters,
settings, every curve's ends, seed and ``fd_check``, timing) and ``records``, one per curve
point: ``{"curve", "kind", "n", P, Q, "x", "v", "multipliers", ...}``, codimension-2 points as
records of their own kind on their curve. Strict JSON (:func:`strict`): null, never NaN.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from .continuation import FOLD, GRAZING, PD, orbit_distance
from .driver import FMUError, InputError
from .output import Record, Result
from .parallel import FMU
from .shooting import PoincareMap, State, minimal_period, scale_of, sorted_multipliers

if TYPE_CHECKING:
    from .continuation import Point, RawEvent, Seed, Tracer
    from .grazing import Extremum

CUSP = "cusp"
GPD = "generalized period doubling"
DOUBLE_GRAZING = "double grazing"
CURVE_KINDS = (PD, FOLD, GRAZING)

FD_STEP = 1e-6               # finite-difference step: state absolute, parameters relative
F_TOL = 1e-11                # max |P^n(y) − y| <= F_TOL·max(1, ||M||)
G_TOL = 1e-10                # |g| <= G_TOL·max(1, ||M||)
EVENT_TOL = 1e-9             # |test| where locating a codimension-2 point stops (relative)
LOCATED = 1e-6               # |test| at most this (relative) or the point is "not located"
MAX_CORRECTOR = 8
MAX_ANGLE = 0.5              # radians between consecutive tangents
CORNER_STEPS = (3e-4, 1e-3, 3e-3, 1e-2, 3e-2)   # steps from a corner onto the other arm
SECANT_START = 1e-3          # first trial step along a grazing curve (CurveTracer.meets_grazing)
MAX_SECANT = 30              # secant iterations there
JUMP_STEPS = (1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2)   # steps across a grazing (CurveTracer.jump)
JUMP_ANGLE = 1.2             # the tangent may turn this much across a grazing
NEAR_GRAZING = 1e-4          # an extremum this close to ±b: the curve is at a grazing
MAX_JUMPS = 4                # grazings crossed (corners, jumps) per direction of a curve
DEFAULT_DS = 0.01
DEFAULT_DS_MIN = 1e-6
DEFAULT_DS_MAX = 0.05
DEFAULT_MAX_POINTS = 400
DEFAULT_MAX_PERIOD = 4
DEFAULT_MAX_MULTIPLIER = 1e3
GPD_AMPLITUDE = 1e-2         # amplitude of the doubled orbit for the criticality
SEED_MATCH = 1e-6            # a seed lies on a traced curve: its orbit within this
FOLLOW_GENERATIONS = 2       # curves started from codimension-2 points of curves (see follow)
FOLLOW_OFFSET = 2e-3         # such a curve starts this far (scaled) from the point

CSV_COLUMNS_BASE = ("curve", "kind", "n", "point")
CSV_COLUMNS_TAIL = ("x", "v", "mu1_re", "mu1_im", "mu2_re", "mu2_im", "test", "criticality",
                    "gap_time", "gap_kind", "gap_boundary", "fd_check")

#: a box of (P, Q): ((P lo, P hi), (Q lo, Q hi))
Box = tuple[tuple[float, float], tuple[float, float]]
#: a step of a curve: (point, corrector iterations, the angle between the two tangents)
Step = tuple["CurvePoint", int, float]


# ------------------------------------------------------------------------------------------
# the extended system
@dataclass
class Evaluation:
    """One evaluation of the extended system at (y, P, Q)."""

    end: np.ndarray              # P^n(y)
    monodromy: np.ndarray        # DP^n(y)
    g: float                     # the bifurcation condition


class ExtendedSystem:
    """F(y, P, Q) = P^n(y) − y, g(y, P, Q) for one kind of bifurcation (see the module
    docstring), in the scaled unknowns u = (x, v, P / s_P, Q / s_Q).

    ``extremum`` = (time, kind) names the extremum of x whose gap is g (grazing only); it is
    the one of that kind nearest that time on the orbit, and its time follows the curve (every
    point made by :meth:`CurveTracer.make_point` moves it to that point's extremum)."""

    def __init__(self, pmap: PoincareMap, kind: str, names: tuple[str, str],
                 scales: tuple[float, float], extremum: tuple[float, str] | None = None,
                 fd_step: float = FD_STEP) -> None:
        if kind not in CURVE_KINDS:
            raise InputError(f"unknown curve kind {kind!r} (one of {', '.join(CURVE_KINDS)})")
        if kind == GRAZING and extremum is None:
            raise InputError("a grazing curve needs the extremum (time, kind) that grazes")
        self.pmap, self.kind = pmap, kind
        self.names = (str(names[0]), str(names[1]))
        self.scales = (float(scales[0]), float(scales[1]))
        self.extremum = None if extremum is None else (float(extremum[0]), str(extremum[1]))
        self.fd_step = float(fd_step)

    @property
    def n(self) -> int:
        return self.pmap.n

    # -- coordinates ----------------------------------------------------------------------
    def join(self, y: State, p: float, q: float) -> np.ndarray:
        return np.array([float(y[0]), float(y[1]), p / self.scales[0], q / self.scales[1]])

    def split(self, u: np.ndarray) -> tuple[np.ndarray, float, float]:
        return (np.array(u[:2], float), float(u[2] * self.scales[0]),
                float(u[3] * self.scales[1]))

    def params(self, p: float, q: float) -> dict[str, Any]:
        return dict(self.pmap.params, **{self.names[0]: p, self.names[1]: q})

    # -- evaluations ----------------------------------------------------------------------
    def gap(self, y: State, p: float, q: float) -> Extremum:
        """The tracked extremum of the orbit from y at (P, Q)."""
        from .grazing import refine_near

        if self.extremum is None:
            raise TypeError("only the system of a grazing curve tracks an extremum")
        t, kind = self.extremum
        return refine_near(self.pmap.driver, self.params(p, q), y, self.n, t, kind)

    def evaluate(self, y: State, p: float, q: float) -> Evaluation:
        """P^n(y), M and g at (y, P, Q)."""
        end, m = self.pmap(y, **{self.names[0]: p, self.names[1]: q})
        if self.kind == FOLD:
            g = float(np.linalg.det(m - np.eye(2)))
        elif self.kind == PD:
            g = float(np.linalg.det(m + np.eye(2)))
        else:
            g = self._grazing_gap(y, p, q)
        return Evaluation(end, m, g)

    def condition(self, y: State, p: float, q: float) -> float:
        """g alone at (y, P, Q): a grazing's gap needs no return map."""
        if self.kind == GRAZING:
            return self._grazing_gap(y, p, q)
        return self.evaluate(y, p, q).g

    def _grazing_gap(self, y: State, p: float, q: float) -> float:
        try:
            return float(self.gap(y, p, q).gap)
        except ValueError as e:
            raise FMUError(str(e)) from None

    def residual(self, u: np.ndarray) -> tuple[np.ndarray, Evaluation]:
        y, p, q = self.split(u)
        ev = self.evaluate(y, p, q)
        return np.r_[ev.end - y, ev.g], ev

    def _param_step(self, value: float) -> tuple[float, float]:
        """(h_plus, h_minus) of a parameter: central, forward where value − h < 0."""
        h = self.fd_step * max(1.0, abs(value))
        return h, (0.0 if value - h < 0.0 else h)

    def jacobian(self, u: np.ndarray, step_factor: float = 1.0
                 ) -> tuple[np.ndarray, np.ndarray, Evaluation]:
        """(H(u), the 3 × 4 Jacobian in scaled units, the evaluation at u)."""
        y, p, q = self.split(u)
        base = self.evaluate(y, p, q)
        jac = np.empty((3, 4))
        jac[:2, :2] = base.monodromy - np.eye(2)
        h = self.fd_step * step_factor
        for j in range(2):
            e = np.zeros(2)
            e[j] = h
            hi = self.condition(y + e, p, q)
            lo = self.condition(y - e, p, q)
            jac[2, j] = (hi - lo) / (2.0 * h)
        for k, (value, scale) in enumerate(((p, self.scales[0]), (q, self.scales[1]))):
            hp, hm = self._param_step(value)
            hp, hm = hp * step_factor, hm * step_factor
            args_hi = (p + hp, q) if k == 0 else (p, q + hp)
            up = self.evaluate(y, *args_hi)
            if hm > 0.0:
                args_lo = (p - hm, q) if k == 0 else (p, q - hm)
                dn = self.evaluate(y, *args_lo)
            else:
                dn = base
            jac[:2, 2 + k] = (up.end - dn.end) / (hp + hm) * scale
            jac[2, 2 + k] = (up.g - dn.g) / (hp + hm) * scale
        return np.r_[base.end - y, base.g], jac, base

    def converged(self, h: np.ndarray, m: np.ndarray) -> bool:
        s = scale_of(m)
        return bool(np.abs(h[:2]).max() <= F_TOL * s and abs(h[2]) <= G_TOL * s)

    def fd_check(self, u: np.ndarray) -> float:
        """Largest difference of the Jacobian's finite-difference entries (the g-row, the
        parameter columns) between the steps h and h/10, relative to each row's size."""
        _, a, _ = self.jacobian(u)
        _, b, _ = self.jacobian(u, step_factor=0.1)
        worst = 0.0
        for i in range(3):
            cols = [0, 1, 2, 3] if i == 2 else [2, 3]
            size = max(float(np.abs(a[i]).max()), 1e-300)
            worst = max(worst, float(np.abs(a[i, cols] - b[i, cols]).max()) / size)
        return worst


def polyline_distance(u: State, points: np.ndarray | Sequence[np.ndarray]) -> float:
    """Max-norm distance of u from the polyline through ``points`` (scaled coordinates)."""
    pts = np.asarray(points, float)
    u = np.asarray(u, float)
    if len(pts) == 1:
        return float(np.abs(u - pts[0]).max())
    a, b = pts[:-1], pts[1:]
    d = b - a
    w = np.einsum("ij,ij->i", u - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    w = np.clip(w, 0.0, 1.0)
    return float(np.abs(a + w[:, None] * d - u).max(axis=1).min())


def traced_before(u: np.ndarray, previous: Sequence[CurvePoint], step: float) -> bool:
    """u lies on the part of the curve traced before: within 1 % of ``step`` of its polyline
    (a point 'step' away on an arm that leaves the same corner at an angle θ lies
    step·sin θ away from it)."""
    return polyline_distance(u, [p.u for p in previous]) < 0.01 * step


def null_vector(jac: np.ndarray, ref: np.ndarray | None = None) -> np.ndarray:
    """Unit null vector of the 3 × 4 Jacobian (its last right singular vector), oriented
    along ``ref``."""
    _, sv, vt = np.linalg.svd(jac)
    t: np.ndarray = vt[-1].copy()
    if ref is not None and float(t @ ref) < 0.0:
        t = -t
    return t


# ------------------------------------------------------------------------------------------
# points and curves
@dataclass
class CurvePoint:
    """One point of a curve: the orbit at (P, Q) where the condition holds."""

    u: np.ndarray                # scaled (x, v, P / s_P, Q / s_Q)
    y: np.ndarray
    p: float
    q: float
    monodromy: np.ndarray
    residual: np.ndarray         # (F, g)
    tangent: np.ndarray          # unit, scaled
    jacobian: np.ndarray
    points: np.ndarray           # (n, 2) the orbit's Poincaré points, y first
    extremum: Extremum | None = None   # grazing curves: the tracked extremum
    extrema: list[Extremum] | None = field(default=None, repr=False)
    criticality: float | None = None

    @property
    def multipliers(self) -> np.ndarray:
        return sorted_multipliers(self.monodromy)

    @property
    def g_fold(self) -> float:
        return float(np.linalg.det(self.monodromy - np.eye(2)))

    @property
    def g_pd(self) -> float:
        return float(np.linalg.det(self.monodromy + np.eye(2)))

    def projected(self) -> np.ndarray:
        """The (P, Q) part of the tangent (scaled)."""
        return self.tangent[2:]


@dataclass
class Special:
    """A located codimension-2 point (or other special point) on a curve."""

    kind: str
    point: CurvePoint
    test: float
    note: str = ""
    extremum: tuple[float, str] | None = None   # (time, kind) of the extremum that grazes
    grazing: dict[str, Any] | None = None       # that extremum (Extremum.to_dict()) there
    located: bool = True              # the test function reached LOCATED there

    def seed_kind(self, curve_kind: str) -> str | None:
        """The kind of the other curve through this point: a fold or period-doubling curve
        through a point where a grazing curve meets one, a grazing curve through a point where
        a fold or period-doubling curve grazes; None for a cusp, a generalized period
        doubling, a crossing and a double grazing (the second extremum's grazing curve only
        separates orbits with different contact sequences, no change of stability)."""
        if self.kind.startswith("grazing meets "):
            return self.kind[len("grazing meets "):]
        if self.kind.endswith(" meets grazing"):
            return GRAZING
        return None


@dataclass
class Curve:
    """A traced curve, ordered along its arclength."""

    id: int
    kind: str
    n: int
    points: list[CurvePoint] = field(default_factory=list)
    specials: list[Special] = field(default_factory=list)
    ends: list[str] = field(default_factory=lambda: ["", ""])
    seed: dict[str, Any] = field(default_factory=dict)
    fd_check: float | None = None
    extremum: dict[str, Any] | None = None
    evaluations: int = 0
    seconds: float = 0.0


class CurveTracer:
    """Pseudo-arclength continuation of one extended system in a box of (P, Q)."""

    def __init__(self, system: ExtendedSystem, box: Box, ds_min: float = DEFAULT_DS_MIN,
                 ds_max: float = DEFAULT_DS_MAX, max_multiplier: float = DEFAULT_MAX_MULTIPLIER,
                 criticality: bool = True, grazing: bool = True) -> None:
        self.sys = system
        (self.plo, self.phi), (self.qlo, self.qhi) = box
        self.ds_min, self.ds_max = float(ds_min), float(ds_max)
        self.max_multiplier = float(max_multiplier)
        self.criticality = bool(criticality) and system.kind == PD
        self.grazing = bool(grazing)

    @property
    def n(self) -> int:
        return self.sys.n

    # -- points ---------------------------------------------------------------------------
    def make_point(self, u: np.ndarray, h: np.ndarray, jac: np.ndarray, ev: Evaluation,
                   ref: np.ndarray | None) -> CurvePoint:
        y, p, q = self.sys.split(u)
        t = null_vector(jac, ref)
        pts = self.sys.pmap.points(y, **{self.sys.names[0]: p, self.sys.names[1]: q})
        ext = None
        if self.sys.kind == GRAZING:
            ext = self.sys.gap(y, p, q)
            self.sys.extremum = (ext.time, ext.kind)
        pt = CurvePoint(u=np.array(u, float), y=y, p=p, q=q, monodromy=ev.monodromy,
                        residual=h, tangent=t, jacobian=jac, points=pts[:-1], extremum=ext)
        if self.criticality:
            pt.criticality = criticality(self.sys, pt)
        return pt

    def correct(self, u_ref: np.ndarray, t: np.ndarray, sigma: float,
                max_iter: int = MAX_CORRECTOR
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, Evaluation, int] | None:
        """Newton on (F, g) = 0, t·(u − u_ref) = sigma from u_ref + sigma·t, the Jacobian of
        every iterate. Returns (u, H, J, evaluation, iterations) or None."""
        u = np.asarray(u_ref, float) + sigma * np.asarray(t, float)
        for it in range(max_iter + 1):
            try:
                h, jac, ev = self.sys.jacobian(u)
            except FMUError:
                return None
            if not np.all(np.isfinite(jac)) or not np.all(np.isfinite(h)):
                return None
            if self.sys.converged(h, ev.monodromy) and \
                    abs(float(t @ (u - u_ref)) - sigma) <= 1e-12 + 1e-9 * abs(sigma):
                return u, h, jac, ev, it
            if it == max_iter:
                return None
            a = np.vstack([jac, t])
            rhs = -np.r_[h, t @ (u - u_ref) - sigma]
            try:
                du = np.linalg.solve(a, rhs)
            except np.linalg.LinAlgError:
                return None
            if not np.all(np.isfinite(du)):
                return None
            u = u + du
        return None

    def correct_fixed(self, u_guess: np.ndarray, k: int, value: float,
                      max_iter: int = 12
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, Evaluation] | None:
        """Newton with coordinate k of u (2: P, 3: Q, in unscaled value) held at ``value``.
        Returns (u, H, J, evaluation) or None."""
        u = np.array(u_guess, float)
        u[k] = value / self.sys.scales[k - 2]
        free = [i for i in range(4) if i != k]
        for _ in range(max_iter + 1):
            try:
                h, jac, ev = self.sys.jacobian(u)
            except FMUError:
                return None
            if self.sys.converged(h, ev.monodromy):
                return u, h, jac, ev
            try:
                du = np.linalg.solve(jac[:, free], -h)
            except np.linalg.LinAlgError:
                return None
            if not np.all(np.isfinite(du)):
                return None
            u[free] += du
        return None

    # -- where a fold or period-doubling curve meets a grazing ------------------------------
    def grazing_tracer(self, ext: Extremum) -> CurveTracer:
        """The tracer of the grazing curve of extremum ``ext`` (time, kind) in the same box."""
        gsys = ExtendedSystem(self.sys.pmap, GRAZING, self.sys.names, self.sys.scales,
                              (ext.time, ext.kind), self.sys.fd_step)
        return CurveTracer(gsys, ((self.plo, self.phi), (self.qlo, self.qhi)), self.ds_min,
                           self.ds_max, self.max_multiplier, criticality=False, grazing=False)

    def meets_grazing(self, a: CurvePoint, ext: Extremum, reach: float) -> CurvePoint | None:
        """Where this curve (a fold or period-doubling curve) meets the grazing of ``ext``, an
        extremum of a's orbit: found on the grazing curve, where this curve's condition g
        (det(M ∓ I)) is smooth. The grazing curve's point at a's value of the parameter a moves
        along most (then the other one), then a secant on g along the grazing curve (every
        trial point corrected onto it) to |g| <= G_TOL·max(1, ||M||). Returns that point of the
        grazing curve (its tangent the grazing curve's), or None if it does not converge within
        ``reach`` (scaled) of the start.

        On the fold or period-doubling curve itself this point is a corner: M changes like the
        square root of the contact's depth d, so on the side where the orbit is in contact
        g = g_smooth + c·sqrt(d); the arm there leaves the point tangent to the grazing curve
        (d grows like the square of the distance), the other arm crosses the grazing curve at
        an angle, and Newton's method, whose iterates alternate between the sides, cannot pass
        the point or converge next to it."""
        gtr = self.grazing_tracer(ext)
        scales = self.sys.scales

        def cond(q: CurvePoint) -> float:
            return q.g_fold if self.sys.kind == FOLD else q.g_pd

        order = (2, 3) if abs(a.tangent[2]) >= abs(a.tangent[3]) else (3, 2)
        start = None
        for k in order:
            fixed = gtr.correct_fixed(a.u, k, float(a.u[k] * scales[k - 2]))
            if fixed is None:
                continue
            try:
                start = gtr.make_point(*fixed, a.tangent)
                break
            except FMUError:
                continue
        if start is None:
            return None

        def small(q: CurvePoint) -> bool:
            return abs(cond(q)) <= G_TOL * scale_of(q.monodromy)

        if small(start):
            return start
        s0, g0, s1 = 0.0, cond(start), SECANT_START
        for _ in range(MAX_SECANT):
            got = gtr.correct(start.u, start.tangent, s1)
            if got is None:
                return None
            u, h, jac, ev, _ = got
            try:
                q = gtr.make_point(u, h, jac, ev, start.tangent)
            except FMUError:
                return None
            g1 = cond(q)
            if small(q):
                return q
            if g1 == g0:
                return None
            s0, g0, s1 = s1, g1, s1 - g1 * (s1 - s0) / (g1 - g0)
            if abs(s1) > reach:
                return None
        return None

    def meeting_point(self, a: CurvePoint, ext: Extremum, reach: float
                      ) -> tuple[CurvePoint, CurvePoint, Special] | None:
        """(the grazing curve's point, this curve's point there, the special point "fold meets
        grazing" / "period doubling meets grazing") where this curve meets the grazing of
        ``ext`` (:meth:`meets_grazing`), or None."""
        g = self.meets_grazing(a, ext, reach)
        if g is None or g.extremum is None:
            return None
        try:
            h, jac, ev = self.sys.jacobian(g.u)
        except FMUError:
            return None
        tangent = g.tangent if float(g.tangent @ a.tangent) >= 0.0 else -g.tangent
        pt = CurvePoint(u=np.array(g.u, float), y=g.y, p=g.p, q=g.q, monodromy=ev.monodromy,
                        residual=h, tangent=tangent, jacobian=jac, points=g.points)
        e = g.extremum
        sp = Special(f"{self.sys.kind} meets grazing", pt, float(e.gap),
                     f"the {e.kind}imum of x at t = {e.time:.4f} touches "
                     f"x = {'+' if e.boundary > 0 else '-'}b",
                     extremum=(e.time, e.kind), grazing=e.to_dict(),
                     located=self.sys.converged(h, ev.monodromy))
        return g, pt, sp

    def turn_corner(self, a: CurvePoint, specials: list[Special],
                    previous: list[CurvePoint]) -> tuple[CurvePoint, Extremum, Step] | None:
        """Through the corner where this fold or period-doubling curve meets a grazing, at
        which the corrector has failed from a (:meth:`meets_grazing`: the curve turns there,
        by 50 degrees on the heavy-load P1 fold at xi = 0.02884). For each extremum of a's
        orbit within NEAR_GRAZING of its boundary: the meeting point c (recorded as a special
        point, "fold meets grazing"), then steps of CORNER_STEPS from c along both directions
        of the grazing curve's tangent there, the one nearer a's tangent first: the arm in
        contact leaves c along it, and the other arm crosses those planes too when the curve
        turns by less than 90 degrees. The first point that lies beyond the grazing (the
        extremum's gap has the other sign than at a) and on no part of the curve traced so
        far is the next point. Returns (c on this curve, the extremum at c, (point,
        iterations, angle)) or None."""
        if self.sys.kind == GRAZING or not self.grazing:
            return None
        from .grazing import refine_near

        try:
            near = sorted((e for e in self.extrema_of(a) if abs(e.gap) < NEAR_GRAZING),
                          key=lambda e: abs(e.gap))
        except FMUError:
            return None
        for ext in near:
            met = self.meeting_point(a, ext, self.ds_max)
            if met is None:
                continue
            g, c, sp = met
            if g.extremum is None or not self.inside(c):
                continue
            e_c = g.extremum
            try:
                side = refine_near(self.sys.pmap.driver, self.sys.params(a.p, a.q), a.y,
                                   self.n, e_c.time, e_c.kind).gap
            except (ValueError, FMUError):
                side = ext.gap
            traced = [*previous, c]
            dirs = sorted((c.tangent, -c.tangent), key=lambda d: -float(d @ a.tangent))
            for d in dirs:
                from_c = replace(c, tangent=d)
                for sigma in CORNER_STEPS:
                    got = self.step(from_c, sigma, max_angle=math.pi)
                    if got is None or traced_before(got[0].u, traced, sigma):
                        continue
                    b = got[0]
                    try:
                        gap = refine_near(self.sys.pmap.driver, self.sys.params(b.p, b.q),
                                          b.y, self.n, e_c.time, e_c.kind).gap
                    except (ValueError, FMUError):
                        continue
                    if (gap > 0.0) == (side > 0.0):
                        continue
                    c.tangent = d
                    specials.append(sp)
                    return c, e_c, got
        return None

    def jump(self, a: CurvePoint, specials: list[Special], previous: list[CurvePoint]
             ) -> Step | None:
        """Across a grazing where the corrector fails and :meth:`turn_corner` found no corner
        (written for FMUs that saw a contact shorter than a sub-step only when a sub-step
        boundary fell inside it: their map's Jacobian jumps there, a kink that small steps
        cannot pass; with located contacts the map is continuous and the corner is found).
        Steps of 1e-4 ... 3e-2 from a, the tangent allowed to turn by up to JUMP_ANGLE; the
        first point beyond which an extremum's gap has changed sign is taken (a special point
        "crosses grazing" records where). None if there is no such point."""
        from .continuation import GRAZING_SHIFT
        from .grazing import crossings

        if not self.grazing:
            return None
        period = 2.0 * math.pi / float(self.sys.params(a.p, a.q)["omega"])
        for sigma in JUMP_STEPS:
            got = self.step(a, sigma, max_angle=JUMP_ANGLE)
            if got is None:
                continue
            b = got[0]
            try:
                crossed = crossings(self.extrema_of(a), self.extrema_of(b), self.n * period,
                                    GRAZING_SHIFT * period)
            except FMUError:
                continue
            if not crossed and not self.near_grazing(a):
                continue
            if traced_before(b.u, previous, sigma):
                continue
            specials.append(Special("crosses grazing", a, 0.0,
                                    f"the curve's Jacobian jumps here; continued from "
                                    f"{self.sys.names[0]} = {b.p:.6g}, "
                                    f"{self.sys.names[1]} = {b.q:.6g} (a step of {sigma:g})"))
            return got
        return self.jump_by_branch(a, specials, previous)

    def near_grazing(self, a: CurvePoint) -> bool:
        """An extremum of a's orbit (other than a grazing curve's own) within NEAR_GRAZING of
        its boundary."""
        own = None if self.sys.kind != GRAZING else a.extremum
        return any(abs(e.gap) < NEAR_GRAZING for e in self.extrema_of(a)
                   if own is None or abs(e.time - own.time) > 1e-6 or e.kind != own.kind)

    def jump_by_branch(self, a: CurvePoint, specials: list[Special],
                       previous: list[CurvePoint]) -> Step | None:
        """The other way across a grazing, where the curve turns too sharply to follow (it
        may even come back at an acute angle on the other side): for each of the two
        parameters (the one the curve moves along most first), both ways, stepped by 1e-3,
        then 1e-2 of its scale from a and held there, a one-parameter branch in the other
        parameter is continued from a's orbit (:class:`gearpair.continuation.Tracer`, which
        passes grazing corners with small steps). A bifurcation of the curve's kind located on
        it, corrected onto the extended system, is the next point if it lies on the other side
        of the grazing (an extremum's gap changed sign since the curve's points before a) and
        on no part of the curve traced so far. Returns (point, 0, angle) or None."""
        from .continuation import Tracer

        names, scales = self.sys.names, self.sys.scales
        wanted = {FOLD: ("fold", "branch point"), PD: ("period doubling",),
                  GRAZING: ("grazing",)}[self.sys.kind]
        order = (2, 3) if abs(a.tangent[2]) >= abs(a.tangent[3]) else (3, 2)
        before = next((p for p in reversed(previous) if not self.near_grazing(p)), a)
        for frac in (1e-3, 1e-2):
            for k in order:
                for sign in (1.0, -1.0):
                    direction = sign * (1.0 if a.tangent[k] >= 0 else -1.0)
                    b = self._branch_candidate(a, before, previous, k, frac, direction,
                                               wanted, Tracer)
                    if b is None:
                        continue
                    free_name = names[3 - k]
                    specials.append(Special(
                        "crosses grazing", a, 0.0,
                        f"the curve turns sharply here; continued from {names[0]} = "
                        f"{b.p:.6g}, {names[1]} = {b.q:.6g} (located on a branch in "
                        f"{free_name} at {names[k - 2]} = {b.u[k] * scales[k - 2]:.6g})"))
                    angle = math.acos(float(np.clip(b.tangent @ a.tangent, -1.0, 1.0)))
                    return b, 0, angle
        return None

    def _branch_candidate(self, a: CurvePoint, before: CurvePoint,
                          previous: Sequence[CurvePoint], k: int, frac: float,
                          direction: float, wanted: Sequence[str],
                          tracer_cls: type[Tracer]) -> CurvePoint | None:
        """One try of :meth:`jump_by_branch`: coordinate k held at a's value + direction·frac."""
        from .continuation import GRAZING_SHIFT
        from .grazing import crossings

        names, scales = self.sys.names, self.sys.scales
        free = 5 - k
        fixed_name, free_name = names[k - 2], names[free - 2]
        free_value = float(a.u[free] * scales[free - 2])
        value = float((a.u[k] + direction * frac) * scales[k - 2])
        bounds = ((self.plo, self.phi), (self.qlo, self.qhi))
        if not bounds[k - 2][0] <= value <= bounds[k - 2][1]:
            return None
        pm = self.sys.pmap.with_period(self.n)
        pm.params = dict(pm.params, **{fixed_name: value})
        width = 20 * frac * scales[free - 2]
        lo = max(free_value - width, bounds[free - 2][0])
        hi = min(free_value + width, bounds[free - 2][1])
        tr = tracer_cls(pm, free_name, (lo, hi), scales[free - 2], ds_min=1e-6,
                        ds_max=frac, grazing=self.sys.kind == GRAZING)
        p0: Point | None = None
        for j in (0, -1, 1, -2, 2, -4, 4):
            guess_value = min(max(free_value + j * width / 8, lo), hi)
            got = tr.fixed_value(tr.u(a.y, guess_value), guess_value)
            if got is None:
                continue
            try:
                p0 = tr.make_point(*got, np.array([0.0, 0.0, 1.0]))
                break
            except (FMUError, ValueError):
                continue
        if p0 is None:
            return None
        events: list[RawEvent] = []
        for t0 in (p0.tangent, -p0.tangent):
            start = type(p0)(p0.value, p0.y, p0.monodromy, p0.residual, t0, p0.points)
            events += tr.trace(start, frac / 4, 40)[1]
        cands = [e for e in events if e[0] in wanted and e[5]]
        cands.sort(key=lambda e: abs(e[3].value - free_value))
        period = 2.0 * math.pi / float(self.sys.params(a.p, a.q)["omega"])
        for e in cands:
            q = e[3]
            pq = (q.value, value) if free == 2 else (value, q.value)
            fixed = self.correct_fixed(self.sys.join(q.y, *pq), k, value)
            if fixed is None:
                continue
            u, h, jac, ev = fixed
            if traced_before(u, previous, frac):
                continue                              # the part of the curve already traced
            try:
                b = self.make_point(u, h, jac, ev, u - a.u)
                crossed = crossings(self.extrema_of(before), self.extrema_of(b),
                                    self.n * period, GRAZING_SHIFT * period)
            except FMUError:
                continue
            if crossed or self.near_grazing(a):
                return b
        return None

    def step(self, a: CurvePoint, ds: float, max_angle: float = MAX_ANGLE) -> Step | None:
        """One predictor-corrector step; (point, iterations, angle) or None."""
        got = self.correct(a.u, a.tangent, ds)
        if got is None:
            return None
        u, h, jac, ev, it = got
        if float(np.abs(u - a.u).max()) > 2.0 * ds:
            return None
        try:
            b = self.make_point(u, h, jac, ev, a.tangent)
        except FMUError:
            return None
        angle = math.acos(float(np.clip(b.tangent @ a.tangent, -1.0, 1.0)))
        if angle > max_angle:
            return None
        return b, it, angle

    def inside(self, q: CurvePoint) -> bool:
        return self.plo <= q.p <= self.phi and self.qlo <= q.q <= self.qhi

    def edge(self, a: CurvePoint, b: CurvePoint) -> tuple[CurvePoint | None, str]:
        """The curve's point on the box edge between a (inside) and b (outside), and why the
        curve ends there."""
        cands: list[tuple[float, int, float]] = []
        for k, lo, hi, va, vb in ((2, self.plo, self.phi, a.p, b.p),
                                  (3, self.qlo, self.qhi, a.q, b.q)):
            for bound in (lo, hi):
                if (va - bound) * (vb - bound) < 0:
                    cands.append(((bound - va) / (vb - va), k, bound))
        if not cands:
            return None, ""
        w, k, bound = min(cands)
        guess = a.u + w * (b.u - a.u)
        got = self.correct_fixed(guess, k, bound)
        name = self.sys.names[k - 2]
        if got is None:
            return None, f"leaves the box at {name} = {bound:g} (edge point not converged)"
        u, h, jac, ev = got
        try:
            pt = self.make_point(u, h, jac, ev, a.tangent)
        except FMUError:
            return None, f"leaves the box at {name} = {bound:g} (edge point not converged)"
        return pt, f"leaves the box at {name} = {bound:g}"

    # -- tracing --------------------------------------------------------------------------
    def trace(self, start: CurvePoint, ds: float, max_points: int,
              progress: Callable[[], object] | None = None,
              known: Callable[[CurvePoint], int | None] | None = None
              ) -> tuple[list[CurvePoint], list[Special], str]:
        """Points from ``start`` along its tangent until an end (module docstring). Returns
        (points, specials, reason). ``known(point)``: the id of another curve holding the
        point, where this one stops."""
        pts = [start]
        specials: list[Special] = []
        ds = min(ds, self.ds_max)
        jumps = 0
        travelled = 0.0
        # (u, step) of every grazing crossed at a corner or by a jump
        crossed_at: list[tuple[np.ndarray, float]] = []
        while len(pts) < max_points:
            a = pts[-1]
            got = self.step(a, ds)
            jumped = got is None
            corner: tuple[float, str] | None = None    # the extremum grazing at a corner
            if got is None:
                ds *= 0.5
                if ds >= self.ds_min:
                    continue
                if jumps < MAX_JUMPS:
                    turned = self.turn_corner(a, specials, pts)
                    if turned is not None:
                        c, e_c, got = turned
                        pts.append(c)                  # the corner, then the other arm
                        a, corner, jumped = c, (e_c.time, e_c.kind), False
                    else:
                        got = self.jump(a, specials, pts)
                jumps += 1
                if got is None:
                    return pts, specials, (f"corrector failed (step below {self.ds_min:g}) at "
                                           f"{self.sys.names[0]} = {a.p:.6g}, "
                                           f"{self.sys.names[1]} = {a.q:.6g}")
                ds = min(float(np.abs(got[0].u - a.u).max()), self.ds_max)
                crossed_at.append((a.u, ds))
            b, it, _ = got
            back = any(float(np.abs(b.u - c).max()) < 0.3 * d for c, d in crossed_at)
            if back and not jumped:
                return pts, specials, (f"returns to the grazing it crossed at "
                                       f"{self.sys.names[0]} = {b.p:.6g}, "
                                       f"{self.sys.names[1]} = {b.q:.6g}")
            if not self.inside(b):
                edge, why = self.edge(a, b)
                if edge is not None:
                    self.detect(a, edge, specials, exclude=corner)
                    pts.append(edge)
                return pts, specials, why
            d = minimal_period(np.vstack([b.points, b.points[:1]]))
            if d < self.n:
                return pts, specials, (f"the orbit became period-{d} at "
                                       f"{self.sys.names[0]} = {b.p:.6g}, "
                                       f"{self.sys.names[1]} = {b.q:.6g}")
            if not jumped:               # across a jump the tangent turns at a kink: no test
                self.detect(a, b, specials, exclude=corner)
            pts.append(b)
            if progress is not None:
                progress()
            big = float(np.abs(b.multipliers).max())
            if big > self.max_multiplier:
                return pts, specials, f"|μ| = {big:.3g} above {self.max_multiplier:g}"
            travelled += float(np.linalg.norm(b.u - a.u))
            if len(pts) > 5 and travelled > 4.0 * ds and self.closes(start, b, ds):
                return pts, specials, "the curve closed on itself"
            other = known(b) if known is not None else None
            if other is not None:
                return pts, specials, (f"joins curve {other} at {self.sys.names[0]} = "
                                       f"{b.p:.6g}, {self.sys.names[1]} = {b.q:.6g}")
            if it <= 3:
                ds = min(ds * 1.4, self.ds_max)
            elif it >= 6:
                ds *= 0.6
        return pts, specials, f"point budget ({max_points}) used up"

    def closes(self, start: CurvePoint, b: CurvePoint, ds: float) -> bool:
        """b is back at the start, going the same way (a closed curve, an isola)."""
        if float(np.abs(b.u - start.u).max()) > ds or float(b.tangent @ start.tangent) < 0.9:
            return False
        return orbit_distance(start.points, b.points) < ds

    # -- codimension-2 points -------------------------------------------------------------
    def detect(self, a: CurvePoint, b: CurvePoint, specials: list[Special],
               exclude: tuple[float, str] | None = None) -> None:
        """The codimension-2 points between a and b (module docstring); ``exclude`` =
        (time, kind): an extremum whose grazing is not looked for (the one at a corner a)."""
        kind = self.sys.kind
        if kind == FOLD:
            pa, pb = a.projected(), b.projected()
            na, nb = float(np.linalg.norm(pa)), float(np.linalg.norm(pb))
            if na > 0 and nb > 0 and float(pa @ pb) < 0.0:
                ref = pa / na
                specials.append(self.locate(a, b, lambda q: float(q.projected() @ ref), CUSP))
        if self.criticality and a.criticality is not None and b.criticality is not None \
                and a.criticality * b.criticality < 0.0:
            specials.append(self.locate(a, b, _criticality_of, GPD))
        if kind == GRAZING:
            if a.g_fold * b.g_fold < 0.0:
                specials.append(self.locate(a, b, lambda q: q.g_fold, "grazing meets fold"))
            if a.g_pd * b.g_pd < 0.0:
                specials.append(self.locate(a, b, lambda q: q.g_pd,
                                            "grazing meets period doubling"))
        if self.grazing:
            self.detect_grazings(a, b, specials, exclude)

    def extrema_of(self, q: CurvePoint) -> list[Extremum]:
        if q.extrema is None:
            from .grazing import orbit_extrema

            q.extrema = orbit_extrema(self.sys.pmap.driver, self.sys.params(q.p, q.q), q.y,
                                      self.n)
        return q.extrema

    def detect_grazings(self, a: CurvePoint, b: CurvePoint, specials: list[Special],
                        exclude: tuple[float, str] | None = None) -> None:
        """Extrema (other than a grazing curve's own and ``exclude``) whose gap changes sign
        between a and b. On a fold or period-doubling curve the point is located on the
        grazing curve (:meth:`meeting_point`: the curve has a corner there); elsewhere, and if
        that fails, by regula falsi on the curve with the extremum's gap as the test
        function."""
        from .continuation import GRAZING_SHIFT
        from .grazing import crossings

        period = 2.0 * math.pi / float(self.sys.params(a.p, a.q)["omega"])
        lap = self.n * period
        try:
            pairs = crossings(self.extrema_of(a), self.extrema_of(b), lap, GRAZING_SHIFT * period)
        except FMUError:
            return
        own, ref = self.sys.extremum, a.extremum

        def same(e: Extremum, time: float, kind: str) -> bool:
            return e.kind == kind and \
                min(abs(e.time - time) % lap, lap - abs(e.time - time) % lap) \
                < GRAZING_SHIFT * period

        step = float(np.abs(b.u - a.u).max())
        for e, f in pairs:
            if own is not None and ref is not None and same(e, ref.time, own[1]):
                continue                     # the curve's own grazing extremum
            if exclude is not None and same(e, *exclude):
                continue
            if self.sys.kind != GRAZING:
                near, ext = (a, e) if abs(e.gap) <= abs(f.gap) else (b, f)
                met = self.meeting_point(near, ext, max(2.0 * step, 10.0 * SECANT_START))
                if met is not None and float(np.abs(met[1].u - a.u).max()) <= 2.0 * step:
                    specials.append(met[2])
                    continue
            tracker = _GapTracker(self, e.time, e.kind)
            what = DOUBLE_GRAZING if self.sys.kind == GRAZING else f"{self.sys.kind} meets grazing"
            sp = self.locate(a, b, tracker, what)
            ext = tracker.at(sp.point)
            sp.note = (f"the {ext.kind}imum of x at t = {ext.time:.4f} touches "
                       f"x = {'+' if ext.boundary > 0 else '-'}b")
            sp.extremum = (ext.time, ext.kind)
            sp.grazing = ext.to_dict()
            specials.append(sp)

    def locate(self, a: CurvePoint, b: CurvePoint, g: Callable[[CurvePoint], float],
               kind: str) -> Special:
        """Zero of g between a and b on the curve: Illinois regula falsi on the arclength from
        a, every trial point corrected onto the curve."""
        s0, s1 = 0.0, float(a.tangent @ (b.u - a.u))
        g0, g1 = g(a), g(b)
        size = max(abs(g0), abs(g1))
        best = (abs(g0), a) if abs(g0) < abs(g1) else (abs(g1), b)
        side = 0
        for _ in range(60):
            s = s1 - g1 * (s1 - s0) / (g1 - g0) if g1 != g0 else 0.5 * (s0 + s1)
            if not (min(s0, s1) < s < max(s0, s1)):
                s = 0.5 * (s0 + s1)
            got = self.correct(a.u, a.tangent, s)
            if got is None:
                break
            u, h, jac, ev, _ = got
            try:
                q = self.make_point(u, h, jac, ev, a.tangent)
            except FMUError:
                break
            gq = g(q)
            if not math.isfinite(gq):
                break
            if abs(gq) < best[0]:
                best = (abs(gq), q)
            if abs(gq) <= EVENT_TOL * max(1.0, size) or abs(s1 - s0) <= 1e-13:
                break
            if gq * g1 < 0:
                s0, g0 = s1, g1
                side = 0
            else:
                g0 = g0 * 0.5 if side == 1 else g0
                side = 1
            s1, g1 = s, gq
        q = best[1]
        gq = float(g(q))
        sp = Special(kind, q, gq)
        sp.located = math.isfinite(gq) and abs(gq) <= LOCATED * max(1.0, size)
        return sp


def _criticality_of(q: CurvePoint) -> float:
    """The criticality as a test function of curve points: NaN where it is not defined (the
    regula falsi stops there)."""
    return math.nan if q.criticality is None else q.criticality


class _GapTracker:
    """The gap of one extremum (kind, near a time it follows) as a test function of curve
    points (:class:`gearpair.grazing.Follower`); NaN where it cannot be measured."""

    def __init__(self, tracer: CurveTracer, t: float, kind: str) -> None:
        from .grazing import Follower

        self.tracer = tracer
        self.follower = Follower(tracer.sys.pmap.driver, tracer.n, t, kind)

    def at(self, q: CurvePoint) -> Extremum:
        return self.follower.at(self.tracer.sys.params(q.p, q.q), q.y)

    def __call__(self, q: CurvePoint) -> float:
        try:
            return float(self.at(q).gap)
        except (ValueError, FMUError):
            return math.nan


# ------------------------------------------------------------------------------------------
# criticality of a period doubling
def flip_eigenvector(m: np.ndarray) -> np.ndarray:
    w, v = np.linalg.eig(np.asarray(m, float))
    k = int(np.argmin(np.abs(w + 1.0)))
    e = np.real(v[:, k])
    unit: np.ndarray = e / np.linalg.norm(e)
    return unit


def criticality(system: ExtendedSystem, pt: CurvePoint,
                amplitude: float = GPD_AMPLITUDE) -> float | None:
    """κ = c·d|μ|/dr of the period doubling at pt (> 0: supercritical, < 0: subcritical).

    r is the parameter more transversal to the curve (the smaller component of the tangent);
    c = lim (r(ε) − r*)/ε², where r(ε) is the parameter of the period-2n orbit at amplitude ε
    along the flip eigenvector e (:func:`doubled_orbit`), from ε = ``amplitude`` and ε/2
    (Richardson: r(ε) − r* = cε² + O(ε⁴)); d|μ|/dr = −dμ/dr of the multiplier at −1 along
    the period-n branch at the other parameter fixed, from the curve's Jacobian. None where
    the normal form does not hold over that amplitude: a doubled orbit whose contacts differ
    from the period-n orbit's (an extremum on the other side of ±b), or a Newton failure."""
    k = 0 if abs(pt.tangent[2]) <= abs(pt.tangent[3]) else 1
    jac = pt.jacobian
    col = 2 + k
    try:
        dy = -np.linalg.solve(jac[:2, :2], jac[:2, col])       # dy/du_r on the branch
    except np.linalg.LinAlgError:
        return None
    dg = (jac[2, col] + jac[2, :2] @ dy) / system.scales[k]     # d det(M + I)/dr
    mu = pt.multipliers.real
    mu2 = mu[1] if abs(mu[0] + 1.0) < abs(mu[1] + 1.0) else mu[0]
    if abs(1.0 + mu2) < 1e-12:
        return None
    dmu1 = dg / (1.0 + mu2)                                     # dμ1/dr at μ1 = −1
    offsets: list[float] = []
    for eps in (amplitude, amplitude / 2.0):
        got = doubled_orbit(system, pt, k, eps)
        if got is None:
            return None
        offsets.append(got / eps ** 2)
    c = (4.0 * offsets[1] - offsets[0]) / 3.0
    return float(-c * dmu1)


def doubled_orbit(system: ExtendedSystem, pt: CurvePoint, k: int, eps: float) -> float | None:
    """r(ε) − r*: Newton on P^2n(y) = y, e·(y − P^n(y)) = 2ε in (y, r), r = parameter k (0: P,
    1: Q) with the other one at pt's value, from y* + εe. None if it fails or if the doubled
    orbit's contacts differ from pt's (see :func:`criticality`)."""
    from .continuation import GRAZING_SHIFT
    from .grazing import crossings, orbit_extrema

    name = system.names[k]
    r0 = pt.p if k == 0 else pt.q
    other = {system.names[1 - k]: pt.q if k == 0 else pt.p}
    e = flip_eigenvector(pt.monodromy)
    pm2, pm1 = system.pmap.with_period(2 * system.n), system.pmap
    y, r = pt.y + eps * e, r0
    h = FD_STEP * max(1.0, abs(r0))
    for _ in range(12):
        try:
            end2, m2 = pm2(y, **other, **{name: r})
            end1, _ = pm1(y, **other, **{name: r})
            hi2, _ = pm2(y, **other, **{name: r + h})
            hi1, _ = pm1(y, **other, **{name: r + h})
        except FMUError:
            return None
        res = np.r_[end2 - y, e @ (y - end1) - 2.0 * eps]
        if np.abs(res).max() <= 1e-12 * scale_of(m2):
            break
        a = np.zeros((3, 3))
        a[:2, :2] = m2 - np.eye(2)
        a[:2, 2] = (hi2 - end2) / h
        a[2, :2] = e @ (np.eye(2) - pt.monodromy)
        a[2, 2] = -(e @ (hi1 - end1)) / h
        try:
            d = np.linalg.solve(a, -res)
        except np.linalg.LinAlgError:
            return None
        y, r = y + d[:2], r + d[2]
        if not (np.all(np.isfinite(y)) and math.isfinite(r)):
            return None
    else:
        return None
    driver = system.pmap.driver
    period = 2.0 * math.pi / float(system.params(pt.p, pt.q)["omega"])
    lap = system.n * period
    try:
        base = orbit_extrema(driver, system.params(pt.p, pt.q), pt.y, system.n)
        doubled = orbit_extrema(driver, dict(system.params(pt.p, pt.q), **{name: r}), y,
                                2 * system.n)
    except FMUError:
        return None
    folded = [type(x)(x.time % lap, x.x, x.kind, x.boundary, x.gap) for x in doubled]
    if crossings(base, folded, lap, GRAZING_SHIFT * period) or \
            crossings(folded, base, lap, GRAZING_SHIFT * period):
        return None
    return float(r - r0)


# ------------------------------------------------------------------------------------------
# seeds and the study
@dataclass
class CurveSeed:
    """A starting point: a located bifurcation of a period-n orbit at (P, Q)."""

    kind: str
    n: int
    p: float
    q: float
    y: tuple[float, ...]
    extremum: tuple[float, str] | None = None   # grazing: (time, kind)
    note: str = ""
    fixed: int = 3                     # the coordinate held while correcting: 2 P, 3 Q


def seeds_from_orbits(result: Result, q_value: float, max_period: int,
                      kinds: Sequence[str] = CURVE_KINDS) -> list[CurveSeed]:
    """The located folds, period doublings and grazings of a ``gearpair orbits`` result
    (smooth ones, of period <= max_period), as seeds at Q = q_value."""
    out: list[CurveSeed] = []
    for e in result["events"]:
        if e["kind"] not in kinds or e["n"] > max_period or not e.get("smooth", True):
            continue
        ext = e.get("extremum")
        if e["kind"] == GRAZING and not ext:
            continue
        out.append(CurveSeed(kind=e["kind"], n=int(e["n"]), p=float(e["value"]),
                             q=float(q_value), y=tuple(e["y"]),
                             extremum=(ext["time"], ext["kind"]) if ext else None,
                             note=f"{e['kind']} of P{e['n']} on branch {e['branch']} at "
                                  f"{result['meta']['param']} = {e['value']:.6g}"))
    order = {PD: 0, FOLD: 1, GRAZING: 2}
    out.sort(key=lambda s: (order[s.kind], s.n, s.p))
    return out


class CurveStudy:
    """The curves of one (P, Q) box from seeds (use :func:`two_parameter_curves`)."""

    def __init__(self, fmu: FMU, params: Mapping[str, Any], names: tuple[str, str], box: Box, *,
                 ds: float = DEFAULT_DS, ds_min: float = DEFAULT_DS_MIN,
                 ds_max: float = DEFAULT_DS_MAX, max_points: int = DEFAULT_MAX_POINTS,
                 max_multiplier: float = DEFAULT_MAX_MULTIPLIER, fd_step: float = FD_STEP,
                 criticality: bool = True, grazing: bool = True) -> None:
        (plo, phi), (qlo, qhi) = box
        if not (plo < phi and qlo < qhi):
            raise InputError("the ranges need LO < HI")
        if names[0] == names[1]:
            raise InputError("the two parameters must differ")
        self.fmu, self.names = fmu, (str(names[0]), str(names[1]))
        self.box = ((float(plo), float(phi)), (float(qlo), float(qhi)))
        self.scales = ((phi - plo) / 2.0, (qhi - qlo) / 2.0)
        self.ds, self.ds_min, self.ds_max = float(ds), float(ds_min), float(ds_max)
        self.max_points = int(max_points)
        self.max_multiplier, self.fd_step = float(max_multiplier), float(fd_step)
        self.criticality, self.grazing = bool(criticality), bool(grazing)
        self.pmap = PoincareMap(fmu, params, 1)
        self.params = dict(self.pmap.params)
        self.curves: list[Curve] = []
        self.seed_log: list[dict[str, Any]] = []

    def system(self, kind: str, n: int, extremum: tuple[float, str] | None = None
               ) -> ExtendedSystem:
        return ExtendedSystem(self.pmap.with_period(n), kind, self.names, self.scales,
                              extremum, self.fd_step)

    def tracer(self, system: ExtendedSystem) -> CurveTracer:
        return CurveTracer(system, self.box, self.ds_min, self.ds_max, self.max_multiplier,
                           self.criticality, self.grazing)

    def start_point(self, seed: CurveSeed) -> tuple[CurveTracer, CurvePoint] | None:
        """The seed corrected onto its extended system at fixed Q, with its tangent; (tracer,
        point) or None."""
        sys_ = self.system(seed.kind, seed.n, seed.extremum)
        tr = self.tracer(sys_)
        k = seed.fixed
        got = tr.correct_fixed(sys_.join(seed.y, seed.p, seed.q), k,
                               seed.q if k == 3 else seed.p)
        if got is None:
            return None
        u, h, jac, ev = got
        try:
            pt = tr.make_point(u, h, jac, ev, np.eye(4)[k])
        except FMUError:
            return None
        if sys_.kind == GRAZING and pt.extremum is not None:
            sys_.extremum = (pt.extremum.time, pt.extremum.kind)
        return tr, pt

    def point_at(self, kind: str, n: int, y: State, p: float, q: float,
                 extremum: tuple[float, str] | None = None) -> CurvePoint | None:
        """The point of the curve of this kind and period at Q = q, by Newton on the extended
        system at fixed Q from the guess (y, p) (``extremum`` = (time, kind) of a grazing)."""
        got = self.start_point(CurveSeed(kind, int(n), float(p), float(q), tuple(y), extremum))
        return None if got is None else got[1]

    def find(self, kind: str, n: int, p: float, q: float, points: np.ndarray) -> int | None:
        """The id of a traced curve of this kind and period through the orbit with these
        Poincaré points at (P, Q), else None: Newton at fixed Q from every curve segment
        that crosses Q near P."""
        for c in self.curves:
            if c.kind != kind or c.n != n:
                continue
            for a, b in zip(c.points, c.points[1:]):
                if (a.q - q) * (b.q - q) > 0 or a.q == b.q:
                    continue
                w = (q - a.q) / (b.q - a.q)
                p_mid = a.p + w * (b.p - a.p)
                # only segments the point could be on (interpolation is good to the segment's
                # own change) are corrected: a Newton solve each
                if abs(p_mid - p) > max(2.0 * abs(b.p - a.p), 1e-6 * self.scales[0]):
                    continue
                spread = 0.01 + float(np.abs(b.points - a.points).max())
                if orbit_distance((1 - w) * a.points + w * b.points, points) > spread:
                    continue
                ext = None
                if kind == GRAZING and a.extremum is not None:
                    ext = (a.extremum.time, a.extremum.kind)
                sys_ = self.system(kind, n, ext)
                got = self.tracer(sys_).correct_fixed((1 - w) * a.u + w * b.u, 3, q)
                if got is None:
                    continue
                y, pp, _ = sys_.split(got[0])
                pts = self.pmap.with_period(n).points(
                    y, **{self.names[0]: pp, self.names[1]: q})[:-1]
                if abs(pp - p_mid) > max(2.0 * abs(b.p - a.p), 1e-9):
                    continue                  # Newton went to another curve's point
                if abs(pp - p) <= SEED_MATCH * max(1.0, abs(p)) and \
                        orbit_distance(pts, points) <= 1e3 * SEED_MATCH:
                    return c.id
        return None

    def add_seed(self, seed: CurveSeed, progress: Callable[[], object] | None = None
                 ) -> dict[str, Any]:
        entry: dict[str, Any] = {"kind": seed.kind, "n": seed.n, self.names[0]: seed.p,
                                 self.names[1]: seed.q, "y": list(seed.y), "note": seed.note}
        self.seed_log.append(entry)
        (plo, phi), (qlo, qhi) = self.box
        if not (plo <= seed.p <= phi and qlo <= seed.q <= qhi):
            entry["status"] = "outside the box"
            return entry
        t0 = time.time()
        before = self.pmap.evaluations
        got = self.start_point(seed)
        if got is None:
            entry["status"] = "the extended system did not converge at the seed"
            return entry
        tr, p0 = got
        on = self.find(seed.kind, seed.n, p0.p, p0.q, p0.points)
        if on is not None:
            entry["status"] = f"on curve {on}"
            return entry
        fd = tr.sys.fd_check(p0.u)
        cid = len(self.curves)
        known = self._known(seed.kind, seed.n, cid)
        fwd, sp_f, why_f = tr.trace(p0, self.ds, self.max_points, progress, known)
        sp_b: list[Special]
        if why_f.startswith("the curve closed"):
            bwd, sp_b, why_b = [p0], [], why_f
        else:
            back = CurvePoint(p0.u, p0.y, p0.p, p0.q, p0.monodromy, p0.residual, -p0.tangent,
                              p0.jacobian, p0.points, p0.extremum, p0.extrema, p0.criticality)
            if tr.sys.kind == GRAZING and p0.extremum is not None:
                tr.sys.extremum = (p0.extremum.time, p0.extremum.kind)
            bwd, sp_b, why_b = tr.trace(back, self.ds, self.max_points, progress, known)
        pts = [_flipped(q) for q in bwd[:0:-1]] + fwd
        curve = Curve(id=cid, kind=seed.kind, n=seed.n, points=pts,
                      specials=distinct(sp_b + sp_f),
                      ends=[why_b, why_f], seed=entry, fd_check=fd,
                      extremum=None if p0.extremum is None else p0.extremum.to_dict())
        curve.evaluations = self.pmap.evaluations - before
        curve.seconds = round(time.time() - t0, 2)
        self.curves.append(curve)
        entry["status"] = f"new curve {cid}"
        return entry

    def follow_specials(self, kinds: Sequence[str] = CURVE_KINDS,
                        progress: Callable[[], object] | None = None,
                        generations: int = FOLLOW_GENERATIONS) -> None:
        """Seeds at the located codimension-2 points of the curves traced so far where a
        curve of another kind passes (:meth:`Special.seed_kind`): the fold or
        period-doubling curve through a point where a grazing curve meets one, the grazing
        curve through a point where a fold or period-doubling curve grazes; then the same for
        the curves found so, ``generations`` times in all."""
        done = 0
        for _ in range(generations):
            new = self.curves[done:]
            done = len(self.curves)
            for c in new:
                self._seed_from(c, kinds, progress)
            if len(self.curves) == done:
                break

    def _seed_from(self, c: Curve, kinds: Sequence[str],
                   progress: Callable[[], object] | None) -> None:
        """Seeds of the curves through c's codimension-2 points. The map is not smooth at
        such a point (an orbit grazes), so the new curve is started next to it: its extended
        system solved with P, then Q, held FOLLOW_OFFSET (of its scale) to either side."""
        for sp in c.specials:
            kind = sp.seed_kind(c.kind)
            if kind is None or kind not in kinds or not sp.located:
                continue
            q = sp.point
            note = (f"{sp.kind} on curve {c.id} at {self.names[0]} = {q.p:.6g}, "
                    f"{self.names[1]} = {q.q:.6g}")
            for k in (3, 2):
                for side in (1.0, -1.0):
                    dp = side * FOLLOW_OFFSET * self.scales[0] if k == 2 else 0.0
                    dq = side * FOLLOW_OFFSET * self.scales[1] if k == 3 else 0.0
                    self.add_seed(CurveSeed(kind, c.n, q.p + dp, q.q + dq, tuple(q.y),
                                            sp.extremum, note, fixed=k), progress=progress)

    def _known(self, kind: str, n: int, own: int) -> Callable[[CurvePoint], int | None]:
        """known(point) for CurveTracer.trace: another curve of this kind and period through
        the point (checked only near the other curves' points, so cheap)."""
        def known(q: CurvePoint) -> int | None:
            for c in self.curves:
                if c.id == own or c.kind != kind or c.n != n:
                    continue
                near = min(float(np.abs(p.u[2:] - q.u[2:]).max()) for p in c.points)
                if near < 2 * self.ds_max and self.find(kind, n, q.p, q.q, q.points) == c.id:
                    return c.id
            return None
        return known

    # -- output ---------------------------------------------------------------------------
    def records(self) -> list[Record]:
        out: list[Record] = []
        for c in self.curves:
            for i, q in enumerate(c.points):
                out.append(self._record(c, q, c.kind, i))
            for s in c.specials:
                r = self._record(c, s.point, s.kind, None)
                r["test"] = s.test
                r["located"] = s.located
                if s.grazing is not None:
                    r["gap"] = s.grazing
                r["note"] = s.note
                out.append(r)
        return out

    def _record(self, c: Curve, q: CurvePoint, kind: str, index: int | None) -> Record:
        mu = q.multipliers
        ext = q.extremum
        return {"curve": c.id, "kind": kind, "n": c.n, "point": index,
                self.names[0]: q.p, self.names[1]: q.q, "x": float(q.y[0]), "v": float(q.y[1]),
                "multipliers": [[float(m.real), float(m.imag)] for m in mu],
                "test": float(q.residual[2]), "criticality": q.criticality,
                "gap": None if ext is None else {"time": ext.time, "kind": ext.kind,
                                                  "boundary": ext.boundary, "gap": ext.gap},
                "points": np.asarray(q.points).tolist()}

    def curve_meta(self) -> list[dict[str, Any]]:
        out: list[dict[str, Any]] = []
        for c in self.curves:
            first, last = c.points[0], c.points[-1]
            out.append({"id": c.id, "kind": c.kind, "n": c.n, "points": len(c.points),
                        "ends": c.ends,
                        "end_points": [{self.names[0]: q.p, self.names[1]: q.q}
                                       for q in (first, last)],
                        "range": {self.names[0]: [min(q.p for q in c.points),
                                                  max(q.p for q in c.points)],
                                  self.names[1]: [min(q.q for q in c.points),
                                                  max(q.q for q in c.points)]},
                        "specials": [{"kind": s.kind, self.names[0]: s.point.p,
                                      self.names[1]: s.point.q, "test": s.test,
                                      "located": s.located, "note": s.note}
                                     for s in c.specials],
                        "seed": c.seed, "fd_check": c.fd_check, "extremum": c.extremum,
                        "evaluations": c.evaluations, "seconds": c.seconds})
        return out


def distinct(specials: list[Special]) -> list[Special]:
    """The special points without repeats (the same kind within 1e-9 in both scaled
    parameters: an event met twice, e.g. once by each direction of a curve), in the order of
    their Q."""
    out: list[Special] = []
    for sp in sorted(specials, key=lambda s: (s.point.q, s.point.p)):
        if not any(o.kind == sp.kind and float(np.abs(o.point.u[2:] - sp.point.u[2:]).max())
                   < 1e-9 for o in out):
            out.append(sp)
    return out


def _flipped(q: CurvePoint) -> CurvePoint:
    return CurvePoint(q.u, q.y, q.p, q.q, q.monodromy, q.residual, -q.tangent, q.jacobian,
                      q.points, q.extremum, q.extrema, q.criticality)


def strict(value: Any) -> Any:
    """A JSON-able copy with NaN and ±inf replaced by None (strict JSON) and numpy scalars
    and arrays turned into Python numbers and lists."""
    if isinstance(value, dict):
        return {str(k): strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict(v) for v in value]
    if isinstance(value, np.ndarray):
        return strict(value.tolist())
    if isinstance(value, (np.floating, float)):
        f = float(value)
        return f if math.isfinite(f) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def two_parameter_curves(fmu: FMU, params: Mapping[str, Any], name: str,
                         value_range: Sequence[float], name2: str, range2: Sequence[float], *,
                         max_period: int = DEFAULT_MAX_PERIOD,
                         kinds: Sequence[str] = CURVE_KINDS, at: Iterable[float] = (),
                         seeds: Iterable[CurveSeed] = (), orbit_seeds: Iterable[Seed] = (),
                         orbits_result: Result | None = None,
                         n_sweep: int | None = None,
                         ics: Sequence[Sequence[float]] = ((0.0, 0.0),),
                         transient: int | None = None, keep: int | None = None,
                         ds: float = DEFAULT_DS, ds_min: float = DEFAULT_DS_MIN,
                         ds_max: float = DEFAULT_DS_MAX, max_points: int = DEFAULT_MAX_POINTS,
                         max_multiplier: float = DEFAULT_MAX_MULTIPLIER,
                         fd_step: float = FD_STEP, criticality: bool = True,
                         grazing: bool = True, follow: bool = True,
                         workers: int | None = None, scheduler: Any = None,
                         progress: bool = True) -> Result:
    """Bifurcation curves of the FMU in (``name``, ``name2``) over the box ``value_range`` ×
    ``range2`` (see the module docstring).

    The seeds are the events of a one-parameter study in ``name`` at the base value
    params[name2] and at every value in ``at`` (:func:`gearpair.orbits.periodic_orbits`, run
    here with ``orbit_seeds``, ``n_sweep``, ``ics``, ``transient``, ``keep``; or
    ``orbits_result``, a study at the base value), of the ``kinds`` asked for and period
    <= ``max_period``, plus any given :class:`CurveSeed`s; with ``follow``, also the
    codimension-2 points of these curves where a curve of another kind passes
    (:meth:`CurveStudy.follow_specials`).
    Returns {"meta", "records"} in strict JSON form (null for missing values)."""
    from tqdm import tqdm

    from . import orbits as orb

    if name2 not in params:
        raise InputError(f"the base value of {name2} is needed (set it, e.g. --set "
                         f"{name2}=VALUE)")
    q0 = float(params[name2])
    lo, hi = map(float, value_range)
    qlo, qhi = map(float, range2)
    if not lo < hi or not qlo < qhi:
        raise InputError("the ranges need LO < HI")
    if not qlo <= q0 <= qhi:
        raise InputError(f"the base value {name2} = {q0:g} lies outside --range2 "
                         f"{qlo:g} {qhi:g}")
    unknown = [k for k in kinds if k not in CURVE_KINDS]
    if unknown:
        raise InputError(f"unknown curve kinds {unknown} (known: {', '.join(CURVE_KINDS)})")
    slices = [float(v) for v in at]
    outside = [v for v in slices if not qlo <= v <= qhi]
    if outside:
        raise InputError(f"--at {outside[0]:g} lies outside --range2 {qlo:g} {qhi:g}")
    fmu = os.path.abspath(fmu) if isinstance(fmu, str) else fmu
    t0 = time.time()
    studies: list[tuple[float, Result]] = []
    for k, qv in enumerate([q0] + slices):
        if k == 0 and orbits_result is not None:
            res = orbits_result
        else:
            if not isinstance(fmu, str):
                raise InputError("the one-parameter study needs the FMU as a path")
            res = orb.periodic_orbits(
                fmu, dict(params, **{name2: qv}), name, (lo, hi),
                seeds=orbit_seeds if k == 0 else (), ics=ics, max_period=max_period,
                workers=workers, scheduler=scheduler, progress=progress,
                grazing=grazing or GRAZING in kinds, store_points=8,
                n_sweep=orb.DEFAULT_SWEEP_N if n_sweep is None else n_sweep,
                transient=orb.DEFAULT_TRANSIENT if transient is None else transient,
                keep=orb.DEFAULT_KEEP if keep is None else keep)
        studies.append((qv, res))
    t_orbits = time.time() - t0
    all_seeds = list(seeds)
    for qv, res in studies:
        all_seeds += seeds_from_orbits(res, qv, max_period, kinds)
    study = CurveStudy(fmu, params, (name, name2), ((lo, hi), (qlo, qhi)), ds=ds,
                       ds_min=ds_min, ds_max=ds_max, max_points=max_points,
                       max_multiplier=max_multiplier, fd_step=fd_step,
                       criticality=criticality, grazing=grazing)
    bar = tqdm(total=len(all_seeds), desc=f"curves in {name} x {name2}", unit="seed",
               disable=not progress)
    count = [0]

    def tick() -> None:
        count[0] += 1
        if count[0] % 10 == 0:
            bar.set_postfix(curves=len(study.curves), points=count[0], refresh=False)
            bar.refresh()

    try:
        for s in all_seeds:
            study.add_seed(s, progress=tick)
            bar.set_postfix(curves=len(study.curves), points=count[0], refresh=False)
            bar.update(1)
        if follow:
            study.follow_specials(kinds, progress=tick)
    finally:
        bar.close()
    meta = {"study": "bifurcation curves in two parameters", "param": name, "param2": name2,
            "range": [lo, hi], "range2": [qlo, qhi], "base": {name2: q0},
            "params": dict(study.params), "max_period": max_period, "kinds": list(kinds),
            "follow": follow,
            "ds": ds, "ds_min": ds_min, "ds_max": ds_max, "max_points": max_points,
            "scales": list(study.scales), "fd_step": fd_step, "f_tol": F_TOL, "g_tol": G_TOL,
            "curves": study.curve_meta(), "seeds": study.seed_log,
            "at": slices,
            "orbits": [{name2: qv, "meta": res.get("meta", {}),
                        "events": [{k: v for k, v in e.items() if k != "points"}
                                   for e in res.get("events", [])]} for qv, res in studies],
            "evaluations": study.pmap.evaluations,
            "seconds": round(time.time() - t0, 2), "seconds_orbits": round(t_orbits, 2),
            "seconds_curves": round(time.time() - t0 - t_orbits, 2),
            "fmu": fmu if isinstance(fmu, str) else None}
    out: Result = strict({"meta": meta, "records": study.records()})
    return out


# ------------------------------------------------------------------------------------------
# rows, summary, files
def csv_columns(result: Result) -> tuple[str, ...]:
    m = result["meta"]
    return CSV_COLUMNS_BASE + (m["param"], m["param2"]) + CSV_COLUMNS_TAIL


def rows(result: Result) -> list[Record]:
    """One CSV row per record."""
    fd = {c["id"]: c["fd_check"] for c in result["meta"]["curves"]}
    out: list[Record] = []
    for r in result["records"]:
        (m1r, m1i), (m2r, m2i) = r["multipliers"]
        gap = r.get("gap") or {}
        out.append(dict(r, mu1_re=m1r, mu1_im=m1i, mu2_re=m2r, mu2_im=m2i,
                        gap_time=gap.get("time"), gap_kind=gap.get("kind"),
                        gap_boundary=gap.get("boundary"), fd_check=fd.get(r["curve"])))
    return out


def summary_lines(result: Result) -> list[str]:
    m = result["meta"]
    p, q = m["param"], m["param2"]
    lines = []
    for c in m["curves"]:
        a, b = c["end_points"]
        rng = c["range"]
        lines.append(f"curve {c['id']}: {c['kind']} of P{c['n']}, {c['points']} points, "
                     f"{p} {rng[p][0]:.6g}–{rng[p][1]:.6g}, {q} {rng[q][0]:.6g}–"
                     f"{rng[q][1]:.6g}; ends ({a[p]:.6g}, {a[q]:.6g}): {c['ends'][0]} / "
                     f"({b[p]:.6g}, {b[q]:.6g}): {c['ends'][1]}; fd_check "
                     f"{c['fd_check']:.1e}; {c['seconds']} s")
        for s in c["specials"]:
            lines.append(f"  {s['kind']} at {p} = {s[p]:.8g}, {q} = {s[q]:.8g}"
                         + (f": {s['note']}" if s.get("note") else "")
                         + (f" (test {s['test']:.1e})" if s.get("test") is not None else "")
                         + ("" if s.get("located", True) else
                            " NOT LOCATED: the test function did not reach 1e-6 there"))
    for s in m["seeds"]:
        if not str(s.get("status", "")).startswith("new curve"):
            lines.append(f"seed {s['note'] or s['kind']}: {s.get('status')}")
    return lines


def write(result: Result, prefix: str, map_result: Result | None = None,
          title: str = "", note: str = "", zoom: Sequence[float] | None = None) -> list[str]:
    """PREFIX.json (strict), PREFIX.csv and PREFIX.png (over the map if given), and with
    ``zoom`` = (P lo, P hi, Q lo, Q hi) PREFIX-zoom.png."""
    import json

    from . import figures
    from .output import write_csv

    os.makedirs(os.path.dirname(os.path.abspath(prefix)) or ".", exist_ok=True)
    tmp = prefix + ".json.part"
    with open(tmp, "w") as f:
        f.write(json.dumps(strict(result), separators=(",", ":"), allow_nan=False))
    os.replace(tmp, prefix + ".json")
    write_csv(prefix + ".csv", rows(result), csv_columns(result))
    figures.bifurcation_curves(result, prefix + ".png", map_result=map_result, title=title,
                               note=note)
    written = [prefix + ".json", prefix + ".csv", prefix + ".png"]
    if zoom is not None:
        figures.bifurcation_curves(result, prefix + "-zoom.png", map_result=map_result,
                                   title=title, note=note, xlim=tuple(zoom[:2]),
                                   ylim=tuple(zoom[2:]))
        written.append(prefix + "-zoom.png")
    return written
