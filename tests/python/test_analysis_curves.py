"""Bifurcation curves in two parameters (issue 19), checked against independent computations.

- A point on each kind of curve (period doubling, fold of P1 and of P3, grazing) against the
  same defining system solved on the DOP853 map of ``reference.py`` (contact switches located
  as events, the monodromy from its variational equation, extrema of x as events v = 0):
  Newton in (x, v, P) at the curve point's Q. The FMU's map is RK4 with h = T/stepsPerPeriod,
  so the two differ by its integration error (the orbits' points to 1e-7 at 200 steps, see
  test_analysis_orbits.py); the FMU's point is solved again at 400 steps and the difference
  must shrink at least 8× (4th order: 16×) down to the comparison's floor.
- The cusp where the heavy-load P1 folds in omega meet: the maximum of xi along the fold curve
  of the reference (each fold point solved at fixed x, xi maximised by Brent's method).
- Grazings on one-parameter branches (``gearpair orbits``): the located extremum touches ±b on
  the reference orbit too.
- Curves against maps: along a row of a ``gearpair map`` grid (brute force from (0, 0)), the
  class changes P4 -> P2 where the period-doubling curve crosses the row, within one cell.
"""

from __future__ import annotations

import json
import math
import os
import sys

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))

import reference as ref  # noqa: E402
from gearpair.continuation import FOLD, GRAZING, PD  # noqa: E402
from gearpair.curves import CUSP, CurveStudy, two_parameter_curves  # noqa: E402
from gearpair.driver import HEAVY, LIGHT  # noqa: E402
from gearpair.maps import two_parameter_map  # noqa: E402

#: model parameters shared by the FMU and the reference (omega and xi set per case)
SHARED = ("Fh", "Fm", "eps", "b", "omega", "xi")


def ref_params(params: dict) -> ref.Params:
    return ref.Params(**{k: float(params[k]) for k in SHARED if k in params})


def curve_points(result: dict, curve: int) -> list[dict]:
    return sorted((r for r in result["records"] if r["curve"] == curve and r["point"] is not None),
                  key=lambda r: r["point"])


def curves_of(result: dict, kind: str, n: int | None = None, seeded: bool = False
              ) -> list[dict]:
    """The curves of a kind (and period); ``seeded``: only those started from an event of the
    one-parameter study (not from a codimension-2 point of another curve)."""
    return [c for c in result["meta"]["curves"]
            if c["kind"] == kind and (n is None or c["n"] == n)
            and (not seeded or " on branch " in c["seed"]["note"])]


@pytest.fixture(scope="module")
def fmu(fmu_path) -> str:
    return str(fmu_path)


@pytest.fixture(scope="module")
def light_fh(fmu):
    """Light load: the P2 -> P4 period doubling and the P2 grazing in xi x Fh."""
    return two_parameter_curves(fmu, dict(LIGHT), "xi", (0.1, 0.2), "Fh", (0.24, 0.4),
                                max_period=2, kinds=(PD, GRAZING), n_sweep=21, follow=False,
                                workers=2, progress=False)


@pytest.fixture(scope="module")
def heavy_omega(fmu):
    """Heavy load: the P1 folds in omega over xi from 0.02, through their cusp, and the
    grazing curves (from the one-parameter study and from where the fold curve grazes)."""
    return two_parameter_curves(fmu, dict(HEAVY, xi=0.032), "omega", (0.45, 0.8), "xi",
                                (0.02, 0.2), max_period=1, kinds=(FOLD, GRAZING), n_sweep=21,
                                workers=2, progress=False)


@pytest.fixture(scope="module")
def heavy_fh(fmu):
    """Heavy load: the folds of the P3 window over Fh."""
    return two_parameter_curves(fmu, dict(HEAVY), "xi", (0.02, 0.045), "Fh", (0.08, 0.12),
                                max_period=3, kinds=(FOLD,), n_sweep=51, workers=2,
                                progress=False)


