"""Periodic orbits (issue 13): shooting with the FMU's monodromy matrix and pseudo-arclength
continuation, checked against independent computations.

- The monodromy matrix (the FMU's state-transition matrix over n periods) against central
  differences of the FMU's own Poincaré map and against the DOP853 reference's variational
  equation (``reference.py``). Neither agrees to rounding: the STM is RK4 applied to the
  variational equation on each smooth piece, which is the exact derivative of the RK4 map
  there but leaves out the sensitivity of the located contact times, an O(h^4) term; and the
  reference is the exact flow, the FMU's map is RK4 with h = T/200. So both differences are
  bounded by the RK4 error (relative 5e-7 at h = T/200, measured 1e-7) and must shrink at least
  8× when h is halved (4th order: 16×), down to the comparison's own floor of 1e-9.
- The multipliers against the FMU's Lyapunov output on the orbit, and Driver.floquet.
- An unstable orbit: shooting finds it, the reference's own Newton confirms it, and a
  brute-force run started on it leaves it at the rate of its multiplier.
- Brute force on the branches: every periodic orbit of sweeps at other xi values and from other
  initial conditions than the seeds lies on a continued branch.
- Located period doublings and folds sit between the neighbouring values of the paper's
  401-point grid where continuation sweeps (brute force, state carried) change class, and
  every class change there has a located event between its values.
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
from gearpair.continuation import FOLD, PD, Seed, continue_orbits, orbit_distance, seeds_from_sweep  # noqa: E402
from gearpair.driver import HEAVY, LIGHT, open_driver  # noqa: E402
from gearpair.orbits import compare_with_sweep  # noqa: E402
from gearpair.response import frequency_response, jumps  # noqa: E402
from gearpair.shooting import PoincareMap, shoot  # noqa: E402
from gearpair.sweep import run_point, sweep  # noqa: E402

FMU3 = str(ROOT / "target" / "fmu" / "fmi3" / "GearPair.fmu")
ENSEMBLE = str(ROOT / "target" / "fmu" / "fmi3" / "GearPairEnsemble.fmu")
#: the xi values of the paper sweeps (REPRODUCTION.md)
GRID = np.linspace(0.01, 0.2, 401)
LOADS = {"light": LIGHT, "heavy": HEAVY}


def ref_params(load: str, xi: float) -> ref.Params:
    p = LOADS[load]
    return ref.Params(xi=xi, eps=p["eps"], b=p["b"], Fm=p["Fm"], Fh=p["Fh"], omega=p["omega"])


def fd_monodromy(pm: PoincareMap, y, h: float = 1e-6) -> np.ndarray:
    """Central differences of the FMU's n-fold Poincaré map (its rounding error ~1e-10)."""
    m = np.empty((2, 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        m[:, j] = (pm(y + e)[0] - pm(y - e)[0]) / (2 * h)
    return m


# orbits with the guesses of their (x, v) at t = 0: an attracting P2 near its period doubling,
# the unstable P1 (a flip saddle) between its points, and a P3 saddle (μ ≈ +2.3) of the
# heavy-load window between its folds
ORBITS = [("light", 0.11, 2, (0.5604, -0.1716)), ("light", 0.11, 1, (0.2464, -0.3906)),
          ("heavy", 0.032, 3, (0.4256, -0.0170))]


@pytest.mark.parametrize("load,xi,n,guess", ORBITS)
def test_monodromy_against_finite_differences_and_the_reference(fmu_path, load, xi, n, guess):
    err = {}
    for steps in (200, 400):
        params = dict(LOADS[load], xi=xi, stepsPerPeriod=steps)
        o = shoot(str(fmu_path), params, guess, n)
        assert o.residual <= 1e-11 * max(1.0, np.abs(o.monodromy).sum(axis=1).max())
        assert o.minimal_period == n
        m = o.monodromy
        scale = float(np.abs(m).max())
        fd = fd_monodromy(PoincareMap(str(fmu_path), params, n), o.y)
        y_ref, m_ref = ref.monodromy(ref_params(load, xi), o.y, n, rtol=1e-12, atol=1e-13)
        err[steps] = (np.abs(m - fd).max() / scale, np.abs(m - m_ref).max() / scale)
        # Liouville: det M = exp(-2 xi n T), the RK4 map to its integration error
        assert np.linalg.det(m) == pytest.approx(math.exp(-2 * xi * n * 2 * math.pi), rel=1e-6)
        # the point is a fixed point of the exact map too, up to the RK4 error
        assert np.abs(y_ref - o.y).max() < 1e-5
    for k in range(2):
        assert err[200][k] < 5e-7, err
        # 4th order down to the comparison's own floor (the differences' rounding ~1e-10, the
        # FMU's contact-location tolerance): an orbit with a gentle contact is already there
        assert err[400][k] < max(err[200][k] / 8, 1e-9), err
    assert (abs(o.multipliers).max() > 1) == (n != 2)          # the two saddles


def test_fmi2_and_fmi3_give_the_same_monodromy(fmu_path):
    """Both interfaces, and the ensemble with one lane, serve the same core: the matrix is the
    same bit for bit."""
    params = dict(HEAVY, xi=0.032)
    a = PoincareMap(str(fmu_path), params, 3)((0.4256, -0.0170))
    for other in (FMU3, ENSEMBLE):
        b = PoincareMap(other, params, 3)((0.4256, -0.0170))
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]), other


