"""The analysis package on the ensemble FMU (issue 18): the multi-lane driver
(``gearpair.ensemble``), lane programs in lockstep (``gearpair.lockstep``) and the studies' work
units on lanes give the records of the single GearPair FMU.

Expected values come from the independent single-FMU runs: the FMI 2.0 GearPair FMU through its
own driver (one ``fmi2DoStep`` per period; its Lyapunov values are the exponent output times the
elapsed time, so they agree with the ensemble's log-growth sums to the last bits), and the
ensemble with one lane through the single-point driver (the same sums: bit for bit). Points are
drawn from both paper sweeps (light Fh = 0.3 and heavy Fh = 0.1: chaos, periodic orbits, contacts
on both flanks), other initial conditions, phases, plain RK4, a finer grid and a grazing start.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import ROOT
from gearpair.basins import run_basin_points
from gearpair.driver import HEAVY, LIGHT, InputError, LaneDriver, open_driver
from gearpair.ensemble import EnsembleDriver, open_ensemble
from gearpair.lockstep import drive, drive_lanes
from gearpair.maps import run_map_points
from gearpair.point import analyse_points
from gearpair.sweep import Branch, Point, run_branches, run_point, run_points

ENSEMBLE = str(ROOT / "target" / "fmu" / "fmi3" / "GearPairEnsemble.fmu")
FMU2 = str(ROOT / "target" / "fmu" / "GearPair.fmu")
#: every 40th xi of the paper sweeps' 401, both loads
XIS = [float(x) for x in np.linspace(0.01, 0.2, 401)[::40]]
GRAZING = {"xi": 0.0, "eps": 0.0, "Fh": 0.0, "Fm": -1.0}
#: keys of a sweep record that must agree bit for bit with the single FMU's
EXACT = ("class", "period", "curves", "clusters", "transient", "poincare", "settle_periods",
         "initial_condition", "params")


def points() -> list[Point]:
    """Both paper sweeps' subsets, other initial conditions and phases, plain RK4, a finer grid
    (another lane group: the grid is shared by the lanes of one start) and a grazing start."""
    out = [Point(load, "xi", xi) for load in (LIGHT, HEAVY) for xi in XIS]
    out += [Point(LIGHT, "xi", 0.11, x0, v0) for x0, v0 in ((-1.5, 1.5), (1.5, -1.5))]
    out += [Point(HEAVY, "xi", 0.032, 2.0, -2.0), Point(dict(LIGHT, phi=math.pi), "xi", 0.113)]
    out += [Point(dict(LIGHT, locateContacts=False), "xi", 0.05),
            Point(dict(HEAVY, stepsPerPeriod=400), "xi", 0.16),
            Point(dict(HEAVY, stepsPerPeriod=400), "xi", 0.021),
            Point(GRAZING, "xi", 0.0, 0.4999, 0.1, transient=300, keep=128)]
    return out


@pytest.fixture(scope="module")
def on_lanes() -> list[dict]:
    return run_points(ENSEMBLE, points())


def test_points_on_lanes_are_the_single_fmus_records(on_lanes) -> None:
    """Every point on the lanes (stopped when settled, each at its own time) has the class,
    period, transient used, Poincaré points and settle time of the FMI 2.0 FMU's run bit for
    bit, the same Floquet exponents (from the same state-transition matrix) and window
    exponents to 1e-12."""
    single = run_points(FMU2, points())
    assert len(on_lanes) == len(single) == len(points())
    for a, b in zip(on_lanes, single):
        for key in EXACT:
            assert a.get(key) == b.get(key), (a["value"], a["params"], key)
        assert a.get("lyapunov_method") == b.get("lyapunov_method")
        if a.get("lyapunov_method") == "floquet":
            assert a["lyapunov"] == b["lyapunov"] and \
                a["floquet_log_moduli"] == b["floquet_log_moduli"]
        else:
            assert a["lyapunov"] == pytest.approx(b["lyapunov"], rel=1e-12, abs=1e-15)
    classes = {r["class"] for r in on_lanes}
    assert "chaos" in classes and {"P1", "P2"} <= classes, classes
    assert any(r["transient"] < 2000 for r in on_lanes), "some lanes stopped early"
    assert any(r["transient"] == 2000 for r in on_lanes), "and others ran on"


def test_lanes_give_the_one_lane_drivers_lyapunov_values_bit_for_bit(on_lanes) -> None:
    """The ensemble with one lane through the single-point driver (the same log-growth sums):
    the same records bit for bit, the Lyapunov values included."""
    for p, a in zip(points()[::3], on_lanes[::3]):
        b = run_point(ENSEMBLE, p.params, p.name, p.value, p.x0, p.v0, p.transient, p.keep)
        assert a == b, (p.value, p.params)


def test_continuation_branches_in_lockstep_are_one_branch_at_a_time() -> None:
    """Four continuation branches (both loads, up and down) and a shorter fifth one from
    another initial condition, as lanes of one instance (the parameter changed per lane
    between steps, the state carried, Floquet exponents per step): every record as the single
    FMU walking each branch alone."""
    xis = [float(x) for x in np.linspace(0.1, 0.12, 12)]
    branches = [Branch(load, values, mode=mode) for load in (LIGHT, HEAVY)
                for values, mode in ((xis, "up"), (xis[::-1], "down"))]
    branches.append(Branch(LIGHT, xis[:5], 0.3, -0.2, "up"))
    kw = dict(transient=400, keep=128, transient_cont=100)
    lanes = run_branches(ENSEMBLE, branches, "xi", **kw)
    single = run_branches(FMU2, branches, "xi", **kw)
    assert [len(b) for b in lanes] == [len(b.values) for b in branches]
    for got, expected in zip(lanes, single):
        for a, b in zip(got, expected):
            for key in EXACT + ("mode", "initial_condition_note"):
                assert a.get(key) == b.get(key), (a["mode"], a["value"], key)
            assert a["lyapunov"] == pytest.approx(b["lyapunov"], rel=1e-12, abs=1e-15)


def test_map_and_basin_units_on_lanes_are_the_single_fmus() -> None:
    """A map unit over two omega values (two lane groups: omega is shared by the lanes of a
    start) and a basin unit over a grid of initial conditions (each lane stops when it has
    converged): the single FMU's records, the window exponents to 1e-12."""
    items = [(i, j, xi, om) for j, om in enumerate((0.8, 1.0)) for i, xi in
             enumerate((0.02, 0.05, 0.11, 0.16))]
    kw = dict(transient=300, keep=128)
    maps = [run_map_points(f, items, LIGHT, "xi", "omega", **kw) for f in (ENSEMBLE, FMU2)]
    grid = [(i, j, x0, v0) for j, v0 in enumerate((-1.0, 0.5)) for i, x0 in
            enumerate((-1.5, 0.0, 1.0))]
    basins = [run_basin_points(f, grid, dict(LIGHT, xi=0.11), max_periods=1200)
              for f in (ENSEMBLE, FMU2)]
    for a_all, b_all in (maps, basins):
        for a, b in zip(a_all, b_all):
            assert {k: v for k, v in a.items() if not k.startswith("lyapunov")} == \
                {k: v for k, v in b.items() if not k.startswith("lyapunov")}
            assert a["lyapunov"] == pytest.approx(b["lyapunov"], rel=1e-12, abs=1e-15)
    assert len({r["periods"] for r in basins[0]}) > 1, "lanes converged at different times"


