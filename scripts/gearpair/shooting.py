"""Periodic orbits of the GearPair FMU by shooting on its Poincaré map.

The stroboscopic (Poincaré) map P takes the state (x, v) at a period end t = kT (T = 2π/omega,
forcing phase 0) to the state one mesh period later; a period-n orbit is a fixed point of P^n.
Newton's method on F(y) = P^n(y) − y needs the monodromy matrix M = DP^n(y), and the FMU provides
it: one ``doStep`` of n periods from (x0, v0) at t0 = 0, then its state-transition-matrix outputs
(stmXX ... stmVV times 2^stmExponent, :meth:`Driver.return_map`), which re-integrate the step with
the variational equation, contact switches included. A Newton step therefore costs about twice
the simulation of n periods, whatever the stability of the orbit: unstable orbits (saddles),
which no brute-force simulation settles on, are found as easily as stable ones.

Every evaluation restarts the instance at t = 0 from the given state (``Driver.start``: reset,
parameters, start values of x and v), so fixed parameters such as omega may change from one
evaluation to the next (:mod:`gearpair.continuation` continues branches in omega that way).

What is found is a fixed point of the FMU's numerical map (RK4 with located contacts,
h = T / stepsPerPeriod), converged to ``tol`` (1e-11 by default); it differs from the exact
orbit of eq. 17 by the integration error, about 1e-6 at the default 200 steps per period.

**Multipliers.** The divergence of the vector field is −2ξ everywhere (the clearance function
enters the acceleration only through x), so det M = exp(−2ξ·n·T) for every orbit (Liouville;
the RK4 map matches it to its integration error): the two Floquet multipliers multiply to
D = exp(−2ξnT) < 1. A complex pair has |μ| = sqrt(D), the exponent −ξ; an orbit can lose
stability only through a real multiplier crossing +1 (fold) or −1 (period doubling), never
through a complex pair crossing the unit circle: the map has no Neimark–Sacker bifurcation, so
no invariant torus (quasi-periodic motion) is born from a periodic orbit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .driver import FMUError, InputError
from .parallel import FMU

#: a state (x, v): an array or a pair of numbers
State = np.ndarray | Sequence[float]

DEFAULT_TOL = 1e-11          # max |P^n(y) - y| at convergence
DEFAULT_MAX_ITER = 40
DEFAULT_MAX_STEP = 0.5       # largest Newton step (max norm): the map is only piecewise smooth
PARAM_STEP = 1e-6            # central-difference step of the parameter derivative (relative)
PERIOD_RTOL = 1e-7           # P^d(y) = y within this (relative to the orbit size, at least 1)


class ShootingError(RuntimeError):
    """Newton's method on P^n(y) = y did not converge."""


class PoincareMap:
    """The n-fold Poincaré map of the FMU, y -> P^n(y), and its Jacobian from the FMU's
    state-transition matrix.

    >>> pm = PoincareMap("target/fmu/fmi3/GearPair.fmu", dict(LIGHT, xi=0.16), n=2)
    >>> y2, M = pm([0.5, -0.1])           # P^2 of (0.5, -0.1) and its monodromy matrix

    ``params`` are the model parameters of every evaluation; keyword arguments of the calls
    override them (e.g. ``pm(y, xi=0.12)``). ``evaluations`` counts FMU runs."""

    def __init__(self, fmu: FMU, params: Mapping[str, Any], n: int = 1) -> None:
        from .parallel import get_driver

        if int(n) < 1:
            raise InputError(f"the period must be at least 1, not {n}")
        self.fmu = fmu
        self.params = dict(params)
        self.n = int(n)
        self.driver = get_driver(fmu)
        self.params = self.driver.check_parameters(self.params)
        self._runs = [0]             # shared with the maps made by with_period

    @property
    def evaluations(self) -> int:
        """FMU runs made by this map and the ones derived from it."""
        return self._runs[0]

    def with_period(self, n: int) -> PoincareMap:
        """The same map iterated n times instead (the evaluation counter is shared)."""
        other = PoincareMap.__new__(PoincareMap)
        other.__dict__.update(self.__dict__)
        other.n = int(n)
        return other

    def period(self, **changes: Any) -> float:
        """The mesh period T = 2π/omega of these parameters."""
        return 2.0 * math.pi / float(dict(self.params, **changes)["omega"])

    def __call__(self, y: State, n: int | None = None, /,
                 **changes: Any) -> tuple[np.ndarray, np.ndarray]:
        """(P^n(y), DP^n(y)): one FMU run of n periods from y at t = 0."""
        gp = self.driver
        gp.start(dict(self.params, **changes), float(y[0]), float(y[1]), t0=0.0)
        self._runs[0] += 1
        return gp.return_map(int(n or self.n))

    def residual(self, y: State, /, **changes: Any) -> tuple[np.ndarray, np.ndarray]:
        """(F(y), M) with F(y) = P^n(y) − y and M = DP^n(y)."""
        end, m = self(y, **changes)
        return end - np.asarray(y, float), m

    def points(self, y: State, n: int | None = None, /, **changes: Any) -> np.ndarray:
        """(n + 1, 2) array y, P(y), ..., P^n(y): the orbit's Poincaré points, closed."""
        n = int(n or self.n)
        gp = self.driver
        gp.start(dict(self.params, **changes), float(y[0]), float(y[1]), t0=0.0)
        self._runs[0] += 1
        return np.vstack([np.asarray(y, float)[None, :2], gp.periods(n).xv])

    def parameter_derivative(self, y: State, name: str, value: float | None = None,
                             rel_step: float = PARAM_STEP, /, **changes: Any) -> np.ndarray:
        """dP^n(y)/d(name) by central differences (forward ones where the parameter may not go
        below zero). The FMU gives the state derivative only; the parameter's is one column."""
        p = dict(self.params, **changes)
        value = float(p[name] if value is None else value)
        h = rel_step * max(1.0, abs(value))
        p.pop(name, None)
        hi = self(y, **p, **{name: value + h})[0]
        if value - h < 0.0:                 # xi, omega, ... must stay >= 0
            mid = self(y, **p, **{name: value})[0]
            forward: np.ndarray = (hi - mid) / h
            return forward
        lo = self(y, **p, **{name: value - h})[0]
        derivative: np.ndarray = (hi - lo) / (2.0 * h)
        return derivative