@pytest.mark.parametrize("load,xi,n,guess,real", [
    ("light", 0.2, 2, (0.3606, -0.2210), True), ("heavy", 0.16, 1, (0.5, -0.2), False)])
def test_multipliers_against_the_lyapunov_output(fmu_path, load, xi, n, guess, real):
    """log max|μ| / (nT) against the FMU's running Lyapunov output of a run sitting on the
    orbit: 4000 periods from the shot orbit point (it stays there: it is attracting and exact
    to 1e-11), the exponent over periods 400..4000 from the output (``Run.lyapunov``: the
    difference of output × time at the two ends), and ``Driver.floquet`` at the end."""
    params = dict(LOADS[load], xi=xi)
    o = shoot(str(fmu_path), params, guess, n)
    assert o.stable and (abs(o.multipliers[0].imag) == 0) == real
    with open_driver(str(fmu_path)) as gp:
        gp.start(params, *o.y)
        run = gp.periods(4000)
        assert orbit_distance(run.xv[-n:], o.points) < 1e-9        # still on the orbit
        lam_run = run.lyapunov(400)
        lam_floquet, log_moduli = gp.floquet(n)
    assert lam_floquet == pytest.approx(o.lyapunov, abs=1e-12)
    assert sorted(log_moduli) == pytest.approx(sorted(np.log(np.abs(o.multipliers))),
                                               abs=1e-12)
    if real:
        # the tangent aligns with the dominant eigenvector within a few periods (μ2/μ1 ≈ 0.01):
        # the same RK4 tangent, the same number up to rounding
        assert lam_run == pytest.approx(o.lyapunov, abs=1e-9)
    else:
        # a complex pair: |μ| = exp(-xi nT), the exponent -xi (det M = exp(-2 xi nT)); the
        # rotating tangent leaves an oscillation ~1/(window) in the running output
        assert o.lyapunov == pytest.approx(-xi, rel=1e-7)
        assert lam_run == pytest.approx(o.lyapunov, abs=1e-4)


def test_shooting_finds_the_unstable_period_one_orbit(fmu_path):
    """Light load, xi = 0.11: brute force finds P2 from (0, 0); the midpoint of its two points
    is a guess of the P1 it doubled from. Shooting converges to an unstable P1 (a flip saddle),
    the reference's Newton on the DOP853 map confirms it (same point and multipliers to the
    RK4 error), and an FMU run started 1e-9 from it along the unstable eigenvector departs by
    |μ| per period and ends on an attractor far from it."""
    fmu = str(fmu_path)
    params = dict(LIGHT, xi=0.11)
    rec = run_point(fmu, LIGHT, "xi", 0.11)
    assert rec["class"] == "P2"
    pts = np.asarray(rec["poincare"][-2:])
    o = shoot(fmu, params, pts.mean(axis=0), 1)
    mu = o.multipliers
    assert o.residual <= 1e-11 and o.iterations <= 10
    assert o.kind == "flip saddle" and mu[0].real < -1.5 and abs(mu[1]) < 1
    orbit = ref.find_periodic_orbit(ref_params("light", 0.11), o.y, 1, rtol=1e-12, atol=1e-13)
    assert np.abs(orbit.y - o.y).max() < 1e-5
    assert np.sort(orbit.multipliers.real) == pytest.approx(np.sort(mu.real), rel=1e-5)
    w, v = np.linalg.eig(o.monodromy)
    e = np.real(v[:, np.argmax(np.abs(w))])
    with open_driver(fmu) as gp:
        gp.start(params, *(o.y + 1e-9 * e))
        run = gp.periods(3000)
    d = np.abs(run.xv - o.y).max(axis=1)
    growth = (d[12] / d[2]) ** 0.1
    assert growth == pytest.approx(abs(mu[0]), rel=0.02)
    assert d[-50:].min() > 0.05                     # not an attractor: brute force leaves it


