"""Grazing: where an extremum of x on a periodic orbit touches a contact boundary x = ±b.

The clearance function f(x) has kinks at x = ±b, so the Poincaré map is smooth only as long as
the orbit crosses these boundaries transversally. Where a local maximum or minimum of x(t)
(v = 0) lies exactly on x = +b or x = −b the orbit *grazes* the boundary: on one side of the
grazing parameter value the orbit enters the contact (or separation) region briefly, on the
other side it does not. The map stays continuous and even once differentiable there (f is
continuous, so the vector field is), but its Jacobian changes like the square root of the
distance to grazing, which is why a branch of periodic orbits turns sharply (a "corner") there.

Everything here is measured on the FMU's own trajectory (RK4 with located contacts on its
sub-step grid, h = T / stepsPerPeriod), with x, v and a = dx/dt² read at the grid points:

- :func:`sample` runs the FMU densely (a divisor of stepsPerPeriod samples per period) and
  returns (t, x, v, a) from t = 0;
- :func:`extrema` finds every local extremum of x between the samples, from the quintic
  Hermite interpolant of (x, v, a) at both ends of each interval (its error is of order
  h⁶·x⁽⁶⁾/46080: below 1e-8 at 25 samples per period, 1e-13 at every sub-step);
- :func:`orbit_extrema` lists the extrema of one lap [0, nT) of a period-n orbit, each with its
  nearer boundary and its signed *gap* (positive when the extremum lies in contact: x > b at
  +b, x < −b at −b), cheaply (25 samples per period): for detecting sign changes along a branch;
- :func:`refine` measures one extremum accurately, from every sub-step in a window of a few
  sub-steps around it on the second lap [nT, 2nT) of the trajectory (so that the window never
  runs into t = 0): the grazing test function of :mod:`gearpair.continuation` and
  :mod:`gearpair.curves`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.polynomial import polynomial as P

from .driver import Driver

if TYPE_CHECKING:
    from .shooting import State

DETECT_SAMPLES = 25          # samples per period for detecting extrema along a branch
WINDOW_STEPS = 4             # sub-steps on each side of an extremum for its refinement
MAX, MIN = "max", "min"


@dataclass(frozen=True)
class Extremum:
    """A local extremum of x(t) on a trajectory."""

    time: float                  # t of the extremum (in [0, nT) for an orbit's lap)
    x: float                     # x there
    kind: str                    # MAX or MIN
    boundary: int                # +1: the nearer boundary is x = +b; −1: x = −b
    gap: float                   # signed distance to it: > 0 when the extremum is in contact

    def to_dict(self) -> dict[str, Any]:
        return {"time": self.time, "x": self.x, "kind": self.kind, "boundary": self.boundary,
                "gap": self.gap}


def gap_of(x: float, b: float) -> tuple[int, float]:
    """(boundary, gap) of a value x: the nearer of ±b and the signed distance beyond it
    (x − b at +b, −(x + b) at −b: positive in contact)."""
    if x >= 0.0:
        return 1, x - b
    return -1, -(x + b)


def _quintic(x0: np.ndarray | float, v0: np.ndarray | float, a0: np.ndarray | float,
             x1: np.ndarray | float, v1: np.ndarray | float, a1: np.ndarray | float,
             h: np.ndarray | float) -> np.ndarray:
    """Coefficients (ascending powers of s in [0, 1], last axis) of the quintic Hermite
    interpolant of x with x, dx/dt = v and d²x/dt² = a given at both ends of intervals of
    length h (arrays of intervals, or numbers)."""
    d1, d2 = h * v0, h * h * a0 / 2.0
    e1, e2 = h * v1, h * h * a1
    dx = x1 - x0
    c3 = 10.0 * dx - 6.0 * d1 - 4.0 * e1 - 3.0 * d2 + 0.5 * e2
    c4 = -15.0 * dx + 8.0 * d1 + 7.0 * e1 + 3.0 * d2 - e2
    c5 = 6.0 * dx - 3.0 * d1 - 3.0 * e1 - d2 + 0.5 * e2
    return np.stack(np.broadcast_arrays(x0, d1, d2, c3, c4, c5), axis=-1)


def _horner(c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Polynomials with coefficients c (ascending, last axis) at s (one value per row)."""
    out: np.ndarray = np.zeros_like(s)
    for k in range(c.shape[-1] - 1, -1, -1):
        out = out * s + c[..., k]
    return out


def _derivative(c: np.ndarray) -> np.ndarray:
    dc: np.ndarray = c[..., 1:] * np.arange(1, c.shape[-1])
    return dc


def _single_roots(dc: np.ndarray) -> np.ndarray:
    """The root in [0, 1] of each quartic dc whose values at 0 and 1 differ in sign:
    bisection to 2^-46, vectorised over the intervals."""
    lo = np.zeros(len(dc))
    hi = np.ones(len(dc))
    f_lo = dc[:, 0]
    for _ in range(46):
        mid = 0.5 * (lo + hi)
        f_mid = _horner(dc, mid)
        left = np.sign(f_mid) == np.sign(f_lo)
        lo = np.where(left, mid, lo)
        f_lo = np.where(left, f_mid, f_lo)
        hi = np.where(left, hi, mid)
    return 0.5 * (lo + hi)