def against_reference(fmu: str, result: dict, kind: str, curve: int, q_value: float,
                      p_near: float | None = None) -> dict:
    """The curve point nearest Q = q_value (of those within 0.002 of it, the one nearest
    P = p_near if given), solved again by the FMU at 200 and 400 steps per period at that Q,
    and the reference's solution of the same system there (shallow contacts watched, see
    reference.integrate). Returns the differences in P and in (x, v) at both step counts."""
    meta = result["meta"]
    pname, qname = meta["param"], meta["param2"]
    pts = curve_points(result, curve)
    if p_near is not None:
        pts = [r for r in pts if abs(r[qname] - q_value) < 0.002] or pts
        r = min(pts, key=lambda r: abs(r[pname] - p_near))
    else:
        r = min(pts, key=lambda r: abs(r[qname] - q_value))
    ext = (r["gap"]["time"], r["gap"]["kind"]) if kind == GRAZING else None
    base = {k: v for k, v in meta["params"].items() if k != "stepsPerPeriod"}
    fmu_points = {}
    for steps in (200, 400):
        study = CurveStudy(fmu, dict(base, stepsPerPeriod=steps), (pname, qname),
                           (tuple(meta["range"]), tuple(meta["range2"])), criticality=False,
                           grazing=False)
        pt = study.point_at(kind, r["n"], (r["x"], r["v"]), r[pname], r[qname], ext)
        assert pt is not None, (kind, steps)
        fmu_points[steps] = pt
    p = ref_params(dict(base, **{qname: r[qname], pname: r[pname]}))
    y, value, _ = ref.solve_bifurcation(kind, p, pname, r["n"], fmu_points[200].y,
                                        fmu_points[200].p, ext, rtol=1e-12, atol=1e-13)
    return {"record": r, "reference": (y, value), "fmu": fmu_points,
            "dp": {s: abs(fmu_points[s].p - value) for s in fmu_points},
            "dy": {s: float(np.abs(fmu_points[s].y - y).max()) for s in fmu_points}}


def assert_converges(cmp: dict, scale: float, factor: float = 8.0) -> None:
    """At 200 steps per period the curve point is the reference's to the RK4 error (1e-7 in
    the orbit, as the orbits of test_analysis_orbits.py; in the parameter relative to its
    scale), and it moves at least ``factor`` closer at 400 steps (4th order: 16×; 8 asked),
    down to the floor of the comparison (the FMU's contact location and the reference's
    tolerances, 5e-11)."""
    for what, err, size in (("dp", cmp["dp"], scale), ("dy", cmp["dy"], 1.0)):
        assert err[200] < 1e-7 * size, (what, err)
        assert err[400] <= max(err[200] / factor, 5e-11 * size), (what, err)


# ------------------------------------------------------------------------------------------
# a point on each kind of curve
def test_period_doubling_point_against_the_reference(fmu, light_fh):
    """The light-load P2 period-doubling curve at Fh = 0.35 (the curve runs from the paper's
    xi = 0.10949 at Fh = 0.3): same point as the DOP853 shooting, a multiplier at −1 there."""
    (c,) = curves_of(light_fh, PD, 2)
    # its seed, the doubling at the paper's Fh = 0.3: the reference's, and the known 0.10948728
    seed = c["seed"]
    _, xi_ref, _ = ref.solve_bifurcation(PD, ref_params(dict(LIGHT, xi=seed["xi"])), "xi", 2,
                                         seed["y"], seed["xi"], rtol=1e-12, atol=1e-13)
    assert abs(seed["xi"] - xi_ref) < 1e-7 and abs(xi_ref - 0.10948728) < 1e-7
    cmp = against_reference(fmu, light_fh, PD, c["id"], 0.35)
    assert_converges(cmp, scale=1.0)
    y, xi = cmp["reference"]
    p = ref_params(dict(LIGHT, Fh=cmp["record"]["Fh"], xi=xi))
    _, m = ref.monodromy(p, y, 2, rtol=1e-12, atol=1e-13)
    assert np.min(np.abs(np.linalg.eigvals(m) + 1.0)) < 1e-8
    assert 0.14 < xi < 0.16