# ------------------------------------------------------------------------------------------
# branches from coarse fixed-IC sweeps
RANGES = {"light": (0.1, 0.2), "heavy": (0.01, 0.2)}


@pytest.fixture(scope="module")
def branches(fmu_path):
    """Continuation of both loads from the periodic points of a coarse fixed-IC sweep (every
    16th value of the paper's grid in the range), period doublings followed up to P16."""
    out = {}
    for load, (lo, hi) in RANGES.items():
        vals = [v for v in GRID[::16] if lo <= v <= hi]
        seeds_sweep = sweep(str(fmu_path), LOADS[load], "xi", vals, workers=2, progress=False)
        seeds = seeds_from_sweep(seeds_sweep["records"], 16)
        out[load] = continue_orbits(str(fmu_path), LOADS[load], "xi", (lo, hi), seeds,
                                    max_period=16, progress=False)
    return out


def test_every_brute_force_orbit_lies_on_a_branch(fmu_path, branches):
    """Other xi values (the grid offset by 8, plus the light-load cascade) and five initial
    conditions: every periodic orbit of period <= 16 these sweeps settle on is an attracting
    orbit on a branch, its points within 1e-5 (or, converging slowly next to |μ| = 1, within
    3× its own convergence error)."""
    extra = {"light": [0.1093, 0.1102, 0.1107, 0.1131, 0.1155], "heavy": [0.0304, 0.0352]}
    ics = [(0.0, 0.0), (-2.0, -2.0), (2.0, 0.0), (0.0, 2.0), (-1.0, 1.0)]
    found = set()
    for load, (lo, hi) in RANGES.items():
        vals = sorted([v for v in GRID[8::16] if lo <= v <= hi] + extra[load])
        res = sweep(str(fmu_path), LOADS[load], "xi", vals, mode="ics", ics=ics, workers=2,
                    progress=False)
        cmp = compare_with_sweep(branches[load], res["records"])
        assert cmp["checked"] >= 0.8 * len(vals) * len(ics) * (0.6 if load == "light" else 1)
        for r in cmp["records"]:
            assert r["branch"] is not None, r
            assert r["mu_max"] < 1.0, r                          # an attracting orbit
            found.add((load, r["class"]))
        assert cmp["within_tol"] >= 0.95 * cmp["checked"]
    # the light-load sweep met the cascade's coexisting attractors, found by branch switching
    assert {("light", "P2"), ("light", "P4"), ("light", "P8"), ("heavy", "P1"),
            ("heavy", "P3")} <= found


def _changes(records):
    """Consecutive records (in sweep order) whose class differs: (value a, value b, a, b)."""
    return [(a["value"], b["value"], a["class"], b["class"]) for a, b in zip(records, records[1:])
            if a["class"] != b["class"]]


def _between(x, a, b):
    return min(a, b) < x < max(a, b)