def _single_root(dc: Sequence[float]) -> float:
    """The same for one quartic (coefficients as Python floats): Newton from the secant
    point, kept inside the bracket by bisection."""
    def f(s: float) -> float:
        return (((dc[4] * s + dc[3]) * s + dc[2]) * s + dc[1]) * s + dc[0]

    def df(s: float) -> float:
        return ((4.0 * dc[4] * s + 3.0 * dc[3]) * s + 2.0 * dc[2]) * s + dc[1]

    lo, hi = 0.0, 1.0
    f_lo, f_hi = f(lo), f(hi)
    if f_lo == 0.0:
        return 0.0
    s = f_lo / (f_lo - f_hi) if f_lo != f_hi else 0.5
    for _ in range(60):
        fs = f(s)
        if fs == 0.0:
            return s
        if (fs > 0.0) == (f_lo > 0.0):
            lo, f_lo = s, fs
        else:
            hi = s
        d = df(s)
        step = s - fs / d if d != 0.0 else -1.0
        s = step if lo < step < hi else 0.5 * (lo + hi)
        if hi - lo < 1e-15:
            break
    return s


def extrema(t: State, x: State, v: State, a: State) -> list[tuple[float, float, str]]:
    """Local extrema (time, x, MAX or MIN) of the trajectory sampled at times t (increasing)
    with x, v and a there: the roots of the quintic interpolant's derivative inside each
    interval where v changes sign (one root), and all its roots where v is small enough at
    both ends for two extrema to hide between them."""
    t, x, v, a = (np.asarray(u, float) for u in (t, x, v, a))
    h = np.diff(t)
    sign_change = v[:-1] * v[1:] <= 0.0
    small = (np.abs(v[:-1]) < np.abs(a[:-1]) * h) & (np.abs(v[1:]) < np.abs(a[1:]) * h)
    flagged = np.nonzero(sign_change | small)[0]
    if not flagged.size:
        return []
    coef = _quintic(x[flagged], v[flagged], a[flagged], x[flagged + 1], v[flagged + 1],
                    a[flagged + 1], h[flagged])
    deriv = _derivative(coef)
    roots: list[list[float]] = [[] for _ in flagged]
    single = [k for k, i in enumerate(flagged) if sign_change[i] and not small[i]]
    if len(single) > 8:
        for k, s in zip(single, _single_roots(deriv[single])):
            roots[k].append(float(s))
    else:
        for k in single:
            roots[k].append(_single_root(deriv[k].tolist()))
    for k, i in enumerate(flagged):
        if small[i]:
            roots[k] = [min(max(float(r.real), 0.0), 1.0) for r in P.polyroots(deriv[k])
                        if abs(r.imag) <= 1e-9 and -1e-9 <= r.real <= 1.0 + 1e-9]
    out: list[tuple[float, float, str]] = []
    for k, i in enumerate(flagged):
        c = coef[k].tolist()
        for s in sorted(roots[k]):
            curv = ((20.0 * c[5] * s + 12.0 * c[4]) * s + 6.0 * c[3]) * s + 2.0 * c[2]
            te = float(t[i] + s * h[i])
            if curv == 0.0 or (out and abs(te - out[-1][0]) <= 1e-9 * h[i]):
                continue                  # an inflection, or found in the previous interval
            xe = ((((c[5] * s + c[4]) * s + c[3]) * s + c[2]) * s + c[1]) * s + c[0]
            out.append((te, float(xe), MAX if curv < 0.0 else MIN))
    return out


def grid_time(j: int, steps: int, period: float) -> float:
    """Time of sub-step grid point j (whole periods times T plus the remaining sub-steps)."""
    q, r = divmod(int(j), int(steps))
    return q * period + r * (period / steps)


def sample(driver: Driver, params: Mapping[str, Any], y: State, n: int,
           per_period: int = DETECT_SAMPLES) -> tuple[np.ndarray, ...]:
    """(t, x, v, a) at t = 0 and ``per_period`` (a divisor of stepsPerPeriod) times per period
    over n periods, from (x, v) = y at t = 0."""
    driver.start(params, float(y[0]), float(y[1]), t0=0.0)
    first = driver.read()
    d = driver.dense(int(n), per_period)
    t = np.r_[0.0, d["t"]]
    return (t, np.r_[first["x"], d["x"]], np.r_[first["v"], d["v"]],
            np.r_[first["a"], d["a"]])