def test_fold_points_against_the_reference(fmu, heavy_omega, heavy_fh):
    """Heavy-load P1 folds in omega at xi = 0.08 and, below the grazing the lower fold crosses
    near xi = 0.0288, at xi = 0.024 (the large orbit dips into back contact there: the
    reference watches for contacts shorter than its steps), and a P3 fold of the window at
    Fh = 0.11."""
    (c,) = curves_of(heavy_omega, FOLD, 1)
    cmp = against_reference(fmu, heavy_omega, FOLD, c["id"], 0.08)
    assert_converges(cmp, scale=1.0)
    # below the grazing the large orbit's back contact lasts about two sub-steps: the FMU's
    # RK4 with contacts located at sub-step ends converges more slowly there (measured: the
    # orbit's error 2.6e-9 at 200 steps, 9.5e-10 at 400), so only "closer" is asked
    cmp = against_reference(fmu, heavy_omega, FOLD, c["id"], 0.024, p_near=0.48)
    assert_converges(cmp, scale=1.0, factor=2.0)
    assert cmp["record"]["omega"] < 0.5
    p3 = curves_of(heavy_fh, FOLD, 3)
    lone = [c for c in p3 if not any(s["kind"] == CUSP for s in c["specials"])]
    cmp = against_reference(fmu, heavy_fh, FOLD, lone[0]["id"], 0.11)
    assert_converges(cmp, scale=1.0)


def test_grazing_point_against_the_reference(fmu, light_fh):
    """The light-load P2 grazing curve at Fh = 0.26: the orbit's minimum of x sits on the
    boundary in the reference too (the gap is the reference's residual, below 1e-10)."""
    (c,) = curves_of(light_fh, GRAZING, 2, seeded=True)
    cmp = against_reference(fmu, light_fh, GRAZING, c["id"], 0.26)
    assert_converges(cmp, scale=1.0)
    r = cmp["record"]
    y, xi = cmp["reference"]
    p = ref_params(dict(LIGHT, Fh=r["Fh"], xi=xi))
    t, xe = ref.extremum_near(p, y, 2, r["gap"]["time"], r["gap"]["kind"], rtol=1e-12,
                              atol=1e-13)
    assert abs(abs(xe) - p.b) < 1e-10
    assert abs(t - r["gap"]["time"]) < 1e-3


def test_heavy_p1_folds_meet_in_a_cusp_where_the_reference_has_it(fmu, heavy_omega):
    """Both folds of the heavy-load P1 branch at xi = 0.032 (omega = 0.51352 and 0.72782) lie
    on one curve that passes a cusp (the second seed is found on the first curve) and leaves
    the box at xi = 0.02 on both sides. The cusp's xi is the largest xi of the reference's fold
    curve (each of its points solved at fixed x, Brent's method over x), within 1e-5 (the issue
    asks for 1e-4; the fold points themselves agree to 1e-8, test above)."""
    folds = curves_of(heavy_omega, FOLD, 1)
    assert len(folds) == 1
    c = folds[0]
    cusps = [s for s in c["specials"] if s["kind"] == CUSP]
    assert len(cusps) == 1
    folds_seeded = [s for s in heavy_omega["meta"]["seeds"]
                    if s["kind"] == FOLD and " on branch " in s["note"]]
    assert [s["status"] for s in folds_seeded] == ["new curve 0", "on curve 0"]
    seeds = sorted(s["omega"] for s in folds_seeded)
    assert seeds == pytest.approx([0.51352, 0.72782], abs=1e-5)
    assert all(e.startswith("leaves the box at xi = 0.02") for e in c["ends"])
    cusp = [r for r in heavy_omega["records"] if r["kind"] == CUSP][0]
    p = ref_params(dict(HEAVY, xi=cusp["xi"], omega=cusp["omega"]))
    guess = {"z": np.array([cusp["v"], cusp["omega"], cusp["xi"]])}

    def minus_xi(x: float) -> float:
        y, _, z = ref.solve_bifurcation(FOLD, p, "omega", 1, (x, guess["z"][0]),
                                        guess["z"][1], fixed_x=x, name2="xi",
                                        value2_guess=guess["z"][2], rtol=1e-12, atol=1e-13)
        guess["z"] = z
        return -float(z[2])

    best = minimize_scalar(minus_xi, bounds=(cusp["x"] - 0.02, cusp["x"] + 0.02),
                           method="bounded", options={"xatol": 1e-5})
    xi_ref = -best.fun
    assert abs(cusp["xi"] - xi_ref) < 1e-5, (cusp["xi"], xi_ref)
    assert 0.1 < xi_ref < 0.2
    # below the cusp the curve crosses xi = 0.1 twice (the two folds, 0.04 apart in omega,
    # one on each side of the cusp along the curve); no point of it lies above the cusp
    pts = curve_points(heavy_omega, c["id"])
    k = next(i for i, r in enumerate(pts) if r["kind"] == FOLD and r["xi"] == max(
        q["xi"] for q in pts))
    crossings = [0.5 * (a["omega"] + b["omega"]) for a, b in zip(pts, pts[1:])
                 if (a["xi"] - 0.1) * (b["xi"] - 0.1) < 0]
    assert len(crossings) == 2 and abs(crossings[0] - crossings[1]) > 0.02
    assert max(r["xi"] for r in pts) <= cusp["xi"] + 1e-9
    assert 0 < k < len(pts) - 1


