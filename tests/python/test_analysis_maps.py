"""Two-parameter maps against the independent integrator (reference.py): periodic cells are
attracting periodic orbits of the DOP853 Poincaré map with the map's exponent equal to
log|mu|max / (nT); a chaotic cell has a positive finite-time exponent with DOP853 too."""
import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))

import reference as ref  # noqa: E402
from gearpair.driver import LIGHT  # noqa: E402
from gearpair.maps import class_grid, shares, two_parameter_map  # noqa: E402

XI = [0.05, 0.16]
OMEGA = [0.5, 1.0, 1.5]


@pytest.fixture(scope="module")
def small_map(fmu_path):
    return two_parameter_map(str(fmu_path), LIGHT, "xi", XI, "omega", OMEGA, transient=1500,
                             keep=128, workers=2, progress=False)


def test_grid_order_and_axes(small_map):
    recs = small_map["records"]
    assert [(r["i"], r["j"]) for r in recs] == [(i, j) for j in range(3) for i in range(2)]
    assert [(r["x_value"], r["y_value"]) for r in recs] == [(x, y) for y in OMEGA for x in XI]
    cls, lam = class_grid(small_map)
    assert cls.shape == lam.shape == (3, 2)
    assert abs(sum(shares(small_map).values()) - 1) < 1e-12
    # the paper's two cases at omega = 1: chaos at xi = 0.05, period-2 at xi = 0.16
    assert cls[1, 0] == "chaos" and cls[1, 1] == "P2"


def test_periodic_cells_against_reference_floquet_exponents(small_map):
    checked = 0
    for r in small_map["records"]:
        if not r["period"]:
            continue
        n = r["period"]
        p = ref.Params(**{**{k: LIGHT[k] for k in ("Fh", "Fm", "eps", "b")},
                          "xi": r["x_value"], "omega": r["y_value"]})
        orbit = ref.find_periodic_orbit(p, r["last_point"], n, rtol=1e-11, atol=1e-12)
        mu = np.abs(orbit.multipliers)
        assert mu.max() < 1.0
        assert np.abs(orbit.y - r["last_point"]).max() < 1e-5
        # not a smaller period dividing n
        pts = ref.poincare(p, *orbit.y, n, rtol=1e-11, atol=1e-12)
        for d in range(1, n):
            if n % d == 0:
                assert np.abs(pts[d:] - pts[:-d]).max() > 1e-3
        assert r["lyapunov"] == pytest.approx(orbit.largest_lyapunov(p.period), abs=2e-3)
        checked += 1
    assert checked >= 3


def test_chaotic_cell_has_a_positive_reference_exponent(small_map):
    r = next(r for r in small_map["records"] if r["class"] == "chaos")
    assert r["lyapunov"] > 0.02
    p = ref.Params(xi=r["x_value"], omega=r["y_value"], Fh=LIGHT["Fh"])
    T = p.period
    z = np.array(r["last_point"], float)
    w = np.array([1.0, 0.0])
    s, k0 = 0.0, 1500 + 128
    for k in range(k0, k0 + 100):                   # Benettin over 100 periods with DOP853
        y = ref.integrate(p, np.r_[z, w, 0.0, 0.0], k * T, (k + 1) * T, tangent=True,
                          rtol=1e-10, atol=1e-12).y
        z, w = y[:2], y[2:4]
        s += math.log(np.linalg.norm(w))
        w = w / np.linalg.norm(w)
    assert s / (100 * T) > 0.02


def test_a_settled_transient_ends_early_and_keeps_every_class(small_map, fmu_path):
    """Stop when settled: the periodic cells end their transient early, the chaotic one runs it
    in full, and every cell's class and period are those of the full 1500-period transient."""
    full = two_parameter_map(str(fmu_path), LIGHT, "xi", XI, "omega", OMEGA, transient=1500,
                             keep=128, workers=1, progress=False, settle=False)
    assert small_map["meta"]["settle"] is True and full["meta"]["settle"] is False
    for got, ref_rec in zip(small_map["records"], full["records"]):
        assert (got["class"], got["period"]) == (ref_rec["class"], ref_rec["period"])
        assert ref_rec["transient"] == 1500
        if got["period"]:
            assert got["transient"] < 1500, got
            assert got["lyapunov"] < 0 and got["lyapunov"] == pytest.approx(
                ref_rec["lyapunov"], abs=2e-3)
        else:
            assert got["transient"] == 1500
            assert got["lyapunov"] == ref_rec["lyapunov"]
