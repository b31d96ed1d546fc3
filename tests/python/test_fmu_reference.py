"""Accuracy of the GearPair FMU against the independent reference integrator (issue 2).

Every expected value here comes from physics (closed forms, Liouville's formula, Floquet theory)
or from ``reference.py`` (scipy DOP853 at rtol = atol = 1e-12, restarted at each located crossing
of x = +-b). Nothing is copied from the FMU.

The first group of tests checks the reference itself, so that a failure of the FMU tests below
cannot be blamed on the yardstick.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest

import reference as ref
from conftest import BASE_PARAMS, run_periods

#: the issue's base case: eps = 0.1, b = 0.5, Fm = 0.1, omega = 1, phi = 0, start at (0, 0)
BASE = ref.Params(eps=0.1, b=0.5, Fm=0.1, omega=1.0, phi=0.0)
T = BASE.period


@cache
def reference_poincare(xi: float, Fh: float, n: int, rtol: float = ref.RTOL,
                       eps: float = 0.1, b: float = 0.5) -> np.ndarray:
    """Cached reference (x, v) at kT, k = 0..n, from (0, 0)."""
    p = BASE.with_(xi=xi, Fh=Fh, eps=eps, b=b)
    return ref.poincare(p, 0.0, 0.0, n, rtol=rtol, atol=rtol)


def max_error(fmu_xv: list[tuple[float, float]], ref_xv: np.ndarray) -> tuple[float, float]:
    """Largest |x - x_ref| and |v - v_ref| over the sample points."""
    a = np.asarray(fmu_xv)
    return (float(np.max(np.abs(a[:, 0] - ref_xv[:, 0]))),
            float(np.max(np.abs(a[:, 1] - ref_xv[:, 1]))))


# --------------------------------------------------------------------------------------------
# the reference checks itself
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("xi, Fh, n, bound", [
    (0.16, 0.3, 50, 1e-9),    # light load, periodic
    (0.032, 0.1, 50, 1e-8),   # heavy load, long transient
    (0.05, 0.3, 10, 1e-8),    # chaotic: only the first 10 periods are meaningful
])
def test_reference_halved_tolerance(xi: float, Fh: float, n: int, bound: float) -> None:
    """The reference at rtol = atol = 1e-12 agrees with itself at half that tolerance."""
    a = reference_poincare(xi, Fh, n)
    b = reference_poincare(xi, Fh, n, rtol=0.5e-12)
    assert np.max(np.abs(a - b)) < bound


def test_reference_linear_closed_form() -> None:
    """b = 0, eps = 0: the reference reproduces the damped, forced oscillator's exact solution."""
    p = ref.Params(xi=0.05, eps=0.0, b=0.0, Fm=0.1, Fh=0.3, omega=1.3, phi=0.4)
    n = 20
    num = ref.poincare(p, 0.2, -0.1, n)
    times = np.arange(n + 1) * p.period
    x, v = ref.linear_closed_form(p, 0.2, -0.1, times)
    assert np.max(np.abs(num[:, 0] - x)) < 1e-10
    assert np.max(np.abs(num[:, 1] - v)) < 1e-10


def test_reference_linear_closed_form_is_a_solution() -> None:
    """The closed form itself satisfies the ODE (finite differences) and its initial condition."""
    p = ref.Params(xi=0.07, eps=0.0, b=0.0, Fm=0.1, Fh=0.3, omega=0.8, phi=-0.3)
    x0, v0 = 0.3, 0.2
    t = np.linspace(0.5, 20.0, 40)
    d = 1e-4
    x, v = ref.linear_closed_form(p, x0, v0, t, t0=0.25)
    xp, _ = ref.linear_closed_form(p, x0, v0, t + d, t0=0.25)
    xm, _ = ref.linear_closed_form(p, x0, v0, t - d, t0=0.25)
    acc = (xp - 2 * x + xm) / d ** 2
    vel = (xp - xm) / (2 * d)
    rhs = p.Fm + p.Fh * p.omega ** 2 * np.sin(p.omega * t + p.phi) - 2 * p.xi * v - x
    assert np.max(np.abs(vel - v)) < 1e-7
    assert np.max(np.abs(acc - rhs)) < 1e-5
    xs, vs = ref.linear_closed_form(p, x0, v0, 0.25, t0=0.25)
    assert abs(float(xs) - x0) < 1e-15 and abs(float(vs) - v0) < 1e-15