def test_fold_meets_a_grazing_where_the_reference_fold_orbit_grazes(fmu, heavy_omega):
    """Going down in xi, the lower fold (the jump down of the frequency response) meets a
    grazing near xi = 0.0288: there the large orbit's minimum of x reaches the back flank
    x = −b. The reference's folds 3e-4 above and below that xi (from the FMU's there) have
    their orbit's minimum on either side of −b (the map is not smooth at the point itself,
    where Newton on it stalls);
    a grazing curve of that minimum starts there (seeded from the codimension-2 point) and
    passes through it; the fold curve continues below it to 0.02."""
    (c,) = curves_of(heavy_omega, FOLD, 1)
    meets = [s for s in c["specials"] if s["kind"] == "fold meets grazing" and s["located"]]
    assert len(meets) == 1
    sp = meets[0]
    assert 0.025 < sp["xi"] < 0.032
    rec = [r for r in heavy_omega["records"] if r["kind"] == "fold meets grazing"][0]
    assert rec["gap"]["boundary"] == -1 and rec["gap"]["kind"] == "min"
    meta = heavy_omega["meta"]
    study = CurveStudy(fmu, dict(meta["params"]), ("omega", "xi"),
                       (tuple(meta["range"]), tuple(meta["range2"])), criticality=False,
                       grazing=False)
    pts = curve_points(heavy_omega, c["id"])
    gaps = {}
    for dxi in (3e-4, -3e-4):
        near = min((r for r in pts if r["omega"] < 0.6),
                   key=lambda r: abs(r["xi"] - rec["xi"] - dxi))
        pt = study.point_at(FOLD, 1, (near["x"], near["v"]), near["omega"], rec["xi"] + dxi)
        p = ref_params(dict(HEAVY, xi=rec["xi"] + dxi, omega=pt.p))
        y, omega, _ = ref.solve_bifurcation(FOLD, p, "omega", 1, pt.y, pt.p, rtol=1e-12,
                                            atol=1e-13)
        assert abs(omega - pt.p) < 1e-6
        _, xe = ref.extremum_near(p.with_(omega=omega), y, 1, rec["gap"]["time"], "min",
                                  rtol=1e-12, atol=1e-13)
        gaps[dxi] = -(xe + p.b)              # > 0: the minimum is in back contact
    assert gaps[3e-4] < 0.0 < gaps[-3e-4], gaps
    followed = [g for g in curves_of(heavy_omega, GRAZING, 1)
                if "fold meets grazing" in g["seed"]["note"]]
    assert followed
    pts = [r for g in followed for r in curve_points(heavy_omega, g["id"])]
    assert min(abs(r["omega"] - sp["omega"]) + abs(r["xi"] - sp["xi"]) for r in pts) < 2e-3
    assert min(r["xi"] for r in curve_points(heavy_omega, c["id"])) == pytest.approx(0.02)


