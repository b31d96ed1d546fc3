"""The analysis package against the FMU, checked with an integrator written here.

The independent integrator is scipy's DOP853 (rtol 1e-11), restarted at every contact switch
x = +-b located as a terminal event (the right-hand side is smooth inside each region), with the
variational equation for the monodromy matrix of the stroboscopic map. Periodic orbits found by
the FMU are refined by Newton's method on the n-th return map of this integrator; the class agrees
when the refined orbit is an attracting period-n orbit (and not of a divisor of n) next to the
FMU's points, and the Lyapunov output must equal log(max |mu|) / (n T) of its monodromy matrix.
"""
import math
import os
import sys

import numpy as np
import pytest
from scipy.integrate import solve_ivp

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))

from gearpair.driver import HEAVY, LIGHT, open_driver  # noqa: E402
from gearpair.parallel import get_driver  # noqa: E402
from gearpair.sweep import analyse, sweep  # noqa: E402

TWO_PI = 2 * math.pi
ENSEMBLE = os.path.join(os.path.dirname(__file__), "..", "..", "target", "fmu", "fmi3",
                        "GearPairEnsemble.fmu")


# ------------------------------------------------------------------------------------------
# independent integrator
def flow(p, t0, t1, y, rtol=1e-11, atol=1e-12):
    """(x, v, two tangent columns) from t0 to t1 with DOP853, restarting at x = +-b."""
    xi, eps, b, Fm, Fh, om, phi = (p[k] for k in ("xi", "eps", "b", "Fm", "Fh", "omega", "phi"))
    y = np.asarray(y, float)
    t = t0
    reg = 1 if y[0] > b else (-1 if y[0] < -b else 0)

    def event(level, direction):
        def e(t, y):
            return y[0] - level
        e.terminal = True
        e.direction = direction
        return e

    while t1 - t > 1e-12:
        kf = 0.0 if reg == 0 else 1.0
        off = -b * reg

        def rhs(t, y, kf=kf, off=off):
            k = 1 + eps * math.cos(om * t)
            a = Fm + Fh * om * om * math.sin(om * t + phi) - 2 * xi * y[1] - k * kf * (y[0] + off)
            return [y[1], a, y[3], -2 * xi * y[3] - k * kf * y[2],
                    y[5], -2 * xi * y[5] - k * kf * y[4]]

        if reg == 0:
            evs, nxt = [event(b, 1), event(-b, -1)], [1, -1]
        else:
            evs, nxt = [event(reg * b, -reg)], [0]
        s = solve_ivp(rhs, (t, t1), y, method="DOP853", rtol=rtol, atol=atol, events=evs)
        assert s.status >= 0, s.message
        y, t = s.y[:, -1], s.t[-1]
        if s.status == 1:
            reg = nxt[[j for j, te in enumerate(s.t_events) if len(te)][0]]
    return y


def return_map(p, z, n):
    """n-th stroboscopic return of z (from t = 0) and its monodromy matrix."""
    T = TWO_PI / p["omega"]
    M = np.eye(2)
    for k in range(n):
        y = flow(p, k * T, (k + 1) * T, np.r_[z, 1.0, 0.0, 0.0, 1.0])
        z = y[:2]
        M = np.array([[y[2], y[4]], [y[3], y[5]]]) @ M
    return z, M


def periodic_orbit(p, z, n, iters=30):
    """Newton on P^n(z) = z; returns (z*, monodromy, residual)."""
    for _ in range(iters):
        pz, M = return_map(p, z, n)
        dz = np.linalg.solve(M - np.eye(2), z - pz)
        z = z + dz
        if np.abs(dz).max() < 1e-12:
            break
    pz, M = return_map(p, z, n)
    return z, M, float(np.abs(pz - z).max())


def finite_time_exponent(p, z, periods, k0=0):
    """Benettin exponent over `periods` periods from z at t = k0 T (renormalised each period)."""
    T = TWO_PI / p["omega"]
    w = np.array([1.0, 1.0]) / math.sqrt(2)
    s = 0.0
    pts = []
    for k in range(k0, k0 + periods):
        y = flow(p, k * T, (k + 1) * T, np.r_[z, w, 0.0, 0.0])
        z, w = y[:2], y[2:4]
        nw = np.linalg.norm(w)
        s += math.log(nw)
        w = w / nw
        pts.append(z)
    return s / (periods * T), np.array(pts)


# ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def fmu(fmu_path):
    return str(fmu_path)


@pytest.fixture(scope="module")
def coarse(fmu):
    """Coarse sweeps of both loads through the package (fixed IC (0,0), two processes)."""
    out = {}
    for load, params, xis in (("light", LIGHT, [0.05, 0.16, 0.2]),
                              ("heavy", HEAVY, [0.021, 0.032, 0.16])):
        res = sweep(fmu, params, "xi", xis, transient=2000, keep=256, workers=2, progress=False)
        out[load] = {round(r["xi"], 6): r for r in res["records"]}
    return out


