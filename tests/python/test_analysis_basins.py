"""Basins of attraction against an independent integrator: grid points integrated with scipy's
DOP853 and contact events (reference.py) reach the attractor the FMU's grid assigned them; the
attractors are attracting periodic orbits of the reference's Poincaré map (Newton, Floquet
multipliers inside the unit circle)."""
import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))

import reference as ref  # noqa: E402
from gearpair.basins import (  # noqa: E402
    attractor_distance,
    basins,
    grid,
    group_attractors,
    same_cloud,
    same_orbit,
)
from gearpair.driver import HEAVY  # noqa: E402

P = ref.Params(xi=0.032, Fh=0.1, Fm=0.1, eps=0.1, b=0.5, omega=1.0)


@pytest.fixture(scope="module")
def heavy032(fmu_path):
    """Heavy load, xi = 0.032 (the paper's "3-fold" point): a 6 x 6 grid over [-2, 2]^2."""
    return basins(str(fmu_path), dict(HEAVY, xi=0.032), nx=6, max_periods=3000, workers=2,
                  progress=False)


def test_grid_finds_coexisting_period_one_and_period_three(heavy032):
    atts = heavy032["attractors"]
    classes = [a["class"] for a in atts]
    assert "P1" in classes and "P3" in classes
    assert sum(a["count"] for a in atts) == 36 == len(heavy032["records"])
    assert heavy032["meta"]["converged"] == 36
    g = grid(heavy032)
    assert g.shape == (6, 6) and g.min() >= 0
    assert abs(sum(a["share"] for a in atts) - 1) < 1e-12


def test_attractors_are_attracting_orbits_of_the_reference_map(heavy032):
    for a in heavy032["attractors"]:
        n = a["period"]
        orbit = ref.find_periodic_orbit(P, a["points"][0], n, rtol=1e-11, atol=1e-12)
        assert np.abs(np.abs(orbit.multipliers)).max() < 1.0
        pts = [orbit.y]
        for _ in range(n - 1):
            pts.append(ref.poincare(P, *pts[-1], 1, rtol=1e-11, atol=1e-12)[-1])
        # the FMU's points are the reference orbit's points up to the RK4 error (h = T/200)
        assert attractor_distance(a["points"], pts) < 1e-5
        assert attractor_distance(pts, a["points"]) < 1e-5
        lam = orbit.largest_lyapunov(P.period)
        assert lam == pytest.approx(a["lyapunov"], abs=2e-3)


def test_grid_points_reach_the_same_attractor_with_dop853(heavy032):
    """For each attractor, its fastest-settling grid point (the least sensitive one: a short
    transient cannot amplify the two integrators' differences) integrated with DOP853 from t = 0
    for its settle time + 150 periods ends nearest the attractor the grid assigned, well apart
    from every other attractor."""
    atts = heavy032["attractors"]
    recs = heavy032["records"]
    apart = min(attractor_distance(a["points"], b["points"])
                for a in atts for b in atts if a is not b)
    checked = 0
    for a in atts:
        mine = sorted((r for r in recs if r["attractor"] == a["id"]), key=lambda r: r["settle"])
        for r in mine[:1 if a["id"] == len(atts) - 1 else 2]:
            n = r["settle"] + 150
            tail = ref.poincare(P, r["x0"], r["v0"], n, rtol=1e-10, atol=1e-12)[-a["period"]:]
            d = [attractor_distance(tail, b["points"]) for b in atts]
            assert int(np.argmin(d)) == a["id"], (r["x0"], r["v0"], d)
            assert d[a["id"]] < 0.1 * apart
            checked += 1
    assert checked >= 3


def test_same_orbit_at_another_phase_matches():
    orbit = [[0.1, 0.2], [0.5, -0.1], [0.3, 0.4]]
    assert same_orbit(orbit, orbit[1:] + orbit[:1], 1e-9)
    assert not same_orbit(orbit, [[0.1, 0.2], [0.5, -0.1], [0.3, 0.41]], 1e-3)
    recs = [{"class": "P3", "period": 3, "points": orbit, "converged": True, "lyapunov": -0.01},
            {"class": "P3", "period": 3, "points": orbit[2:] + orbit[:2], "converged": True,
             "lyapunov": -0.01},
            {"class": "P1", "period": 1, "points": [[0.5, -0.25]], "converged": True,
             "lyapunov": -0.03}]
    atts = group_attractors(recs, 1e-6)
    assert [a["class"] for a in atts] == ["P3", "P1"] and [a["count"] for a in atts] == [2, 1]
    assert [r["attractor"] for r in recs] == [0, 0, 1]


def test_point_clouds_match_by_cover():
    rng = np.random.default_rng(0)
    th = rng.uniform(0, 2 * math.pi, 400)
    a = np.c_[np.cos(th[:200]), np.sin(th[:200])]
    b = np.c_[np.cos(th[200:]), np.sin(th[200:])]
    assert same_cloud(a, b)                       # two samples of the same closed curve
    assert not same_cloud(a, b + [3.0, 0.0])      # the same shape elsewhere
