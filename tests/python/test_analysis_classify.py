"""Classification on synthetic sequences with known answers (no FMU needed)."""
import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))

from gearpair import classify as C  # noqa: E402


def logistic(r, n, x0=0.3123, burn=1000):
    x = x0
    for _ in range(burn):
        x = r * x * (1 - x)
    out = np.empty(n)
    lam = 0.0
    for i in range(n):
        lam += math.log(abs(r * (1 - 2 * x)))
        x = r * x * (1 - x)
        out[i] = x
    return out, lam / n


def test_period_three_cycle():
    base = np.array([[0.1, -0.3], [0.7, 0.2], [-0.4, 0.5]])
    pts = np.tile(base, (100, 1)) + 1e-9 * np.random.default_rng(0).standard_normal((300, 2))
    c = C.classify(pts, -0.02)
    assert c.cls == "P3" and c.period == 3
    assert c.clusters == 3


def test_period_one_point_uses_absolute_floor():
    pts = np.tile([[0.52, -0.26]], (256, 1)) + 1e-10 * np.arange(256)[:, None] / 256
    c = C.classify(pts, -0.01)
    assert c.cls == "P1" and c.clusters == 1


def test_long_period_up_to_64():
    theta = 2 * np.pi * np.arange(256) * 5 / 64     # rational rotation 5/64: period 64
    pts = np.c_[np.cos(theta), np.sin(theta)]
    assert C.classify(pts, -0.01).cls == "P64"
    theta = 2 * np.pi * np.arange(256) * 1 / 65     # period 65: beyond the limit
    pts = np.c_[np.cos(theta), np.sin(theta)]
    assert C.classify(pts, -0.01).cls == "unresolved"


def test_quasi_periodic_rotation():
    rho = (math.sqrt(5) - 1) / 2                    # golden-mean rotation never repeats
    theta = 2 * np.pi * rho * np.arange(512)
    pts = np.c_[0.5 + 0.2 * np.cos(theta), 0.1 * np.sin(theta)]
    c = C.classify(pts, 1e-4, 3e-4)
    assert c.cls == "quasi-periodic" and c.period is None
    assert c.clusters == 1 and c.curves == 1        # one closed curve
    assert c.rotation_number == pytest.approx(rho, abs=1e-3)


def test_two_fold_quasi_periodic_has_two_curves():
    rho = math.sqrt(2) - 1
    k = np.arange(512)
    theta = 2 * np.pi * rho * k
    side = np.where(k % 2 == 0, 1.0, -1.0)
    pts = np.c_[side * 0.6 + 0.1 * np.cos(theta), side * 0.3 + 0.1 * np.sin(theta)]
    c = C.classify(pts, 0.0, 5e-4)
    assert c.cls == "quasi-periodic" and c.clusters == 2 and c.curves == 2


def test_logistic_map_r4_is_chaos_with_exponent_ln2():
    x, lam = logistic(4.0, 20000)
    assert abs(lam - math.log(2)) < 0.02
    pts = np.c_[x[:-1], x[1:]]                      # delay embedding as a 2-D section
    c = C.classify(pts[:2000], lam)
    assert c.cls == "chaos"
    assert c.period is None


def test_logistic_map_r32_is_period_two():
    x, lam = logistic(3.2, 300)
    assert lam < 0
    c = C.classify(np.c_[x[:-1], x[1:]], lam)
    assert c.cls == "P2"


def test_noise_is_not_periodic_and_needs_a_positive_exponent():
    pts = np.random.default_rng(1).standard_normal((256, 2))
    assert C.classify(pts, 0.1).cls == "chaos"
    # exponent ~0 is not chaos, and a cloud is no closed invariant curve: not quasi-periodic
    c = C.classify(pts, 0.0, 1e-3)
    assert c.cls == "unresolved" and c.curves is None and c.notes
    assert C.classify(pts, -0.05).cls == "unresolved"           # never forced into a class


def test_exponent_within_its_error_is_zero():
    rho = (math.sqrt(5) - 1) / 2
    theta = 2 * np.pi * rho * np.arange(256)
    pts = np.c_[np.cos(theta), np.sin(theta)]
    # a positive estimate inside 3 standard errors is not "clearly positive"
    assert C.classify(pts, 0.01, 0.005).cls == "quasi-periodic"
    assert C.classify(pts, 0.02, 0.005).cls == "chaos"


def test_period_wins_over_a_positive_finite_time_exponent_but_is_flagged():
    pts = np.tile([[0.1, 0.2], [0.3, 0.4]], (128, 1))
    c = C.classify(pts, 0.05)
    assert c.cls == "P2" and c.notes


def test_stderr_of_blocks():
    assert C.lyapunov_stderr([1.0, 1.0, 1.0]) == 0.0
    assert C.lyapunov_stderr([0.0, 2.0]) == pytest.approx(1.0)


def test_non_finite_is_diverged():
    assert C.classify(np.array([[np.nan, 0.0]] * 10), 0.0).cls == "diverged"


def test_class_order():
    names = ["chaos", "P10", "quasi-periodic", "P2", "unresolved", "P1"]
    assert sorted(names, key=C.class_order) == ["P1", "P2", "P10", "quasi-periodic", "chaos",
                                                  "unresolved"]


# ------------------------------------------------------------------------------------------
# quasi-periodicity needs positive evidence: closed invariant curves
def circle_map_orbit(rho, a, n, t0=0.3):
    """theta_{k+1} = theta_k + 2 pi rho + a sin(theta_k): a circle diffeomorphism for a < 1,
    non-uniform speed along the curve."""
    t = np.empty(n)
    t[0] = t0
    for k in range(n - 1):
        t[k + 1] = t[k] + 2 * np.pi * rho + a * np.sin(t[k])
    return t