EXPECTED = [("light", 0.16, "P2"), ("light", 0.2, "P2"), ("heavy", 0.021, "P1"),
            ("heavy", 0.032, "P3"), ("heavy", 0.16, "P1")]


@pytest.mark.parametrize("load,xi,cls", EXPECTED)
def test_periodic_classes_agree_with_independent_integrator(coarse, load, xi, cls):
    rec = coarse[load][xi]
    assert rec["class"] == cls
    n = rec["period"]
    p = dict(LIGHT if load == "light" else HEAVY, xi=xi, phi=0.0)
    z0 = np.array(rec["poincare"][-1])
    z, M, res = periodic_orbit(p, z0, n)
    assert res < 1e-10
    # the FMU's point is the exact periodic point up to the RK4 error of h = T/200
    assert np.abs(z - z0).max() < 1e-5
    mu = np.abs(np.linalg.eigvals(M))
    assert mu.max() < 1.0                                   # attracting
    # the reference orbit is not of a smaller period dividing n
    orbit = [z]
    for _ in range(n - 1):
        orbit.append(return_map(p, orbit[-1], 1)[0])
    orbit = np.array(orbit)
    for d in range(1, n):
        if n % d == 0:
            assert np.abs(orbit[d:] - orbit[:-d]).max() > 1e-3
    # all the FMU's kept points lie on this orbit
    kept = np.array(rec["poincare"])
    dist = np.abs(kept[:, None, :] - orbit[None, :, :]).max(axis=2).min(axis=1)
    assert dist.max() < 1e-5


def test_chaos_agrees_with_independent_integrator(coarse, fmu):
    rec = coarse["light"][0.05]
    assert rec["class"] == "chaos"
    assert rec["lyapunov"] > 0.03
    p = dict(LIGHT, xi=0.05, phi=0.0)
    # start the reference on the FMU's attractor (last kept point, t = 2256 T)
    lam, pts = finite_time_exponent(p, np.array(rec["poincare"][-1]), 150, k0=2256)
    assert lam > 0.03                                       # clearly positive here too
    d = [np.abs(pts[n:] - pts[:-n]).max() for n in range(1, 65) if len(pts) - n >= 4]
    assert min(d) > 1e-2                                    # no period up to 64


@pytest.mark.parametrize("params,xi,real_multipliers", [
    (LIGHT, 0.2, True), (LIGHT, 0.11, True), (HEAVY, 0.16, False), (HEAVY, 0.032, False)])
def test_lyapunov_output_equals_floquet_exponent(fmu, params, xi, real_multipliers):
    """The FMU's own running output (lyapunovStart after the transient) against
    log(max |mu|) / (n T) from the reference monodromy matrix of the converged orbit."""
    gp = get_driver(fmu)
    gp.start(dict(params, xi=xi))
    run = gp.periods(2000)
    rec = analyse(run, 1500, 500)
    n = rec["period"]
    assert n is not None
    T = gp.T
    gp.fmu.setReal([gp.vr["lyapunovStart"]], [gp.time])      # tunable: restart the estimate
    gp.periods(400)
    lam_fmu = gp.fmu.getReal([gp.vr["lyapunov"]])[0]
    p = dict(params, xi=xi, phi=0.0)
    z, M, res = periodic_orbit(p, np.array(rec["poincare"][-1]), n)
    mu = np.linalg.eigvals(M)
    lam_ref = math.log(np.abs(mu).max()) / (n * T)
    assert (abs(mu.imag).max() < 1e-12) == real_multipliers
    if real_multipliers:
        # the tangent aligns with the dominant direction: agreement to RK4 accuracy
        assert lam_fmu == pytest.approx(lam_ref, abs=2e-5)
    else:
        # complex pair: both exponents are -xi; the finite window leaves a small oscillation
        assert lam_ref == pytest.approx(-xi, abs=1e-9)
        assert lam_fmu == pytest.approx(lam_ref, abs=1e-3)
    # the package's windowed exponent from the same output agrees as well
    assert rec["lyapunov"] == pytest.approx(lam_ref, abs=1e-3)


def test_dense_samples_are_on_the_period_grid(fmu):
    gp = get_driver(fmu)
    gp.start(dict(HEAVY, xi=0.032))
    a = gp.periods(20).xv
    gp.start(dict(HEAVY, xi=0.032))
    d = gp.dense(20, 64)
    m = d["samples_per_period"]
    assert 200 % m == 0 and m <= 64
    b = np.c_[d["x"][m - 1::m], d["v"][m - 1::m]]
    assert np.array_equal(a, b)                      # grid points: bit for bit
    assert set(np.unique(d["contact"])) <= {-1, 0, 1}