def orbit_extrema(driver: Driver, params: Mapping[str, Any], y: State, n: int,
                  per_period: int = DETECT_SAMPLES) -> list[Extremum]:
    """The extrema of x over one lap [0, nT) of the period-n orbit through y (at t = 0), with
    their nearer boundary and gap."""
    from .driver import dense_samples

    steps = int(driver.check_parameters(params).get("stepsPerPeriod",
                                                    driver.defaults["stepsPerPeriod"]))
    m = dense_samples(steps, per_period)
    t, x, v, a = sample(driver, params, y, n, m)
    lap = t[-1]
    b = float(driver.params["b"])
    out = []
    for te, xe, kind in extrema(t, x, v, a):
        if te >= lap:
            continue
        bd, g = gap_of(xe, b)
        out.append(Extremum(te, xe, kind, bd, g))
    return out


def refine(driver: Driver, params: Mapping[str, Any], y: State, n: int, time: float, kind: str,
           half_width: int = WINDOW_STEPS) -> Extremum:
    """The extremum of x of the given kind nearest ``time`` (in [0, nT)) on the second lap of
    the trajectory from y at t = 0, measured from every sub-step of a window of
    2·``half_width`` sub-steps around nT + time. Its ``time`` is given back in [0, nT).

    One FMU run to the window's start, then one step per sub-step through the window. On a
    periodic orbit the second lap is the first; off the orbit (Newton, finite differences) it
    is a smooth function of y all the same, and it keeps the window away from t = 0 when the
    extremum sits near a period end."""
    driver.start(params, float(y[0]), float(y[1]), t0=0.0)
    p = driver.params
    steps = int(p["stepsPerPeriod"])
    period = 2.0 * math.pi / float(p["omega"])
    lap = n * period
    h = period / steps
    target = lap + float(time) % lap
    j0 = max(1, int(math.floor(target / h)) - half_width)
    js = range(j0, j0 + 2 * half_width + 1)
    t0 = grid_time(j0, steps, period)
    driver.step(0.0, t0)
    ts, xs, vs, accs = [], [], [], []
    r = driver.read()
    ts.append(t0)
    xs.append(r["x"])
    vs.append(r["v"])
    accs.append(r["a"])
    for j in js[1:]:
        tj = grid_time(j, steps, period)
        driver.step(ts[-1], tj - ts[-1])
        r = driver.read()
        ts.append(tj)
        xs.append(r["x"])
        vs.append(r["v"])
        accs.append(r["a"])
    found = [e for e in extrema(ts, xs, vs, accs) if e[2] == kind]
    if not found:
        raise ValueError(f"no {kind}imum of x within {half_width} sub-steps of t = {time:.6g} "
                         f"(+ nT)")
    te, xe, _ = min(found, key=lambda e: abs(e[0] - target))
    bd, g = gap_of(xe, float(p["b"]))
    return Extremum(te - lap, xe, kind, bd, g)


def refine_near(driver: Driver, params: Mapping[str, Any], y: State, n: int, time: float,
                kind: str, widths: Sequence[int] = (WINDOW_STEPS, 12, 40)) -> Extremum:
    """:func:`refine` with a wider window when the extremum has moved out of the first
    one (ValueError if it is in none)."""
    for i, width in enumerate(widths):
        try:
            return refine(driver, params, y, n, time, kind, half_width=width)
        except ValueError:
            if i == len(widths) - 1:
                raise
    raise ValueError("no window")


class Follower:
    """One extremum of x (its kind, near a time) followed along a family of orbits: each
    :meth:`at` measures it (:func:`refine_near`) and moves the time to where it was found."""

    def __init__(self, driver: Driver, n: int, time: float, kind: str) -> None:
        self.driver, self.n, self.time, self.kind = driver, int(n), float(time), kind
        self.last: Extremum | None = None

    def at(self, params: Mapping[str, Any], y: State) -> Extremum:
        ext = refine_near(self.driver, params, y, self.n, self.time, self.kind)
        self.time, self.last = ext.time, ext
        return ext


def match(before: list[Extremum], after: list[Extremum], lap: float,
          max_shift: float) -> list[tuple[Extremum, Extremum]]:
    """Pairs (e, f) of extrema of two neighbouring orbits of a branch: the same kind, the same
    boundary, times within ``max_shift`` of each other (on the circle of length ``lap``)."""
    pairs = []
    for e in before:
        cands = [f for f in after if f.kind == e.kind and f.boundary == e.boundary]
        if not cands:
            continue
        f = min(cands, key=lambda c: _circular(c.time - e.time, lap))
        if _circular(f.time - e.time, lap) <= max_shift:
            pairs.append((e, f))
    return pairs


def _circular(dt: float, lap: float) -> float:
    d = abs(dt) % lap
    return min(d, lap - d)


def crossings(before: list[Extremum], after: list[Extremum], lap: float,
              max_shift: float) -> list[tuple[Extremum, Extremum]]:
    """The matched pairs whose gap changes sign: a grazing lies between the two orbits."""
    return [(e, f) for e, f in match(before, after, lap, max_shift)
            if (e.gap > 0.0) != (f.gap > 0.0)]