def test_light_load_cascade_events_sit_where_the_sweeps_change_class(fmu_path, branches):
    """Light load, xi in (0.1055, 0.118) on the paper's grid, continuation up and down from
    (0, 0) (2000 periods after each step): each change between two periodic classes has a
    located period doubling or fold between its two values, and each located event of the
    cascade (P2, P4, P8, P16 branches) has a class change of one of the sweeps around it."""
    cont = branches["light"]
    vals = [v for v in GRID if 0.1055 < v < 0.118]
    res = sweep(str(fmu_path), LIGHT, "xi", vals, mode="updown", transient=2000,
                transient_cont=2000, workers=2, progress=False)
    events = [e for e in cont.events() if e.kind in (PD, FOLD) and e.n in (2, 4, 8, 16)
              and vals[0] < e.value < vals[-1]]
    kinds = sorted((e.kind, e.n) for e in events)
    assert kinds == [(FOLD, 4), (FOLD, 4), (PD, 2), (PD, 4), (PD, 8), (PD, 16)], kinds
    changes = []
    for mode in ("up", "down"):
        changes += _changes([r for r in res["records"] if r["mode"] == mode])
    periodic = [c for c in changes if c[2][0] == "P" and c[3][0] == "P"]
    assert len(periodic) >= 5
    for a, b, ca, cb in periodic:
        periods = {int(ca[1:]), int(cb[1:])}
        hit = [e for e in events if _between(e.value, a, b) and e.n in periods]
        assert hit, (a, b, ca, cb)
        for e in hit:
            if e.kind == PD:                                  # P_n -> P_2n
                assert periods == {e.n, 2 * e.n}, (e.value, ca, cb)
    for e in events:
        assert any(_between(e.value, a, b) for a, b, _, _ in changes), (e.kind, e.n, e.value)
    # the sweeps' neighbouring grid values bracket the events: the step is 0.000475
    assert all(abs(b - a) < 5e-4 for a, b, _, _ in changes)


def test_heavy_load_folds_sit_where_the_period_three_orbit_is_lost(fmu_path, branches):
    """Heavy load: the stable P3 orbit of the window, followed by brute-force continuation up
    and down the paper's grid from its point at xi = 0.0304, stays P3 exactly between the two
    located folds of its branch (the grid values around each fold change P3 -> P1)."""
    cont = branches["heavy"]
    x0 = GRID[np.argmin(abs(GRID - 0.0304))]
    stable = [o for o in cont.orbits_at(x0) if o["n"] == 3 and o["stable"]]
    assert len(stable) == 1
    o = stable[0]
    # the ends of the stable stretch of the branch through this orbit
    br = cont.branches[o["branch"]]
    st = [p.stable for p in br.points]
    i = o["segment"] + (0 if st[o["segment"]] else 1)
    j, k = i, i
    while j > 0 and st[j - 1]:
        j -= 1
    while k + 1 < len(st) and st[k + 1]:
        k += 1
    ends = []
    for a, b in ((j - 1, j), (k, k + 1)):
        bracket = tuple(sorted((br.points[a].value, br.points[b].value)))
        ev = [e for e in br.events if e.bracket == bracket]
        assert len(ev) == 1 and ev[0].kind == FOLD, (bracket, [e.kind for e in br.events])
        ends.append(ev[0].value)
    lo, hi = sorted(ends)
    assert lo < x0 < hi
    for mode, vals in (("up", [v for v in GRID if x0 <= v <= 0.041]),
                       ("down", [v for v in GRID if 0.024 <= v <= x0])):
        res = sweep(str(fmu_path), HEAVY, "xi", vals, mode=mode, ics=[tuple(o["y"])],
                    transient=2000, transient_cont=2000, workers=1, progress=False)
        recs = res["records"]
        p3 = [r["value"] for r in recs if r["class"] == "P3"]
        other = [r["value"] for r in recs if r["class"] != "P3"]
        assert p3 and other and all(r["class"] in ("P1", "P3") for r in recs)
        if mode == "up":
            assert max(p3) < hi < min(other) and min(other) - max(p3) < 5e-4
        else:
            assert max(other) < lo < min(p3) and min(p3) - max(other) < 5e-4
    # the continued stable P3 is the sweep's orbit
    run = run_point(str(fmu_path), HEAVY, "xi", x0, *o["y"])
    assert run["class"] == "P3"
    assert orbit_distance(run["poincare"][-3:], o["points"]) < 1e-6


def test_a_seed_on_a_known_branch_adds_nothing(fmu_path, branches):
    cont = branches["heavy"]
    before = len(cont.branches)
    p1 = [o for o in cont.orbits_at(0.1) if o["n"] == 1][0]
    entry = cont.add_seed(Seed(0.1, tuple(p1["y"] + 1e-3), 1, "test"))
    assert entry["status"] == f"on branch {p1['branch']}" and len(cont.branches) == before