@pytest.mark.parametrize("xi, Fh", [(0.1, 0.1), (0.15, 0.3), (0.05, 0.3)])
def test_reference_monodromy_liouville(xi: float, Fh: float) -> None:
    """det of the monodromy matrix is exp(-2 xi T) (the flow's divergence is -2 xi)."""
    p = BASE.with_(xi=xi, Fh=Fh)
    y = reference_poincare(xi, Fh, 20)[-1]
    _, phi_m = ref.monodromy(p, y, 1, t0=20 * T)
    assert np.linalg.det(phi_m) == pytest.approx(math.exp(-2 * xi * T), rel=1e-9)


def test_reference_monodromy_matches_finite_differences() -> None:
    """The variational equation agrees with finite differences of the Poincare map."""
    p = BASE.with_(xi=0.1, Fh=0.1)
    y = np.array([0.4, -0.2])
    _, phi_m = ref.monodromy(p, y, 1)
    d = 1e-6
    fd = np.empty((2, 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = d
        yp = ref.poincare(p, *(y + e), 1)[-1]
        ym = ref.poincare(p, *(y - e), 1)[-1]
        fd[:, j] = (yp - ym) / (2 * d)
    assert np.max(np.abs(fd - phi_m)) < 1e-6


def test_python_rk4_orders_document_the_expectation() -> None:
    """A 20-line Python RK4 shows the expected orders: plain about 2, split at crossings 4."""
    p = BASE.with_(xi=0.16, Fh=0.3)
    n = 3
    r = reference_poincare(0.16, 0.3, n)
    steps = [100, 200, 400]
    located = [np.max(np.abs(ref.rk4_poincare(p, 0, 0, n, s, locate=True) - r)) for s in steps]
    order = -np.polyfit(np.log(steps), np.log(located), 1)[0]
    assert 3.6 < order < 4.4


# --------------------------------------------------------------------------------------------
# the FMU against the reference
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("xi, Fh", [(0.16, 0.3), (0.032, 0.1)])
def test_fmu_periodic_cases_agree_with_reference(make_gearpair, xi: float, Fh: float) -> None:
    """stepsPerPeriod = 200 from (0, 0): x(kT), v(kT) within 1e-6 over 50 periods."""
    n = 50
    fmu = run_periods(make_gearpair, n, xi=xi, Fh=Fh)
    ex, ev = max_error(fmu, reference_poincare(xi, Fh, n))
    print(f"xi={xi} Fh={Fh}: max |x err| = {ex:.3e}, max |v err| = {ev:.3e} over {n} periods")
    assert ex < 1e-6 and ev < 1e-6


def test_fmu_chaotic_case_agrees_over_first_ten_periods(make_gearpair) -> None:
    """Fh = 0.3, xi = 0.05 (chaotic): within 1e-4 over the first 10 periods."""
    n = 10
    fmu = run_periods(make_gearpair, n, xi=0.05, Fh=0.3)
    ex, ev = max_error(fmu, reference_poincare(0.05, 0.3, n))
    print(f"chaotic: max |x err| = {ex:.3e}, max |v err| = {ev:.3e} over {n} periods")
    assert ex < 1e-4 and ev < 1e-4


def test_fmu_linear_limit_matches_closed_form(make_gearpair) -> None:
    """b = 0, eps = 0 is a linear oscillator: compare with its exact solution."""
    p = ref.Params(xi=0.05, eps=0.0, b=0.0, Fm=0.1, Fh=0.3, omega=1.3, phi=0.4)
    x0, v0, n = 0.2, -0.1, 20
    gp = make_gearpair()
    gp.initialize(xi=p.xi, eps=p.eps, b=p.b, Fm=p.Fm, Fh=p.Fh, omega=p.omega, phi=p.phi,
                  x=x0, v=v0)
    fmu = np.asarray(gp.step_periods(n))
    times = np.arange(n + 1) * p.period
    x, v = ref.linear_closed_form(p, x0, v0, times)
    err = max(np.max(np.abs(fmu[:, 0] - x)), np.max(np.abs(fmu[:, 1] - v)))
    print(f"linear limit: max error {err:.3e}")
    # smooth problem, RK4 with h = T/200: the error is O(h^4) ~ 1e-9
    assert err < 1e-7


def _fmu_errors(make_gearpair, steps: list[int], locate: bool, xi: float, Fh: float,
                n: int) -> list[float]:
    r = reference_poincare(xi, Fh, n)
    errs = []
    for s in steps:
        fmu = run_periods(make_gearpair, n, steps_per_period=s, xi=xi, Fh=Fh,
                          locateContacts=locate)
        errs.append(max(max_error(fmu, r)))
    return errs


@pytest.mark.parametrize("xi, Fh", [(0.16, 0.3), (0.1, 0.1)])
def test_fmu_contact_location_orders(make_gearpair, xi: float, Fh: float) -> None:
    """Measured orders in stepsPerPeriod: plain RK4 about 2, located about 4; located far better.

    The plain scheme's error per crossing depends on where the kink falls inside its sub-step,
    so its error curve is ragged; the order is a least-squares slope over ten step counts.
    """
    n = 10
    steps = [int(round(100 * 2 ** (k / 3))) for k in range(10)]  # 100 .. 800
    plain = _fmu_errors(make_gearpair, steps, False, xi, Fh, n)
    located = _fmu_errors(make_gearpair, steps, True, xi, Fh, n)
    p_order = -np.polyfit(np.log(steps), np.log(plain), 1)[0]
    l_order = -np.polyfit(np.log(steps), np.log(located), 1)[0]
    print(f"xi={xi} Fh={Fh} steps={steps}\n plain errors {[f'{e:.2e}' for e in plain]} "
          f"order {p_order:.2f}\n located errors {[f'{e:.2e}' for e in located]} "
          f"order {l_order:.2f}")
    assert 3.5 < l_order < 4.5
    assert 1.4 < p_order < 2.7
    i200 = steps.index(200)
    assert located[i200] < plain[i200] / 100


def test_fmu_lyapunov_heavy_load_complex_pair(make_gearpair) -> None:
    """Fh = 0.1, xi = 0.1: a period-1 orbit with a complex Floquet pair, so lambda = -xi."""
    xi, Fh = 0.1, 0.1
    p = BASE.with_(xi=xi, Fh=Fh)
    # physics side: the orbit exists and its multipliers are a complex pair of modulus e^{-xi T}
    y = reference_poincare(xi, Fh, 200)[-1]
    orbit = ref.find_periodic_orbit(p, y, 1, t0=200 * T)
    assert np.all(np.abs(orbit.multipliers.imag) > 1e-3), orbit.multipliers
    assert np.allclose(np.abs(orbit.multipliers), math.exp(-xi * T), rtol=1e-8)
    assert orbit.largest_lyapunov(T) == pytest.approx(-xi, abs=1e-9)
    # FMU side
    start = 200
    gp = make_gearpair()
    gp.initialize(xi=xi, Fh=Fh, lyapunovStart=start * T, **BASE_PARAMS)
    xv = gp.step_periods(start + 1000, per_call=100)
    lam = gp.get("lyapunov")
    print(f"heavy load xi=0.1: FMU lyapunov = {lam:.6f}, expected {-xi}")
    assert abs(lam - (-xi)) < 1e-3
    # and the FMU sits on the same orbit
    assert np.max(np.abs(np.asarray(xv[-1]) - orbit.y)) < 1e-6


def test_fmu_lyapunov_light_load_real_multipliers(make_gearpair) -> None:
    """Fh = 0.3, xi = 0.15: period-2 orbit with real multipliers;
    lambda = log max|mu| / 2T != -xi."""
    xi, Fh = 0.15, 0.3
    p = BASE.with_(xi=xi, Fh=Fh)
    y = reference_poincare(xi, Fh, 300)[-1]
    orbit = ref.find_periodic_orbit(p, y, 2, t0=300 * T)
    mu = orbit.multipliers
    assert np.all(np.abs(mu.imag) == 0.0), f"expected real multipliers, got {mu}"
    # period 2, not 1
    once = ref.poincare(p, *orbit.y, 1, t0=300 * T)[-1]
    assert np.max(np.abs(once - orbit.y)) > 1e-2
    expected = orbit.largest_lyapunov(T)
    assert abs(expected - (-xi)) > 0.05  # real multipliers: not the complex-pair value -xi
    start = 200
    gp = make_gearpair()
    gp.initialize(xi=xi, Fh=Fh, lyapunovStart=start * T, **BASE_PARAMS)
    gp.step_periods(start + 1000, per_call=100)
    lam = gp.get("lyapunov")
    print(f"light load xi=0.15: multipliers {mu}, reference lambda = {expected:.6f}, "
          f"FMU lyapunov = {lam:.6f}")
    assert abs(lam - expected) < 1e-3


def test_fmu_lyapunov_chaotic_is_positive(make_gearpair) -> None:
    """Fh = 0.3, xi = 0.05: the running exponent is clearly positive, as the reference's.

    The chaotic trajectories of FMU and reference separate after a few dozen periods, so only
    the sign and rough size are comparable; the reference value is a Benettin estimate over a
    window of the same length.
    """
    xi, Fh = 0.05, 0.3
    p = BASE.with_(xi=xi, Fh=Fh)
    start, n = 100, 300
    y = np.concatenate([reference_poincare(xi, Fh, start)[-1], [1.0, 0.0, 0.0, 1.0]])
    region = ref.region_of(y[0], y[1], p.b)
    log_growth = 0.0
    for k in range(start, start + n):
        seg = ref.integrate(p, y, k * T, (k + 1) * T, region, tangent=True)
        y, region = seg.y, seg.region
        norm = math.hypot(y[2], y[3])
        log_growth += math.log(norm)
        y[2:4] /= norm
        y[4:6] = 0.0  # only the leading direction is followed
    expected = log_growth / (n * T)
    gp = make_gearpair()
    gp.initialize(xi=xi, Fh=Fh, lyapunovStart=start * T, **BASE_PARAMS)
    gp.step_periods(start + n, per_call=100)
    lam = gp.get("lyapunov")
    print(f"chaotic xi=0.05: FMU lyapunov = {lam:.4f}, reference Benettin = {expected:.4f}")
    assert expected > 0.03
    assert lam > 0.03
    assert abs(lam - expected) < 0.04


@pytest.mark.parametrize("new_b", [0.2, 0.0, 0.9])
def test_fmu_tunable_b_changed_mid_run(make_gearpair, new_b: float) -> None:
    """b is tunable: changing it between steps moves the contact boundaries under the state
    (which may now be in contact, or separated); the result follows the reference restarted
    from the same state with the new b."""
    xi, Fh = 0.16, 0.3
    gp = make_gearpair()
    gp.initialize(xi=xi, Fh=Fh, **BASE_PARAMS)
    mid = gp.step_periods(10)[-1]
    gp.set(b=new_b)
    x = mid[0]
    assert gp.get("contact") == (1 if x > new_b else (-1 if x < -new_b else 0))
    after = np.asarray(gp.step_periods(10))
    r = ref.poincare(BASE.with_(xi=xi, Fh=Fh, b=new_b), *mid, 10, t0=10 * T)
    err = float(np.max(np.abs(after - r)))
    print(f"b 0.5 -> {new_b} at t = 10T: max error {err:.3e}")
    assert err < 1e-6


def test_fmu_input_Fext_piecewise_constant(make_gearpair) -> None:
    """An input Fext held constant over each communication step, as a master does."""
    xi, Fh = 0.16, 0.3
    gp = make_gearpair()
    gp.initialize(xi=xi, Fh=Fh, **BASE_PARAMS)
    y = np.zeros(2)
    region = None
    worst = 0.0
    for k in range(20):
        fext = 0.05 * math.sin(k)
        gp.set(Fext=fext)
        xv = gp.step_periods(1)[-1]
        seg = ref.integrate(BASE.with_(xi=xi, Fh=Fh, Fext=fext), y, k * T, (k + 1) * T, region)
        y, region = seg.y, seg.region
        worst = max(worst, abs(xv[0] - y[0]), abs(xv[1] - y[1]))
    print(f"piecewise-constant Fext: max error {worst:.3e}")
    assert worst < 1e-6


def test_fmu_lyapunov_start_moved_in_step_mode(make_gearpair) -> None:
    """lyapunovStart is tunable: moving it restarts the accumulation (0 until it has begun),
    and the restarted estimate converges to the same exponent -xi."""
    xi, Fh = 0.1, 0.1
    gp = make_gearpair()
    gp.initialize(xi=xi, Fh=Fh, **BASE_PARAMS)
    gp.step_periods(300, per_call=100)
    gp.set(lyapunovStart=300 * T)
    assert gp.get("lyapunov") == 0.0
    gp.step_periods(1000, per_call=100)
    assert abs(gp.get("lyapunov") + xi) < 1e-3
    late = make_gearpair()
    late.initialize(xi=xi, Fh=Fh, lyapunovStart=10 * T, **BASE_PARAMS)
    late.step_periods(5)
    assert late.get("lyapunov") == 0.0, "before lyapunovStart the estimate is 0"
