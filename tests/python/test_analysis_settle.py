"""Stop-when-settled and the Floquet exponent of periodic points (issue 12).

A periodic point's transient ends once its Poincaré points repeat to 1e-6 of the attractor size
(``sweep.has_settled``); the claim is that more transient periods would not change the result.
Checked here on a subset of both paper sweeps against the full transient: the same class at
every point, the same Floquet exponent (to 1e-6) at every periodic point, and the same record bit
for bit where the rule never fires (chaos). The Floquet exponent itself is checked against the
monodromy matrix of the independent DOP853 reference (``reference.py``) on a refined orbit.
The full-scale comparison (every xi, and the evidence studies) is the benchmark
``scripts/bench/settle_check.py``.
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))

import reference as ref  # noqa: E402
from conftest import ROOT  # noqa: E402
from gearpair.driver import HEAVY, LIGHT  # noqa: E402
from gearpair.sweep import SETTLE_RTOL, has_settled, run_point  # noqa: E402

#: the ensemble FMU with one lane: 256 periods per fmi3DoStep, the Poincaré points and Lyapunov
#: sums read from its arrays
ENSEMBLE = str(ROOT / "target" / "fmu" / "fmi3" / "GearPairEnsemble.fmu")
FMU3 = str(ROOT / "target" / "fmu" / "fmi3" / "GearPair.fmu")
FMU2 = str(ROOT / "target" / "fmu" / "GearPair.fmu")
#: every 16th xi of the paper sweeps' 401
SUBSET = [float(x) for x in np.linspace(0.01, 0.2, 401)[::16]]


@pytest.fixture(scope="module", params=["light", "heavy"])
def pairs(request) -> list[tuple[dict, dict]]:
    """(settled, full-transient) records of the subset for one load."""
    load = LIGHT if request.param == "light" else HEAVY
    return [(run_point(ENSEMBLE, load, "xi", xi),
             run_point(ENSEMBLE, load, "xi", xi, settle=False)) for xi in SUBSET]


def test_the_classes_are_those_of_the_full_transient(pairs) -> None:
    for fast, full in pairs:
        assert fast["class"] == full["class"], (fast["value"], fast["transient"])
        assert fast["transient_max"] == full["transient"] == 2000


def test_periodic_points_stop_early_with_the_same_floquet_exponent(pairs) -> None:
    periodic = [(a, b) for a, b in pairs if a["period"]]
    assert periodic, "the subset has periodic points"
    assert any(a["transient"] < 2000 for a, _ in periodic), "some stop early"
    for fast, full in periodic:
        assert fast["lyapunov_method"] == full["lyapunov_method"] == "floquet"
        assert abs(fast["lyapunov"] - full["lyapunov"]) < 1e-6, fast["value"]
        assert fast["lyapunov"] < 0


def test_points_that_never_settle_are_the_full_run_bit_for_bit(pairs) -> None:
    never = [(a, b) for a, b in pairs if a["transient"] == 2000]
    for fast, full in never:
        assert fast["poincare"] == full["poincare"]
        assert fast["lyapunov"] == full["lyapunov"]
    chaos = [a for a, _ in pairs if a["class"] == "chaos"]
    assert all(a["transient"] == 2000 for a in chaos)


@pytest.mark.parametrize("load, xi, n", [("light", 0.16, 2), ("heavy", 0.1, 1)])
def test_the_floquet_exponent_is_that_of_the_reference_monodromy_matrix(load: str, xi: float,
                                                                         n: int) -> None:
    """The FMU's exponent of a period-n point is log(max |mu|) / (n T) of the reference's
    monodromy matrix on the orbit refined by Newton's method, to 1e-6 (RK4 at 200 sub-steps
    per period), through the ensemble's, the FMI 3.0 and the FMI 2.0 GearPair's drivers."""
    params = LIGHT if load == "light" else HEAVY
    for fmu in (ENSEMBLE, FMU3, FMU2):
        rec = run_point(fmu, params, "xi", xi)
        assert rec["period"] == n
        p = ref.Params(xi=xi, Fh=params["Fh"])
        orbit = ref.find_periodic_orbit(p, rec["poincare"][-1], n)
        expected = orbit.largest_lyapunov(p.period)
        assert abs(rec["lyapunov"] - expected) < 1e-6, (fmu, rec["lyapunov"], expected)
        moduli = np.sort(np.log(np.abs(orbit.multipliers)))[::-1]
        assert np.allclose(rec["floquet_log_moduli"], moduli, atol=1e-5)


def test_has_settled_needs_a_repeating_orbit_and_a_negative_exponent() -> None:
    rng = np.random.default_rng(7)
    orbit = rng.random((3, 2))
    period3 = np.tile(orbit, (43, 1))[:128]
    assert has_settled(period3, -0.01)
    assert not has_settled(period3, 0.01), "a positive exponent"
    assert not has_settled(period3 + rng.normal(0, 10 * SETTLE_RTOL, period3.shape), -0.01)
    assert not has_settled(rng.random((128, 2)), -0.01), "a cloud"
    assert not has_settled(period3[:60], -0.01), "too short a window"
    period64 = np.tile(rng.random((64, 2)), (2, 1))
    assert has_settled(period64, -0.01)
    assert math.isfinite(SETTLE_RTOL)


@pytest.mark.parametrize("params", [LIGHT, HEAVY], ids=["light", "heavy"])
def test_a_batched_sweep_equals_one_period_per_call(params: dict) -> None:
    """The subset through the ensemble with one lane, which takes 256 periods per fmi3DoStep
    and reads their Poincare points and Lyapunov sums from the arrays, against the FMI 2.0
    driver's one fmi2DoStep per period, with and without stopping when settled: the same class,
    period, transient and Poincare points bit for bit, and the same Lyapunov values to 1e-12
    relative (the ensemble gives the log-growth sums, the FMI 2.0 driver multiplies the
    lyapunov output back by the elapsed time: the last bits differ). The plain FMI 3.0 GearPair,
    one fmi3DoStep per period and its scalars read after each, is the FMI 2.0 run bit for
    bit."""
    classes = set()
    for xi in SUBSET:
        for settle in (False, True):
            batched = run_point(ENSEMBLE, params, "xi", xi, settle=settle)
            per_period = run_point(FMU2, params, "xi", xi, settle=settle)
            if not settle:
                assert run_point(FMU3, params, "xi", xi, settle=settle) == per_period
            for key in ("class", "period", "transient", "poincare"):
                assert batched[key] == per_period[key], (xi, settle, key)
            for key in ("lyapunov", "lyapunov_stderr"):
                assert batched[key] == pytest.approx(per_period[key], rel=1e-12, abs=1e-15), \
                    (xi, settle, key)
            # rounded to 6 decimals: a last-bit difference may move one by a unit there
            assert np.allclose(batched["early_lyapunov"], per_period["early_lyapunov"],
                               rtol=0, atol=1.01e-6), (xi, settle)
        classes.add(batched["class"])
    assert len(classes) >= 2, classes  # the subset crosses at least one bifurcation