def test_omega_folds_sit_at_the_jumps_of_the_frequency_response(fmu_path):
    """Heavy load, xi = 0.032, omega 0.45–0.8 (omega is a fixed FMU parameter: every evaluation
    re-initialises the instance). The P1 branch folds twice (the softening S-curve of a
    backlash oscillator); the frequency response (brute-force continuation in omega,
    ``gearpair.response``) jumps between the neighbouring omega values around the upper fold
    going up and around the lower one going down. In between, its two attractors are the two
    stable P1 orbits of the branch and the third, shot on the middle of the S, is a saddle."""
    fmu = str(fmu_path)
    params = dict(HEAVY, xi=0.032)
    omegas = np.round(np.linspace(0.45, 0.8, 36), 10)
    resp = frequency_response(fmu, params, omegas, transient=1500, transient_cont=300,
                              keep=16, samples_per_period=10, workers=2, progress=False)
    recs = resp["records"]
    start = [r for r in recs if r["mode"] == "up" and r["omega"] == 0.45][0]
    cont = continue_orbits(fmu, params, "omega", (0.45, 0.8),
                           [Seed(0.45, tuple(start["end_state"]), 1)], max_period=1,
                           progress=False)
    assert len(cont.branches) == 1
    folds = sorted(e.value for e in cont.events() if e.kind == FOLD)
    assert len(folds) == 2
    up, down = jumps(recs, "up"), jumps(recs, "down")
    assert len(up) == 1 and up[0]["from"] < folds[1] < up[0]["to"]
    assert len(down) == 1 and down[0]["to"] < folds[0] < down[0]["from"]
    at = {r["mode"]: r for r in recs if abs(r["omega"] - 0.6) < 1e-9}
    orbits = cont.orbits_at(0.6)
    assert sorted(o["stable"] for o in orbits) == [False, True, True]
    for mode in ("up", "down"):
        d = [orbit_distance([at[mode]["end_state"]], o["points"]) for o in orbits]
        assert min(d) < 1e-6 and orbits[int(np.argmin(d))]["stable"]
    saddle = [o for o in orbits if not o["stable"]][0]
    assert saddle["multipliers"][0].real > 1 > abs(saddle["multipliers"][1])


# ------------------------------------------------------------------------------------------
# the command
@pytest.mark.parametrize("args,expected", [
    (["orbits", "--range", "0.2", "0.1"], "needs LO < HI"),
    (["orbits", "--ds", "-0.01"], "--ds must be positive"),
    (["orbits", "--ds", "0.5"], "is above --ds-max"),
    (["orbits", "--seed", "0.1,0.2,0.3"], "malformed seed"),
    (["orbits", "--from-sweep", "/nonexistent/s.json"], "cannot read the sweep"),
    (["orbits", "--param", "Fh"], "invalid choice"),
    (["orbits", "--range", "-0.1", "0.2", "--n", "3"], "xi = -0.1 is below its minimum 0"),
    (["orbits", "--zoom", "0.3", "0.4", "--n", "3"], "must lie inside the range"),
])
def test_bad_input_is_a_one_line_error(args, expected, capsys):
    from gearpair.cli import main

    assert main(args) == 2
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err and not out, err
    assert expected in lines[0] and lines[0].startswith("gearpair")


def test_command_writes_json_csv_png(fmu_path, tmp_path, capsys):
    import json

    from gearpair.cli import main

    prefix = str(tmp_path / "o")
    assert main(["orbits", "--fmu", str(fmu_path), "--load", "heavy", "--range", "0.15", "0.2",
                 "--n", "3", "--workers", "1", "--no-progress", "-o", prefix]) == 0
    out = capsys.readouterr().out
    assert "3 of 3 periodic sweep orbits lie on a continued branch" in out
    def refuse(name):
        raise ValueError(f"not strict JSON: {name}")

    d = json.loads(open(prefix + ".json").read(), parse_constant=refuse)
    assert d["meta"]["study"] == "orbits" and d["meta"]["fmu_sha256"]
    assert len(d["records"]) == len(d["branches"][0]["values"])   # one per branch point
    assert [b["n"] for b in d["branches"]] == [1]
    assert d["branches"][0]["values"][0] == 0.15 and d["branches"][0]["values"][-1] == 0.2
    rows = open(prefix + ".csv").read().splitlines()
    assert rows[0].startswith("branch,n,value,x,v,stable") and len(rows) > 5
    with open(prefix + ".png", "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