@dataclass
class Orbit:
    """A fixed point of P^n with its stability: the result of :func:`shoot`."""

    y: np.ndarray                # (x, v) on the orbit at t = 0 (mod nT), forcing phase 0
    n: int                       # period used in the shooting (mesh periods)
    params: dict[str, Any]       # model parameters
    monodromy: np.ndarray        # DP^n(y), from the FMU's state-transition matrix
    multipliers: np.ndarray      # its eigenvalues (complex), largest modulus first
    residual: float              # max |P^n(y) − y|
    iterations: int              # Newton iterations
    minimal_period: int          # smallest d dividing n with P^d(y) = y
    points: np.ndarray | None = field(repr=False, default=None)  # (minimal_period, 2) points
    evaluations: int = 0         # FMU runs used

    @property
    def period_time(self) -> float:
        """n·T, the time of one pass of P^n."""
        return self.n * 2.0 * math.pi / float(self.params["omega"])

    @property
    def stable(self) -> bool:
        """Attracting: every multiplier inside the unit circle."""
        return bool(np.abs(self.multipliers).max() < 1.0)

    @property
    def lyapunov(self) -> float:
        """Largest Lyapunov exponent of the orbit, log max|μ| / (nT), per unit time."""
        return float(math.log(np.abs(self.multipliers).max()) / self.period_time)

    @property
    def kind(self) -> str:
        """'stable focus' (complex pair), 'stable node', 'stable flip node' (a negative
        multiplier), 'saddle' (μ > 1), 'flip saddle' (μ < −1) or 'repeller'."""
        return multiplier_kind(self.multipliers)

    def to_dict(self) -> dict[str, Any]:
        mu = self.multipliers
        return {"y": [float(u) for u in self.y], "n": self.n,
                "minimal_period": self.minimal_period,
                "params": {k: v for k, v in self.params.items()},
                "monodromy": np.asarray(self.monodromy, float).tolist(),
                "multipliers": [[float(m.real), float(m.imag)] for m in mu],
                "multiplier_moduli": [float(a) for a in np.abs(mu)],
                "stable": self.stable, "kind": self.kind, "lyapunov": self.lyapunov,
                "residual": self.residual, "iterations": self.iterations,
                "evaluations": self.evaluations,
                "points": None if self.points is None else np.asarray(self.points).tolist()}


def sorted_multipliers(m: np.ndarray) -> np.ndarray:
    """Eigenvalues of a 2×2 matrix, complex, largest modulus first (real pairs exactly real)."""
    mu = np.linalg.eigvals(np.asarray(m, float)).astype(complex)
    if abs(mu[0].imag) < 1e-14 * max(1.0, abs(mu[0])):
        mu = mu.real.astype(complex)
    ordered: np.ndarray = mu[np.argsort(-np.abs(mu), kind="stable")]
    return ordered