def test_the_floquet_data_of_waiting_lanes_is_the_single_drivers() -> None:
    """Lanes on period-1 and period-2 orbits, each read after it has waited while the others
    ran on: the exponent and log-moduli of ``Driver.floquet`` bit for bit, and the instance
    restored (every lane's state as before)."""
    params = [dict(HEAVY, xi=0.16), dict(LIGHT, xi=0.16), dict(LIGHT, xi=0.05),
              dict(HEAVY, xi=0.1)]
    with open_ensemble(ENSEMBLE) as ens, open_driver(FMU2) as gp:
        ens.start(params, [0.0] * 4, [0.0] * 4)
        ens.periods(600)
        ens.set_active([False, True, True, True])       # lane 0 waits 100 periods
        ens.periods(100)
        before = ens.states()
        got = ens.floquet({0: 1, 1: 2, 3: 1})
        assert np.array_equal(ens.states(), before)
        assert list(ens.active) == [False, True, True, True]
        for lane, periods, n in ((0, 600, 1), (1, 700, 2), (3, 700, 1)):
            gp.start(params[lane])
            gp.periods(periods)
            lam, log_moduli = gp.floquet(n)
            assert got[lane][0] == lam and np.array_equal(got[lane][1], log_moduli), lane


def test_drive_lanes_gives_each_program_the_records_of_a_single_driver() -> None:
    """Programs asking for different numbers of periods (none among them, more than one batch
    of the FMU's arrays, lanes ending at different times): every lane is sent the records a
    single driver running its program alone is sent, bit for bit."""
    requests = [[3, 0, 300, 7], [128, 128], [1], [0, 0, 520], [257, 2, 50]]

    def program(wants):
        got = []
        for n in wants:
            got.append((yield n))
        return got

    params = [dict(LIGHT, xi=xi) for xi in (0.05, 0.11, 0.16, 0.02, 0.13)]
    with open_ensemble(ENSEMBLE) as ens, open_driver(ENSEMBLE) as gp:
        assert isinstance(gp, LaneDriver)
        ens.start(params, [0.1] * 5, [0.0] * 5)
        lanes = drive_lanes(ens, [program(r) for r in requests])
        assert not ens.active.any(), "every lane is inactive at the end"
        for p, wants, runs in zip(params, requests, lanes):
            gp.start(p, 0.1, 0.0)
            expected = drive(gp, program(wants))
            assert len(runs) == len(expected) == len(wants)
            for a, b in zip(runs, expected):
                assert np.array_equal(a.t, b.t) and np.array_equal(a.xv, b.xv)
                assert np.array_equal(a.S, b.S) and (a.S0, a.t_start) == (b.S0, b.t_start)