def test_p3_window_folds_over_the_load(fmu, heavy_fh):
    """The P3 window's three folds at Fh = 0.1 (the paper's load) seed two fold curves: the
    window's lower end (0.0264807) and the fold at 0.037263 lie on one curve joined through a
    cusp, the upper end (0.0386792) on another; each curve is followed until it leaves the box.
    The two end folds of the window are the reference's folds at Fh = 0.1."""
    seeds = [s for s in heavy_fh["meta"]["seeds"] if s["kind"] == FOLD and s["n"] == 3]
    values = sorted(s["xi"] for s in seeds)
    assert len(values) == 3
    p = ref_params(dict(HEAVY, xi=0.032))
    for s in seeds:
        if abs(s["xi"] - 0.037263) < 1e-4:
            continue
        _, xi, _ = ref.solve_bifurcation(FOLD, p, "xi", 3, s["y"], s["xi"], rtol=1e-12,
                                         atol=1e-13)
        assert abs(xi - s["xi"]) < 1e-7
        assert min(abs(xi - 0.0264807), abs(xi - 0.0386792)) < 2e-7
    curves = curves_of(heavy_fh, FOLD, 3)
    assert len(curves) == 2
    with_cusp = [c for c in curves if any(s["kind"] == CUSP for s in c["specials"])]
    assert len(with_cusp) == 1
    for c in curves:
        assert all(e.startswith("leaves the box") for e in c["ends"]), c["ends"]


# ------------------------------------------------------------------------------------------
# grazing on one-parameter branches
def test_orbits_report_grazings_where_the_reference_orbit_touches_the_boundary(heavy_omega):
    """The one-parameter study behind the heavy-load curves (P1 over omega at xi = 0.032)
    reports a grazing where the small orbit first loses contact (omega near 0.7036): its
    extremum of x is on x = +b to 1e-10 in the FMU, and the reference orbit at that omega has
    its minimum on +b to the RK4 error of the FMU's orbit (1e-7)."""
    events = heavy_omega["meta"]["orbits"][0]["events"]
    grazings = [e for e in events if e["kind"] == GRAZING]
    assert grazings, [e["kind"] for e in events]
    e = min(grazings, key=lambda e: abs(e["value"] - 0.7036))
    assert abs(e["value"] - 0.7036) < 1e-3 and e["smooth"]
    assert abs(e["test"]) <= 1e-10 and e["extremum"]["boundary"] == 1
    p = ref_params(dict(HEAVY, xi=0.032, omega=e["value"]))
    orbit = ref.find_periodic_orbit(p, e["y"], 1, rtol=1e-12, atol=1e-13)
    _, xe = ref.extremum_near(p, orbit.y, 1, e["extremum"]["time"], e["extremum"]["kind"],
                              rtol=1e-12, atol=1e-13)
    assert abs(xe - p.b) < 1e-7


# ------------------------------------------------------------------------------------------
# curves against the maps
@pytest.mark.parametrize("fh", [0.3, 0.35])
def test_map_rows_change_class_where_the_period_doubling_curve_crosses(fmu, light_fh, fh):
    """A row of a brute-force map at Fh (41 cells of xi, each from (0, 0)): the class changes
    from P4 to P2 (left to right) within one cell of where the P2 period-doubling curve crosses
    the row (the curve's point solved at that Fh)."""
    (c,) = curves_of(light_fh, PD, 2)
    pts = curve_points(light_fh, c["id"])
    near = min(pts, key=lambda r: abs(r["Fh"] - fh))
    meta = light_fh["meta"]
    study = CurveStudy(fmu, dict(meta["params"]), ("xi", "Fh"),
                       (tuple(meta["range"]), tuple(meta["range2"])), criticality=False,
                       grazing=False)
    pt = study.point_at(PD, 2, (near["x"], near["v"]), near["xi"], fh)
    xi_star = pt.p
    xs = np.round(np.linspace(xi_star - 0.02, xi_star + 0.02, 41), 12)
    cell = xs[1] - xs[0]
    row = two_parameter_map(fmu, dict(LIGHT), "xi", xs, "Fh", [fh], workers=2, progress=False)
    classes = [r["class"] for r in sorted(row["records"], key=lambda r: r["i"])]
    changes = [(0.5 * (xs[i] + xs[i + 1]), classes[i], classes[i + 1])
               for i in range(len(xs) - 1) if classes[i] != classes[i + 1]]
    nearest = min(changes, key=lambda ch: abs(ch[0] - xi_star))
    assert abs(nearest[0] - xi_star) <= cell, (xi_star, changes)
    assert nearest[1:] == ("P4", "P2"), (xi_star, changes)
    assert all(k == "P2" for k in classes[-10:])