def multiplier_kind(mu: np.ndarray) -> str:
    """Stability type of a 2-D fixed point from its multipliers (see :attr:`Orbit.kind`)."""
    mods = np.abs(mu)
    if abs(mu[0].imag) > 0:
        return "stable focus" if mods.max() < 1 else "unstable focus"
    big = mu[0].real
    if mods.max() < 1:
        return "stable flip node" if np.any(mu.real < 0) else "stable node"
    if mods.min() >= 1:
        return "repeller"
    return "flip saddle" if big < 0 else "saddle"


def scale_of(m: np.ndarray) -> float:
    """max(1, ||M||_inf): the residual of P^n(y) - y cannot go below the rounding error of
    y amplified by M, so tolerances are relative to it for strongly unstable orbits."""
    return max(1.0, float(np.abs(np.asarray(m, float)).sum(axis=1).max()))


def minimal_period(points: np.ndarray, rtol: float = PERIOD_RTOL) -> int:
    """Smallest d dividing n with P^d(y) = y, from the closed orbit y, P(y), ..., P^n(y)."""
    pts = np.asarray(points, float)
    n = len(pts) - 1
    size = max(1.0, float(np.abs(pts).max()))
    for d in range(1, n):
        if n % d == 0 and np.abs(pts[d] - pts[0]).max() <= rtol * size:
            return d
    return n


def newton(pmap: PoincareMap, y0: State, tol: float = DEFAULT_TOL,
           max_iter: int = DEFAULT_MAX_ITER, max_step: float = DEFAULT_MAX_STEP, /,
           **changes: Any) -> tuple[np.ndarray, np.ndarray, float, int]:
    """Damped Newton on F(y) = P^n(y) − y with the FMU's monodromy matrix.

    Each step is −(M − I)^{-1} F, shortened to ``max_step`` (max norm) and halved until the
    residual decreases (a backtracking line search: the map is piecewise smooth, with kinks
    where the orbit's contact sequence changes). Converged when max |F| <= tol·max(1, ||M||)
    (absolute for attracting orbits; for a strongly unstable one the rounding error of y,
    amplified by M, sets the floor). Returns (y, M, residual, iterations) or
    raises :class:`ShootingError`."""
    y = np.asarray(y0, float)[:2].copy()
    try:
        f, m = pmap.residual(y, **changes)
    except FMUError as e:
        raise ShootingError(f"the FMU refused the starting guess {y.tolist()}: {e}") from None
    r = float(np.abs(f).max())
    for it in range(max_iter + 1):
        if r <= tol * scale_of(m):
            return y, m, r, it
        if it == max_iter:
            break
        jac = m - np.eye(2)
        try:
            dy = np.linalg.solve(jac, -f)
        except np.linalg.LinAlgError:
            dy = np.linalg.lstsq(jac, -f, rcond=None)[0]
        big = float(np.abs(dy).max())
        if not math.isfinite(big) or big == 0.0:
            break
        if big > max_step:
            dy *= max_step / big
        lam = 1.0
        accepted = False
        while lam >= 1.0 / 1024:
            y_try = y + lam * dy
            try:
                f_try, m_try = pmap.residual(y_try, **changes)
                r_try = float(np.abs(f_try).max())
            except FMUError:
                r_try = math.inf
            if r_try < (1.0 - 1e-4 * lam) * r:
                y, f, m, r = y_try, f_try, m_try, r_try
                accepted = True
                break
            lam *= 0.5
        if not accepted:
            break
    raise ShootingError(f"Newton on P^{pmap.n}(y) = y did not converge from "
                        f"{np.asarray(y0, float)[:2].tolist()} (residual {r:.2e} after "
                        f"{it} iterations, tolerance {tol:g})")


def shoot(fmu: FMU, params: Mapping[str, Any], guess: State, n: int, tol: float = DEFAULT_TOL,
          max_iter: int = DEFAULT_MAX_ITER, max_step: float = DEFAULT_MAX_STEP,
          pmap: PoincareMap | None = None) -> Orbit:
    """A period-n orbit of the FMU near ``guess`` = (x, v) at t = 0, stable or not.

    ``fmu`` is the FMU's path (or bytes); ``params`` the model parameters. Returns an
    :class:`Orbit` (its point, n, the multipliers, the residual, the iterations, the orbit's
    Poincaré points and its minimal period, which may divide n), or raises
    :class:`ShootingError`."""
    pmap = pmap if pmap is not None else PoincareMap(fmu, params, n)
    if pmap.n != int(n):
        pmap = pmap.with_period(n)
    before = pmap.evaluations
    y, m, r, it = newton(pmap, guess, tol, max_iter, max_step)
    pts = pmap.points(y)
    d = minimal_period(pts)
    return Orbit(y=y, n=int(n), params=dict(pmap.params), monodromy=m,
                 multipliers=sorted_multipliers(m), residual=r, iterations=it,
                 minimal_period=d, points=pts[:d], evaluations=pmap.evaluations - before)