def test_lanes_of_one_start_share_the_grid() -> None:
    """Points with different omega or stepsPerPeriod cannot be lanes of one start: refused
    with a message, before any FMI call changes the instance."""
    with open_ensemble(ENSEMBLE) as ens:
        with pytest.raises(InputError, match="share omega"):
            ens.start([dict(LIGHT, omega=1.0), dict(LIGHT, omega=0.9)], [0, 0], [0, 0])
        with pytest.raises(InputError, match="share stepsPerPeriod"):
            ens.start([LIGHT, dict(LIGHT, stepsPerPeriod=400)], [0, 0], [0, 0])


def test_four_panel_runs_on_lanes_sample_as_the_single_fmu(monkeypatch) -> None:
    """Four-panel runs (``analyse_points``) of points from both loads as lanes of one start,
    whose FMU records every sample (samplesPerPeriod) instead of one ``fmi3DoStep`` per sample:
    the dense times, x and v of the FMI 2.0 GearPair FMU stepped once per sample bit for bit,
    the same spectrum, class, period and Poincaré points, the exponents to 1e-12 (the Lyapunov
    sums come from the FMU's records there, from the exponent output times the time here). A
    point of another grid starts on its own; one sampling a and meshForce too runs on the
    single-point driver (the ensemble records x and v only)."""
    starts: list[int] = []
    dense = EnsembleDriver.dense

    def counted(self, *args, **kwargs):
        starts.append(int(self.active.sum()))
        return dense(self, *args, **kwargs)

    monkeypatch.setattr(EnsembleDriver, "dense", counted)
    xv = ("x", "v")
    items = [dict(params=dict(LIGHT, xi=xi), transient=300, poincare=128, channels=xv)
             for xi in (0.05, 0.11)]
    items += [dict(params=dict(HEAVY, xi=0.032), x0=2.0, v0=-2.0, transient=300, poincare=128,
                   channels=xv),
              dict(params=dict(HEAVY, xi=0.16, stepsPerPeriod=400), transient=300,
                   poincare=128, samples_per_period=32, channels=xv),
              dict(params=dict(LIGHT, xi=0.16), transient=300, poincare=128)]
    lanes = analyse_points(ENSEMBLE, items)
    assert starts == [3, 1], "three lanes of one start, the other grid alone"
    single = analyse_points(FMU2, items)
    assert len(lanes) == len(single) == len(items)
    for a, b, item in zip(lanes, single, items):
        assert a["dense"] == b["dense"], item
        for key in ("class", "period", "curves", "clusters", "poincare", "settle_periods",
                    "params", "initial_condition", "spectrum"):
            assert a[key] == b[key], (item, key)
        assert a["lyapunov"] == pytest.approx(b["lyapunov"], rel=1e-12, abs=1e-15)
        assert a["lyapunov_stderr"] == pytest.approx(b["lyapunov_stderr"], rel=1e-6, abs=1e-12)
    assert lanes[3]["dense"]["samples_per_period"] == 25    # the largest divisor of 400 <= 32
    assert {r["class"] for r in lanes} >= {"chaos", "P1"}
    with open_ensemble(ENSEMBLE) as ens:
        ens.start([LIGHT], [0.0], [0.0], samples_per_period=50)
        with pytest.raises(InputError, match="x and v only"):
            ens.dense(4, 64, ("x", "a"))
        with pytest.raises(InputError, match="samples_per_period=25"):
            ens.dense(4, 25)
        for bad in (7, 0):
            with pytest.raises(InputError, match="a divisor of stepsPerPeriod = 200"):
                ens.start([LIGHT], [0.0], [0.0], samples_per_period=bad)