# ------------------------------------------------------------------------------------------
# the result and the command
def test_records_and_strict_json(light_fh):
    """Every record has the documented fields; the result is strict JSON (no NaN)."""
    text = json.dumps(light_fh, allow_nan=False)
    back = json.loads(text, parse_constant=lambda c: pytest.fail(f"bare {c}"))
    assert back["meta"]["param"] == "xi" and back["meta"]["param2"] == "Fh"
    kinds = {r["kind"] for r in back["records"]}
    assert {PD, GRAZING} <= kinds
    for r in back["records"]:
        assert {"curve", "kind", "n", "xi", "Fh", "x", "v", "multipliers"} <= set(r)
        assert len(r["multipliers"]) == 2
    for r in back["records"]:
        if r["kind"] == PD and r["point"] is not None:
            assert min(abs(complex(*m) + 1) for m in r["multipliers"]) < 1e-8
            assert r["criticality"] is None or r["criticality"] > 0   # supercritical here


@pytest.mark.parametrize("args,expected", [
    (["curves", "--param", "xi", "--param2", "xi", "--range2", "0.1", "0.2"],
     "must be different"),
    (["curves", "--param", "xi", "--param2", "Fh", "--range2", "0.4", "0.2"], "needs LO < HI"),
    (["curves", "--param", "xi", "--param2", "Fh", "--range2", "0.31", "0.4"],
     "lies outside --range2"),
    (["curves", "--param", "Fh", "--param2", "xi", "--range2", "0.1", "0.2"],
     "--range LO HI is required"),
    (["curves", "--param", "xi", "--param2", "Fh", "--range2", "0.2", "0.4", "--map",
      "/nonexistent/map.json"], "cannot read the map"),
    (["curves", "--param", "xi", "--param2", "Fh", "--range2", "0.2", "0.4", "--at", "0.5"],
     "outside --range2"),
])
def test_bad_input_is_a_one_line_error(fmu, args, expected, capsys):
    from gearpair.cli import main

    assert main(args + ["--fmu", fmu, "--no-progress"]) == 2
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err and not out, err
    assert expected in lines[0] and lines[0].startswith("gearpair"), lines[0]


def test_command_writes_json_csv_png_over_a_map(fmu, tmp_path, capsys):
    """``gearpair curves`` with ``--map``: PREFIX.json (strict), PREFIX.csv and PREFIX.png."""
    from gearpair.cli import main
    from gearpair.output import write_json

    m = two_parameter_map(fmu, dict(LIGHT), "xi", np.linspace(0.1, 0.13, 4), "Fh",
                          np.linspace(0.28, 0.32, 3), transient=200, keep=32, workers=2,
                          progress=False)
    write_json(str(tmp_path / "map.json"), m)
    prefix = str(tmp_path / "c")
    assert main(["curves", "--fmu", fmu, "--load", "light", "--param", "xi", "--range", "0.1",
                 "0.13", "--param2", "Fh", "--range2", "0.28", "0.32", "--max-period", "2",
                 "--kind", "period doubling", "--n", "7", "--workers", "1", "--no-progress",
                 "--map", str(tmp_path / "map.json"), "-o", prefix]) == 0
    out = capsys.readouterr().out
    assert "period doubling of P2" in out and "wrote" in out
    d = json.loads(open(prefix + ".json").read(),
                   parse_constant=lambda c: pytest.fail(f"bare {c}"))
    assert set(d) == {"meta", "records"} and d["records"]
    rows = open(prefix + ".csv").read().splitlines()
    assert rows[0].startswith("curve,kind,n,point,xi,Fh,x,v") and len(rows) == len(d["records"]) + 1
    with open(prefix + ".png", "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    assert math.isfinite(d["meta"]["seconds"])