@pytest.mark.parametrize("which", ["single", "ensemble"])
def test_dense_x_v_alone_are_the_same_samples(fmu, which):
    """Sampling x and v alone (one read per sample, what the reproduction's four-panel runs
    take) gives the samples and the Poincaré record of the full sampling bit for bit, and only
    those channels."""
    from gearpair.driver import InputError

    gp = get_driver(fmu if which == "single" else ENSEMBLE)
    runs = []
    for channels in (("x", "v", "a", "meshForce", "contact"), ("x", "v")):
        gp.start(dict(LIGHT, xi=0.05))
        gp.periods(30)
        runs.append(gp.dense(12, 64, channels))
    full, xv = runs
    assert sorted(xv) == ["run", "samples_per_period", "t", "v", "x"]
    for k in ("t", "x", "v"):
        assert full[k].tobytes() == xv[k].tobytes()
    for k in ("t", "xv", "S"):
        assert getattr(full["run"], k).tobytes() == getattr(xv["run"], k).tobytes()
    assert np.ptp(xv["x"]) > 0.1
    with pytest.raises(InputError, match="unknown dense channels"):
        gp.dense(1, 64, ("x", "force"))


def test_continuation_carries_state_and_matches_fresh_runs(fmu):
    xis = np.linspace(0.15, 0.2, 6)
    res = sweep(fmu, LIGHT, "xi", xis, mode="updown", transient=1000, keep=128,
                transient_cont=300, workers=2, progress=False)
    up = [r for r in res["records"] if r["mode"] == "up"]
    down = [r for r in res["records"] if r["mode"] == "down"]
    assert [r["xi"] for r in up] == sorted(r["xi"] for r in up)
    assert [r["xi"] for r in down] == sorted((r["xi"] for r in down), reverse=True)
    for branch in (up, down):
        for prev, nxt in zip(branch, branch[1:]):
            # the new value starts from the last state of the previous one
            assert nxt["initial_condition"] == pytest.approx(prev["poincare"][-1], abs=1e-12)
        assert all(r["class"] == "P2" for r in branch)
    fresh = sweep(fmu, LIGHT, "xi", xis, transient=1000, keep=128, workers=1, progress=False)
    for r, f in zip(up, fresh["records"]):
        # the same P2 attractor (its two points possibly in the other order)
        a, b = np.array(r["poincare"][-2:]), np.array(f["poincare"][-2:])
        assert min(np.abs(a - b).max(), np.abs(a - b[::-1]).max()) < 1e-8


def test_parallel_equals_serial(fmu):
    xis = [0.03, 0.06, 0.09, 0.12]
    kw = dict(transient=300, keep=64, progress=False)
    a = sweep(fmu, LIGHT, "xi", xis, workers=1, **kw)["records"]
    b = sweep(fmu, LIGHT, "xi", xis, workers=2, chunks_per_worker=2, **kw)["records"]
    assert [r["poincare"] for r in a] == [r["poincare"] for r in b]
    assert [r["lyapunov"] for r in a] == [r["lyapunov"] for r in b]


def test_several_initial_conditions(fmu):
    ics = [(x, v) for x in (-2.0, 0.0, 2.0) for v in (-2.0, 2.0)]
    res = sweep(fmu, HEAVY, "xi", [0.032], mode="ics", ics=ics, transient=2000, keep=128,
                workers=2, progress=False)
    recs = res["records"]
    assert [tuple(r["initial_condition"]) for r in recs] == ics
    assert all(r["mode"] == "ics" for r in recs)
    assert {r["class"] for r in recs} <= {"P1", "P3", "P6"}


def test_driver_refuses_unknown_parameters(fmu):
    gp = get_driver(fmu)
    with pytest.raises(ValueError):
        gp.start({"zeta": 0.1})
    gp.start(dict(LIGHT, xi=0.1))
    with pytest.raises(ValueError):
        gp.set("omega", 2.0)                       # fixed: not settable in step mode


def test_driver_context_manager(fmu):
    with open_driver(fmu) as gp:
        gp.start(dict(HEAVY, xi=0.16), x0=0.3, v0=-0.1)
        assert gp.state() == pytest.approx((0.3, -0.1))
        r = gp.periods(3)
        assert r.t == pytest.approx([gp.T, 2 * gp.T, 3 * gp.T])


def test_fmu_messages_reach_their_own_driver_after_another_is_closed(fmu_path):
    """fmpy's native logger proxy keeps one Python logger for the whole process: the FMU's
    messages must still reach the driver whose instance logged them, also after a second
    driver was made and closed (before, its freed logger stayed behind in the proxy: messages
    were lost or crashed the process)."""
    import gc

    from gearpair.driver import FMUError

    first = open_driver(str(fmu_path))
    first.start(dict(LIGHT, xi=0.1))
    with open_driver(str(fmu_path)) as second:
        with pytest.raises(FMUError, match="xi = -0.2 is below its minimum 0"):
            second.start(dict(LIGHT, xi=-0.2))
    gc.collect()
    for _ in range(3):
        with pytest.raises(FMUError, match="xi = -0.1 is below its minimum 0"):
            first.start(dict(LIGHT, xi=-0.1))
    assert all("-0.2" not in m for _, _, m in first.log)
    first.close()