def test_distorted_invariant_curve_with_irrational_rotation_is_quasi_periodic():
    th = circle_map_orbit((math.sqrt(5) - 1) / 2, 0.5, 256)
    # a bean-like curve in (x, v) with very different scales on the two axes
    pts = np.c_[2 + np.cos(th) + 0.3 * np.cos(2 * th), 0.01 * np.sin(th)]
    c = C.classify(pts, 0.0, 1e-3)
    assert c.cls == "quasi-periodic" and c.curves == 1
    ev = C.closed_curve(pts)
    assert ev.closed and ev.order_kept == 1.0 and ev.length_ratio < 1.1


def test_period_five_orbit_on_a_circle_is_periodic_not_quasi_periodic():
    th = 2 * np.pi * np.arange(256) * 2 / 5
    c = C.classify(np.c_[np.cos(th), np.sin(th)], 0.0, 1e-3)
    assert c.cls == "P5" and c.curves is None


def test_random_cloud_is_not_a_closed_curve():
    pts = np.random.default_rng(7).uniform(-1, 1, (256, 2))
    ev = C.closed_curve(pts)
    assert not ev.closed and ev.length_ratio > 3 and ev.order_kept < 0.2
    assert C.invariant_curves(pts) is None


def test_thick_annulus_is_not_a_curve_but_a_thin_one_is():
    rho = (math.sqrt(5) - 1) / 2
    th = 2 * np.pi * rho * np.arange(256)
    rng = np.random.default_rng(3)
    for noise, closed in ((0.05, False), (0.002, True)):
        r = 1 + noise * rng.standard_normal(256)
        assert C.closed_curve(np.c_[r * np.cos(th), r * np.sin(th)]).closed is closed


def test_henon_attractor_with_zero_exponent_is_not_quasi_periodic():
    x, y, pts = 0.1, 0.1, []
    for i in range(1256):
        x, y = 1 - 1.4 * x * x + y, 0.3 * x
        if i >= 1000:
            pts.append((x, y))
    c = C.classify(np.array(pts), 0.0, 1e-3)          # geometry alone must refuse it
    assert c.cls == "unresolved" and c.curves is None


def test_open_arc_is_not_closed():
    a = np.random.default_rng(5).uniform(0, np.pi, 256)
    ev = C.closed_curve(np.c_[np.cos(a), np.sin(a)])
    assert not ev.closed and ev.max_gap > 0.2


def test_scrambled_order_on_a_circle_is_not_an_invariant_curve():
    """Points on a circle visited in random order: geometry passes, the return map does not keep
    the cyclic order (no rotation number), so no invariant-curve claim."""
    th = np.random.default_rng(11).uniform(0, 2 * np.pi, 256)
    ev = C.closed_curve(np.c_[np.cos(th), np.sin(th)])
    assert ev.length_ratio < 1.1 and ev.order_kept < 0.1 and not ev.closed


def test_four_curves_visited_in_turn():
    rho = math.sqrt(3) - 1.5
    k = np.arange(512)
    th = 2 * np.pi * rho * k
    centres = np.array([[1, 0], [0, 1], [-1, 0], [0, -1]], float)[k % 4]
    pts = centres + 0.15 * np.c_[np.cos(th), np.sin(th)]
    c = C.classify(pts, 0.0, 1e-3)
    assert c.cls == "quasi-periodic" and c.curves == 4


def _residuals_one_by_one(points, max_period=C.MAX_PERIOD, min_returns=C.MIN_RETURNS):
    """return_residuals as it was written first: one period at a time (the definition)."""
    p = np.asarray(points, dtype=float)
    r = np.full(max_period, np.inf)
    for n in range(1, max_period + 1):
        if len(p) - n < min_returns:
            break
        r[n - 1] = np.abs(p[n:] - p[:-n]).max()
    return r


def test_return_residuals_equal_the_definition_bit_for_bit():
    """All periods at once (records up to _RESIDUAL_WINDOW points) or one by one (longer ones,
    and any record holding NaN or an infinity): the same residuals to the last bit, inf where
    a period has too few returns, NaN where the record holds one."""
    rng = np.random.default_rng(7)
    cycle = np.tile([[0.1, -0.3], [0.7, 0.2], [-0.4, 0.5]], (100, 1))
    records = [rng.standard_normal((k, 2)) for k in
               (0, 1, 4, 5, 6, 30, 67, 68, 69, 128, 256, C._RESIDUAL_WINDOW,
                C._RESIDUAL_WINDOW + 1, 1000)]
    records += [cycle, cycle + 1e-12 * rng.standard_normal(cycle.shape), np.zeros((90, 2)),
                -np.zeros((90, 2)), 1e300 * rng.standard_normal((80, 2))]
    with_nan = rng.standard_normal((100, 2))
    with_nan[40, 1] = np.nan
    with_inf = rng.standard_normal((100, 2))
    with_inf[3, 0] = np.inf
    records += [with_nan, with_inf]
    for p in records:
        for max_period, min_returns in ((C.MAX_PERIOD, C.MIN_RETURNS), (8, 4), (64, 100)):
            got = C.return_residuals(p, max_period, min_returns)
            want = _residuals_one_by_one(p, max_period, min_returns)
            assert got.tobytes() == want.tobytes(), (p.shape, max_period, min_returns)
    assert np.isnan(C.return_residuals(with_nan)[0])
    assert C.return_residuals(cycle)[2] == 0.0 and C.return_residuals(cycle)[0] > 0.1
    assert np.isinf(C.return_residuals(rng.standard_normal((10, 2)))[6:]).all()
