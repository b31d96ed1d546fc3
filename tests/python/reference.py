"""Independent high-accuracy reference solution of the GearPair model.

This module does not use the FMU. It integrates the dimensionless gear-pair equation
(Wang, Shan, Chen 2022, eq. 17)::

    x'' + 2 xi x' + (1 + eps cos(omega t)) f(x) = Fm + Fext + Fh omega^2 sin(omega t + phi)
    f(x) = x - b (x > b),  0 (|x| <= b),  x + b (x < -b)

with scipy's DOP853 at tight tolerances, *piecewise*: the clearance function has kinks at
x = +-b, so inside each region (drive-side contact, separated, back-side contact) the right-hand
side is smooth and the integrator is restarted at every crossing, which is located as a terminal
event. This keeps DOP853 at its full order everywhere, which is what makes it a valid yardstick
for a 4th-order fixed-step scheme.

Besides the trajectory sampled at the mesh periods t = t0 + k T (T = 2 pi / omega) it provides:

* the variational (tangent) equation integrated with the state, giving the monodromy matrix of
  the stroboscopic (Poincare) map. ``f`` is continuous, so the vector field is continuous across
  x = +-b and the saltation matrix at a crossing is the identity: the tangent just switches its
  coefficient f'(x) from 1 to 0 or back;
* a Newton solver for periodic orbits of the Poincare map and their Floquet multipliers, and the
  largest Lyapunov exponent of such an orbit, log(max |mu|) / (n T);
* the closed-form solution of the linear limit b = 0, eps = 0 (a damped, harmonically forced
  oscillator), used to check this module itself.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.integrate import solve_ivp

#: default tolerances of the reference integrator
RTOL: float = 1e-12
ATOL: float = 1e-12

#: region codes, the same convention as the FMU's ``contact`` output
DRIVE: int = 1
SEPARATED: int = 0
BACK: int = -1


@dataclass(frozen=True)
class Params:
    """Model parameters (names as in the FMU's variable table)."""

    xi: float = 0.05
    eps: float = 0.1
    b: float = 0.5
    Fm: float = 0.1
    Fh: float = 0.3
    omega: float = 1.0
    phi: float = 0.0
    Fext: float = 0.0

    @property
    def period(self) -> float:
        """Mesh period T = 2 pi / omega."""
        return 2.0 * math.pi / self.omega

    def with_(self, **changes: float) -> Params:
        """A copy with some fields changed."""
        return replace(self, **changes)


def region_of(x: float, v: float, b: float) -> int:
    """Region of the state (x, v): +1 for x > b, -1 for x < -b, 0 in between.

    On a boundary the velocity decides which side the motion is about to enter.
    """
    if x > b or (x == b and v > 0.0):
        return DRIVE
    if x < -b or (x == -b and v < 0.0):
        return BACK
    return SEPARATED


def clearance(x: float, b: float) -> float:
    """The clearance (backlash) function f(x)."""
    if x > b:
        return x - b
    if x < -b:
        return x + b
    return 0.0


def _make_rhs(p: Params, region: int, tangent: bool) -> Callable[[float, np.ndarray], np.ndarray]:
    """Smooth right-hand side valid in one region (extended smoothly beyond its boundary).

    The state is ``[x, v]``, or with ``tangent`` ``[x, v, dx1, dv1, dx2, dv2]`` where
    ``(dx1, dv1)`` and ``(dx2, dv2)`` are the columns of the fundamental matrix.
    """
    xi2 = 2.0 * p.xi
    eps, b, om, phi = p.eps, p.b, p.omega, p.phi
    load = p.Fm + p.Fext
    amp = p.Fh * om * om
    shift = -b if region == DRIVE else (b if region == BACK else 0.0)
    slope = 0.0 if region == SEPARATED else 1.0

    if not tangent:
        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            x, v = y[0], y[1]
            k = 1.0 + eps * math.cos(om * t)
            return np.array([
                v,
                load + amp * math.sin(om * t + phi) - xi2 * v - k * slope * (x + shift),
            ])
        return rhs

    def rhs_t(t: float, y: np.ndarray) -> np.ndarray:
        x, v = y[0], y[1]
        k = 1.0 + eps * math.cos(om * t)
        ks = k * slope
        return np.array([
            v,
            load + amp * math.sin(om * t + phi) - xi2 * v - ks * (x + shift),
            y[3],
            -ks * y[2] - xi2 * y[3],
            y[5],
            -ks * y[4] - xi2 * y[5],
        ])
    return rhs_t


def _events(p: Params, region: int) -> list[Callable[[float, np.ndarray], float]]:
    """Terminal events marking the exit from ``region`` (each carries the next region)."""
    b = p.b

    def up(t: float, y: np.ndarray) -> float:  # x rising through +b
        return y[0] - b

    def down(t: float, y: np.ndarray) -> float:  # x falling through -b
        return y[0] + b

    up.terminal = True  # type: ignore[attr-defined]
    down.terminal = True  # type: ignore[attr-defined]
    if region == SEPARATED:
        up.direction = 1.0  # type: ignore[attr-defined]
        down.direction = -1.0  # type: ignore[attr-defined]
        up.target, down.target = DRIVE, BACK  # type: ignore[attr-defined]
        return [up, down]
    if region == DRIVE:
        up.direction = -1.0  # type: ignore[attr-defined]
        up.target = SEPARATED  # type: ignore[attr-defined]
        return [up]
    down.direction = 1.0  # type: ignore[attr-defined]
    down.target = SEPARATED  # type: ignore[attr-defined]
    return [down]


def _velocity_zero(t: float, y: np.ndarray) -> float:
    """Event function of an extremum of x (not terminal)."""
    return y[1]


@dataclass
class Segment:
    """Result of integrating over one time interval."""

    y: np.ndarray  #: final state (and tangent columns, if requested)
    region: int  #: region at the end
    crossings: int  #: number of located crossings of x = +-b
    crossing_times: list[float] = field(default_factory=list)  #: when they happened


def integrate(
    p: Params,
    y0: Sequence[float],
    t0: float,
    t1: float,
    region: int | None = None,
    *,
    tangent: bool = False,
    rtol: float = RTOL,
    atol: float = ATOL,
    extrema: list | None = None,
    shallow: bool = False,
) -> Segment:
    """Integrate from ``t0`` to ``t1`` piecewise between crossings of x = +-b.

    Each crossing ends the current DOP853 run (terminal event); the state there is taken from
    the integrator's dense output, x is set exactly on the boundary and the run restarts with
    the smooth right-hand side of the new region. With ``extrema`` (a list), every local
    extremum of x on the way, a zero of v located as a non-terminal event on the dense output,
    is appended to it as (t, x, "max" or "min").

    An event is seen where its function changes sign between two steps of DOP853, so a contact
    that begins and ends within one step (an orbit dipping less than about a·step²/8 beyond
    ±b, next to a grazing) is missed. With ``shallow``, the extrema of x are watched as well,
    and one that lies beyond a boundary the current region does not reach (a maximum above +b
    or a minimum below −b while separated, a minimum below +b in drive contact, a maximum above
    −b in back contact) marks such a missed crossing: the run is repeated up to that extremum
    with dense output and the first crossing located on it by Brent's method.
    """
    y = np.array(y0, dtype=float)
    if tangent and y.size == 2:
        y = np.concatenate([y, [1.0, 0.0, 0.0, 1.0]])
    if region is None:
        region = region_of(y[0], y[1], p.b)
    t = float(t0)
    crossings = 0
    crossing_times: list[float] = []
    guard = 0
    watch = extrema is not None or shallow
    dip = 0.0           # > 0 right after a missed crossing: half the length of that contact
    while t < t1:
        guard += 1
        if guard > 100000:
            raise RuntimeError("reference integrator: too many crossings (chattering?)")
        evs = _events(p, region)
        terminal = len(evs)
        rhs = _make_rhs(p, region, tangent)
        # a contact entered at a located missed crossing is integrated with steps of a
        # quarter of its half-length until it is left, so its exit is seen as an event
        end = min(t1, t + 4.0 * dip) if dip > 0.0 else t1
        sol = solve_ivp(
            rhs, (t, end), y, method="DOP853", rtol=rtol, atol=atol,
            events=evs + ([_velocity_zero] if watch else []),
            **({"max_step": dip / 4.0} if dip > 0.0 else {}),
        )
        dip = 0.0
        if sol.status < 0:
            raise RuntimeError(f"reference integrator failed: {sol.message}")
        found = []
        if watch:
            for te, ye in zip(sol.t_events[terminal], sol.y_events[terminal]):
                # v falls through 0 at a maximum of x, rises at a minimum (a = dv/dt)
                a = _make_rhs(p, region, False)(float(te), ye[:2])[1]
                found.append((float(te), float(ye[0]), "max" if a < 0.0 else "min"))
        missed = _missed_crossing(p, region, found) if shallow else None
        if missed is not None:
            t_ext, target, sign = missed
            t, y = _locate_missed(rhs, t, y, t_ext, p.b * sign, rtol, atol)
            if extrema is not None:
                extrema.extend(e for e in found if e[0] < t)
            region = target
            crossings += 1
            crossing_times.append(t)
            dip = max(t_ext - t, 1e-12)
            continue
        if extrema is not None:
            extrema.extend(found)
        if sol.status == 0:
            y = sol.y[:, -1].copy()
            t = end
            continue
        # a terminal event: find which one fired
        fired = [i for i, te in enumerate(sol.t_events[:terminal]) if te.size]
        i = fired[0]
        t = float(sol.t_events[i][0])
        y = sol.y_events[i][0].copy()
        y[0] = p.b if evs[i].__name__ == "up" else -p.b
        region = evs[i].target  # type: ignore[attr-defined]
        crossings += 1
        crossing_times.append(t)
    return Segment(y=y, region=region, crossings=crossings, crossing_times=crossing_times)


#: a missed contact shallower than this is left alone: its effect on the state, of order
#: depth^(3/2), is far below the integration tolerance (and a grazing extremum, on the
#: boundary to rounding, would otherwise be entered and left at the same instant forever)
SHALLOW_DEPTH = 1e-10


def _missed_crossing(p: Params, region: int, found: list) -> tuple[float, int, float] | None:
    """(time of the extremum, region entered, boundary sign) of the first extremum of x
    more than SHALLOW_DEPTH beyond a boundary that the run in ``region`` did not cross, or
    None."""
    b, d = p.b, SHALLOW_DEPTH
    for te, xe, kind in found:
        if region == SEPARATED and kind == "max" and xe > b + d:
            return te, DRIVE, 1.0
        if region == SEPARATED and kind == "min" and xe < -b - d:
            return te, BACK, -1.0
        if region == DRIVE and kind == "min" and xe < b - d:
            return te, SEPARATED, 1.0
        if region == BACK and kind == "max" and xe > -b + d:
            return te, SEPARATED, -1.0
    return None


def _locate_missed(rhs, t: float, y: np.ndarray, t_ext: float, boundary: float, rtol: float,
                   atol: float) -> tuple[float, np.ndarray]:
    """The first crossing of x = boundary on the run from (t, y) to t_ext (where x is beyond
    it): the run repeated with dense output, the sign change bracketed on a fine grid of the
    dense output and located by Brent's method. Returns (time, state with x on the boundary)."""
    from scipy.optimize import brentq

    sol = solve_ivp(rhs, (t, t_ext), y, method="DOP853", rtol=rtol, atol=atol,
                    dense_output=True)
    grid = np.linspace(t, t_ext, 201)
    f = sol.sol(grid)[0] - boundary
    inside = np.sign(f[0])
    k = int(np.argmax(np.sign(f) != inside))
    tc = brentq(lambda s: sol.sol(s)[0] - boundary, grid[k - 1], grid[k], xtol=1e-15,
                rtol=4 * np.finfo(float).eps)
    yc = sol.sol(tc).copy()
    yc[0] = boundary
    return float(tc), yc


def poincare(
    p: Params,
    x0: float,
    v0: float,
    n_periods: int,
    *,
    t0: float = 0.0,
    rtol: float = RTOL,
    atol: float = ATOL,
) -> np.ndarray:
    """(x, v) at t = t0 + k T for k = 0..n_periods, shape (n_periods + 1, 2).

    Each period is integrated as its own interval, starting exactly at t0 + k T, so that the
    sample times are the same floating-point numbers as a master's communication points.
    """
    T = p.period
    out = np.empty((n_periods + 1, 2))
    y = np.array([x0, v0], dtype=float)
    out[0] = y
    region = region_of(x0, v0, p.b)
    for k in range(n_periods):
        seg = integrate(p, y, t0 + k * T, t0 + (k + 1) * T, region, rtol=rtol, atol=atol)
        y, region = seg.y, seg.region
        out[k + 1] = y
    return out


def sample(
    p: Params,
    x0: float,
    v0: float,
    times: Sequence[float],
    *,
    rtol: float = RTOL,
    atol: float = ATOL,
) -> np.ndarray:
    """(x, v) at the given increasing ``times`` (the first one is the initial time)."""
    times = list(times)
    out = np.empty((len(times), 2))
    y = np.array([x0, v0], dtype=float)
    out[0] = y
    region = region_of(x0, v0, p.b)
    for k in range(1, len(times)):
        seg = integrate(p, y, times[k - 1], times[k], region, rtol=rtol, atol=atol)
        y, region = seg.y, seg.region
        out[k] = y
    return out


def monodromy(
    p: Params,
    y0: Sequence[float],
    n_periods: int = 1,
    *,
    t0: float = 0.0,
    rtol: float = RTOL,
    atol: float = ATOL,
    shallow: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """State after ``n_periods`` and the Jacobian of the n-fold Poincare map at ``y0``.

    Returns ``(y_end, Phi)`` with ``Phi`` the 2x2 fundamental matrix of the variational
    equation from ``t0`` to ``t0 + n T`` (Phi(t0) = I). ``shallow``: see :func:`integrate`.
    """
    T = p.period
    y = np.concatenate([np.asarray(y0, dtype=float)[:2], [1.0, 0.0, 0.0, 1.0]])
    region = region_of(y[0], y[1], p.b)
    for k in range(n_periods):
        seg = integrate(p, y, t0 + k * T, t0 + (k + 1) * T, region, tangent=True,
                        rtol=rtol, atol=atol, shallow=shallow)
        y, region = seg.y, seg.region
    phi_m = np.array([[y[2], y[4]], [y[3], y[5]]])
    return y[:2].copy(), phi_m


@dataclass
class PeriodicOrbit:
    """A fixed point of the n-fold Poincare map and its stability."""

    y: np.ndarray  #: (x, v) on the orbit at t0 (mod n T)
    n: int  #: period in mesh periods
    monodromy: np.ndarray  #: Jacobian of the n-fold map at y
    multipliers: np.ndarray  #: Floquet multipliers (eigenvalues of monodromy)
    residual: float  #: |P^n(y) - y|

    def largest_lyapunov(self, period: float) -> float:
        """log(max |mu|) / (n T): the largest Lyapunov exponent of the orbit."""
        return float(np.log(np.max(np.abs(self.multipliers))) / (self.n * period))


def find_periodic_orbit(
    p: Params,
    y_guess: Sequence[float],
    n: int,
    *,
    t0: float = 0.0,
    tol: float = 1e-11,
    max_iter: int = 30,
    rtol: float = RTOL,
    atol: float = ATOL,
    shallow: bool = False,
) -> PeriodicOrbit:
    """Newton's method on P^n(y) - y = 0 with the monodromy matrix as Jacobian."""
    y = np.asarray(y_guess, dtype=float)[:2].copy()
    for _ in range(max_iter):
        y_end, phi_m = monodromy(p, y, n, t0=t0, rtol=rtol, atol=atol,
                                 shallow=shallow)
        r = y_end - y
        if np.max(np.abs(r)) < tol:
            mu = np.linalg.eigvals(phi_m)
            return PeriodicOrbit(y=y, n=n, monodromy=phi_m, multipliers=mu,
                                 residual=float(np.max(np.abs(r))))
        y = y - np.linalg.solve(phi_m - np.eye(2), r)
    raise RuntimeError(f"no periodic orbit of period {n} found near {y_guess}")


def linear_closed_form(
    p: Params,
    x0: float,
    v0: float,
    t: float | np.ndarray,
    *,
    t0: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Exact solution of the linear limit b = 0, eps = 0 (requires 0 <= xi < 1).

    x'' + 2 xi x' + x = Fm + Fext + F sin(omega t + phi), F = Fh omega^2. The particular
    solution is Fm + Fext + Im(X exp(i(omega t + phi))) with X = F / (1 - omega^2 + 2 i xi
    omega); the homogeneous part exp(-xi tau)(c1 cos(wd tau) + c2 sin(wd tau)), tau = t - t0,
    wd = sqrt(1 - xi^2), matches the initial condition at t0.
    """
    if p.b != 0.0 or p.eps != 0.0:
        raise ValueError("closed form only for b = 0 and eps = 0")
    if not 0.0 <= p.xi < 1.0:
        raise ValueError("closed form written for underdamped 0 <= xi < 1")
    om, xi = p.omega, p.xi
    big_x = p.Fh * om * om / complex(1.0 - om * om, 2.0 * xi * om)
    static = p.Fm + p.Fext

    def particular(tt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        e = np.exp(1j * (om * tt + p.phi))
        return static + np.imag(big_x * e), np.imag(1j * om * big_x * e)

    t = np.asarray(t, dtype=float)
    xp0, vp0 = particular(np.asarray(t0, dtype=float))
    c1 = x0 - float(xp0)
    wd = math.sqrt(1.0 - xi * xi)
    c2 = (v0 - float(vp0) + xi * c1) / wd
    tau = t - t0
    decay = np.exp(-xi * tau)
    cs, sn = np.cos(wd * tau), np.sin(wd * tau)
    xh = decay * (c1 * cs + c2 * sn)
    vh = decay * ((-xi * c1 + wd * c2) * cs + (-xi * c2 - wd * c1) * sn)
    xp, vp = particular(t)
    return xp + xh, vp + vh


def rk4_poincare(
    p: Params,
    x0: float,
    v0: float,
    n_periods: int,
    steps_per_period: int,
    *,
    locate: bool,
    t0: float = 0.0,
) -> np.ndarray:
    """A simple Python RK4 (plain, or split at located crossings), for self-checks only.

    This is not used to judge the FMU; it documents what the convergence orders of the two
    schemes are expected to be (plain RK4 across the kinks: about 2; split: about 4).
    """
    T = p.period
    h = T / steps_per_period
    out = np.empty((n_periods + 1, 2))
    y = np.array([x0, v0], dtype=float)
    out[0] = y

    def f(t: float, y: np.ndarray, reg: int | None) -> np.ndarray:
        x, v = y
        k = 1.0 + p.eps * math.cos(p.omega * t)
        if reg is None:
            fx = clearance(x, p.b)
        else:
            fx = 0.0 if reg == SEPARATED else (x - p.b if reg == DRIVE else x + p.b)
        return np.array([v, p.Fm + p.Fext + p.Fh * p.omega ** 2 * math.sin(p.omega * t + p.phi)
                         - 2 * p.xi * v - k * fx])

    def step(t: float, y: np.ndarray, dt: float, reg: int | None) -> np.ndarray:
        k1 = f(t, y, reg)
        k2 = f(t + dt / 2, y + dt / 2 * k1, reg)
        k3 = f(t + dt / 2, y + dt / 2 * k2, reg)
        k4 = f(t + dt, y + dt * k3, reg)
        return y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    def in_region(y: np.ndarray, reg: int) -> bool:
        return region_of(y[0], y[1], p.b) == reg

    for k in range(n_periods):
        for j in range(steps_per_period):
            t = t0 + k * T + j * h
            if not locate:
                y = step(t, y, h, None)
                continue
            tt, remaining = t, h
            while remaining > 0.0:
                reg = region_of(y[0], y[1], p.b)
                yn = step(tt, y, remaining, reg)
                if in_region(yn, reg):
                    y = yn
                    break
                # bisect the sub-step length down to the crossing of the region's smooth flow
                lo, hi = 0.0, remaining
                for _ in range(70):
                    mid = 0.5 * (lo + hi)
                    if in_region(step(tt, y, mid, reg), reg):
                        lo = mid
                    else:
                        hi = mid
                yc = step(tt, y, hi, reg)
                if reg == SEPARATED:
                    yc[0] = p.b if yc[0] > 0 else -p.b
                else:
                    yc[0] = p.b if reg == DRIVE else -p.b
                y = yc
                tt += hi
                remaining -= hi
        out[k + 1] = y
    return out


# ------------------------------------------------------------------------------------------
# bifurcation points: the extended systems of gearpair.curves, solved on the DOP853 map
def extremum_near(
    p: Params,
    y0: Sequence[float],
    n: int,
    t: float,
    kind: str,
    *,
    window: float = 0.3,
    rtol: float = RTOL,
    atol: float = ATOL,
    shallow: bool = True,
) -> tuple[float, float]:
    """(time in [0, nT), x) of the extremum of x of ``kind`` ("max" or "min") nearest
    nT + t on the trajectory from y0 at t = 0 (its second lap, as gearpair.grazing.refine)."""
    lap = n * p.period
    centre = lap + t % lap
    seg = integrate(p, y0, 0.0, centre - window, rtol=rtol, atol=atol, shallow=shallow)
    found: list = []
    integrate(p, seg.y, centre - window, centre + window, seg.region, rtol=rtol, atol=atol,
              extrema=found, shallow=shallow)
    cands = [e for e in found if e[2] == kind]
    if not cands:
        raise RuntimeError(f"no {kind}imum of x within {window} of t = {centre}")
    te, xe, _ = min(cands, key=lambda e: abs(e[0] - centre))
    return te - lap, xe


def bifurcation_residual(
    kind: str,
    p: Params,
    y: Sequence[float],
    n: int,
    extremum: tuple[float, str] | None = None,
    *,
    rtol: float = RTOL,
    atol: float = ATOL,
    shallow: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """(P^n(y) − y, g) and the monodromy matrix, g = det(M − I) ("fold"), det(M + I)
    ("period doubling") or the gap x_e − b (x_e + b: −(x_e + b)) of the extremum
    (time, kind) ("grazing"). ``shallow`` (default here: next to a grazing a contact may
    begin and end within one DOP853 step): see :func:`integrate`."""
    y = np.asarray(y, dtype=float)
    end, m = monodromy(p, y, n, rtol=rtol, atol=atol, shallow=shallow)
    if kind == "fold":
        g = float(np.linalg.det(m - np.eye(2)))
    elif kind == "period doubling":
        g = float(np.linalg.det(m + np.eye(2)))
    elif kind == "grazing":
        if extremum is None:
            raise ValueError("a grazing needs the extremum (time, kind)")
        _, xe = extremum_near(p, y, n, extremum[0], extremum[1], rtol=rtol, atol=atol,
                              shallow=shallow)
        g = xe - p.b if xe >= 0.0 else -(xe + p.b)
    else:
        raise ValueError(f"unknown kind {kind!r}")
    return np.r_[end - y, g], m


def solve_bifurcation(
    kind: str,
    p: Params,
    name: str,
    n: int,
    y_guess: Sequence[float],
    value_guess: float,
    extremum: tuple[float, str] | None = None,
    *,
    fixed_x: float | None = None,
    name2: str | None = None,
    value2_guess: float | None = None,
    tol: float = 1e-10,
    h: float = 1e-6,
    max_iter: int = 20,
    rtol: float = RTOL,
    atol: float = ATOL,
    shallow: bool = True,
) -> tuple[np.ndarray, float, np.ndarray]:
    """Newton (central-difference Jacobian of the DOP853 residuals) on the extended system
    P^n(y) = y, g = 0 in the unknowns (x, v, p.name). With ``fixed_x`` the unknowns are
    (v, p.name, p.name2) at x = fixed_x instead (a point of a curve in two parameters
    labelled by x). Returns (y, the value of ``name``, z) with z the unknowns."""
    if fixed_x is None:
        z = np.r_[np.asarray(y_guess, dtype=float)[:2], float(value_guess)]
    else:
        z = np.array([float(y_guess[1]), float(value_guess), float(value2_guess)])

    def unpack(z: np.ndarray) -> tuple[Params, np.ndarray]:
        if fixed_x is None:
            return p.with_(**{name: z[2]}), z[:2]
        return p.with_(**{name: z[1], name2: z[2]}), np.array([fixed_x, z[0]])

    def residual(z: np.ndarray) -> np.ndarray:
        pp, y = unpack(z)
        return bifurcation_residual(kind, pp, y, n, extremum, rtol=rtol, atol=atol,
                                    shallow=shallow)[0]

    for _ in range(max_iter):
        r = residual(z)
        if np.abs(r).max() < tol:
            pp, y = unpack(z)
            return y, float(getattr(pp, name)), z
        jac = np.empty((3, 3))
        for j in range(3):
            e = np.zeros(3)
            e[j] = h
            jac[:, j] = (residual(z + e) - residual(z - e)) / (2 * h)
        z = z - np.linalg.solve(jac, r)
    raise RuntimeError(f"the {kind} system did not converge (residual {np.abs(r).max():.2e})")
