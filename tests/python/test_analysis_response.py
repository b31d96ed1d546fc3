"""Frequency response (omega continuation) against independent computations: the closed-form
steady state of the linear limit, and scipy's DOP853 with contact events (reference.py) on two
coexisting branches of the backlash model."""
import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))

import reference as ref  # noqa: E402
from gearpair.driver import HEAVY  # noqa: E402
from gearpair.response import (  # noqa: E402
    DOUBLE,
    NO_CONTACT,
    NO_IMPACT,
    SINGLE,
    frequency_response,
    hysteresis,
    impact_type,
)


def test_impact_type_of_contact_sequences():
    assert impact_type([1, 1, 1]) == NO_IMPACT
    assert impact_type([-1, -1]) == NO_IMPACT
    assert impact_type([1, 0, 1, 0]) == SINGLE
    assert impact_type([0, -1, 0]) == SINGLE
    assert impact_type([1, 0, -1, 0]) == DOUBLE
    assert impact_type([0, 0]) == NO_CONTACT


LINEAR = {"xi": 0.1, "eps": 0.0, "b": 0.0, "Fm": 0.1, "Fh": 0.3, "phi": 0.0}
OMEGAS = [0.5, 0.9, 1.0, 1.1, 2.0]


@pytest.fixture(scope="module")
def linear(fmu_path):
    return frequency_response(str(fmu_path), LINEAR, OMEGAS, transient=150, transient_cont=100,
                              keep=16, samples_per_period=200, workers=2, progress=False)


def test_linear_limit_equals_the_closed_form_steady_state(linear):
    """b = 0, eps = 0: x'' + 2 xi x' + x = Fm + Fh w^2 sin(w t); steady state
    x = Fm + Im(X e^{iwt}), |X| = Fh w^2 / |1 - w^2 + 2 i xi w|."""
    recs = linear["records"]
    assert len(recs) == 2 * len(OMEGAS)
    xi, Fm, Fh = LINEAR["xi"], LINEAR["Fm"], LINEAR["Fh"]
    sample_err = 1 - math.cos(math.pi / 200)         # peaks sampled at T/200
    for r in recs:
        w = r["omega"]
        X = Fh * w * w / abs(complex(1 - w * w, 2 * xi * w))
        assert r["x_mean"] == pytest.approx(Fm, abs=1e-7)
        assert r["x_rms_ac"] == pytest.approx(X / math.sqrt(2), rel=1e-6)
        assert r["x_rms"] == pytest.approx(math.sqrt(Fm ** 2 + X ** 2 / 2), rel=1e-6)
        assert 2 * X * (1 - sample_err) - 1e-7 <= r["x_pp"] <= 2 * X + 1e-7
        # mesh force x + 2 xi v = Fm + Im((1 + 2 i xi w) X e^{iwt}); its mean is the static load
        F = X * abs(complex(1, 2 * xi * w))
        assert r["force_mean"] == pytest.approx(Fm, abs=1e-7)
        assert Fm + F * (1 - sample_err) - 1e-7 <= r["force_max"] <= Fm + F + 1e-7
        assert r["dynamic_factor"] == pytest.approx(r["force_max"] / Fm)
        # with b = 0 the flank changes whenever x changes sign: double-sided iff |X| > Fm
        assert r["impact"] == (DOUBLE if X > Fm else NO_IMPACT)
        assert r["class"] == "P1"
    assert hysteresis(recs) == []                      # a linear system has one steady state


def test_continuation_carries_the_state_at_phase_zero(linear):
    for mode in ("up", "down"):
        br = [r for r in linear["records"] if r["mode"] == mode]
        assert [r["omega"] for r in br] == sorted(OMEGAS, reverse=(mode == "down"))
        for prev, nxt in zip(br, br[1:]):
            # each omega starts at t = 0 from the previous omega's state at t = K T_prev
            assert nxt["start_time"] == 0.0
            assert nxt["initial_condition"] == prev["end_state"]
            K = prev["transient"] + prev["keep"]
            assert prev["end_time"] == pytest.approx(K * 2 * math.pi / prev["omega"], rel=1e-12)
        assert br[0]["initial_condition"] == [0.0, 0.0]


@pytest.fixture(scope="module")
def heavy(fmu_path):
    """Heavy load, xi = 0.032, omega 0.8 -> 0.5: a softening backlash jump; the branches differ
    at 0.6 and 0.7."""
    return frequency_response(str(fmu_path), dict(HEAVY, xi=0.032), [0.5, 0.6, 0.7, 0.8],
                              transient=1500, transient_cont=200, keep=64, samples_per_period=100,
                              workers=2, progress=False)


def test_hysteresis_branches_agree_with_the_reference_integrator(heavy):
    """At omega = 0.6 the up branch (from below) and the down branch (from above) end on two
    different period-1 motions. DOP853 with contact events, started from each branch's carried
    initial condition at t = 0, ends on the same two motions, with the same impact types."""
    at = {r["mode"]: r for r in heavy["records"] if abs(r["omega"] - 0.6) < 1e-12}
    up, down = at["up"], at["down"]
    assert 0.6 in [h["omega"] for h in hysteresis(heavy["records"])]
    assert up["class"] == down["class"] == "P1"
    assert up["impact"] == NO_IMPACT and down["impact"] == SINGLE
    assert down["x_pp"] > 5 * up["x_pp"]
    p = ref.Params(xi=0.032, Fh=0.1, Fm=0.1, eps=0.1, b=0.5, omega=0.6)
    T = p.period
    for r in (up, down):
        n = r["transient"] + r["keep"]
        pts = ref.poincare(p, *r["initial_condition"], n, rtol=1e-10, atol=1e-12)
        assert np.abs(pts[-1] - r["end_state"]).max() < 1e-5
        # one steady period sampled densely by the reference: the same extent and flanks
        ts = n * T + np.linspace(0, T, 401)
        dense = ref.sample(p, *pts[-1], ts, rtol=1e-10, atol=1e-12)
        x = dense[:, 0]
        assert np.ptp(x) == pytest.approx(r["x_pp"], rel=2e-3)
        regions = [ref.region_of(a, b, p.b) for a, b in dense]
        assert impact_type(regions) == r["impact"]
    assert abs(up["end_state"][0] - down["end_state"][0]) > 0.1
