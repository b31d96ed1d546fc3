"""GearPairTorsional coupled with Motor under three masters (issue 6).

The system (``scripts/drivetrain``)::

    motor.torque -> gear.T1,   gear.omega1 -> motor.speed,   load -> gear.T2

runs under the fmpy Jacobi master of ``drivetrain.master``, under libcosim (libcosimpy) and under
Ecos (ecospy). The coupling schemes are the same (libcosim's ``fixed_step_algorithm``: Jacobi, the
inputs of step k+1 are the outputs read after step k, the first step's inputs are the outputs
after initialisation), so the speeds at the communication points must agree to 1e-9 relative --
libcosim and the fmpy master compute the communication points alike and agree bit for bit; Ecos
keeps time as a running sum, which moves its communication points by ~1e-15 s.

Then the physics of the start-up: the speeds rise and settle where the motor torque balances the
load through the ratio, with omega1/omega2 = rb2/rb1.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))

from drivetrain import DrivetrainCase, JacobiMaster, Result, ecos_run, libcosim_run  # noqa: E402  # noqa: E402
from drivetrain.system import GEAR, MOTOR, fmu_path  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SPEEDS = (f"{GEAR}.omega1", f"{GEAR}.omega2")
RECORD = (*SPEEDS, f"{GEAR}.theta1", f"{GEAR}.theta2", f"{GEAR}.meshForce", f"{GEAR}.contact",
          f"{GEAR}.T1", f"{GEAR}.T2", f"{MOTOR}.torque", f"{MOTOR}.speed")
#: ports whose recorded values mean the same in every master (Ecos re-reads inputs and
#: feedthrough outputs after its post-step transfer, so T1, T2, torque and speed are excluded)
COMMON = RECORD[:6]
TOL = 1e-9

CASES: dict[str, DrivetrainCase] = {
    # the example's start-up from rest with the torque ramp, long enough to settle (8 tau)
    "ramp_constant_load": DrivetrainCase(step_size=1e-4, duration=0.4),
    # a running start without ramp: the first step's T1 is the motor torque at omega1(t_0)
    "running_start": DrivetrainCase(
        gear={"omega1": 300.0, "omega2": 150.0},
        motor={"stallTorque": 80.0, "noLoadSpeed": 1000.0, "rampTime": 0.0},
        step_size=1e-4, duration=0.05),
    # a fan-like load evaluated between the steps
    "ramp_quadratic_load": DrivetrainCase(load="quadratic", step_size=1e-4, duration=0.2),
}


def require_fmus() -> None:
    """Fail (never skip) when the FMUs have not been built."""
    for model in ("GearPairTorsional", "Motor"):
        if not fmu_path(model).is_file():
            pytest.fail(f"{fmu_path(model)} does not exist. Build it with ./scripts/build-fmu "
                        "(from the repository root), then run the tests again.", pytrace=False)


def _load(case: DrivetrainCase) -> tuple[str, str, Callable[[float], float]] | None:
    """The speed-dependent load as (source, target, law) for libcosim and Ecos."""
    return None if case.load == "constant" else (f"{GEAR}.omega2", f"{GEAR}.T2",
                                                 case.load_law())


@pytest.fixture(scope="module", params=list(CASES))
def case_name(request: pytest.FixtureRequest) -> str:
    """Each case in turn."""
    return request.param


_RUNS: dict[tuple[str, str], Result] = {}


def run(name: str, master: str) -> Result:
    """The case under a master, run once per test session."""
    require_fmus()
    if (name, master) not in _RUNS:
        case = CASES[name]
        if master == "fmpy":
            with JacobiMaster(case.models(), case.step_size, case.start_values(),
                              case.connections(), case.functions(), RECORD) as m:
                _RUNS[name, master] = m.run(case.n_steps)
        elif master == "libcosim":
            try:
                _RUNS[name, master] = libcosim_run.run(
                    case.models(), case.step_size, case.n_steps, case.start_values(),
                    case.connections(), RECORD, load=_load(case))
            except libcosim_run.LibcosimUnavailable as e:
                pytest.fail(str(e), pytrace=False)
        else:
            try:
                _RUNS[name, master] = ecos_run.run(
                    case.models(), case.step_size, case.n_steps, case.start_values(),
                    case.connections(), RECORD, integer_ports=[f"{GEAR}.contact"],
                    load=_load(case))
            except ecos_run.EcosUnavailable as e:
                pytest.fail(str(e), pytrace=False)
    return _RUNS[name, master]


def relative_difference(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| / max(|b|, 1e-3 max|b|): relative, with a floor where b crosses zero."""
    floor = 1e-3 * max(float(np.max(np.abs(b))), 1e-300)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), floor)))


@pytest.mark.parametrize("master", ["libcosim", "ecos"])
def test_masters_agree_on_the_speeds(case_name: str, master: str) -> None:
    """libcosim and Ecos give the fmpy master's speeds (and angles, mesh force, contact) at
    every communication point to 1e-9 relative; libcosim bit for bit."""
    reference = run(case_name, "fmpy")
    other = run(case_name, master)
    n = CASES[case_name].n_steps
    assert len(other.time) == n
    assert np.allclose(other.time, reference.time[1:], rtol=0, atol=1e-12)
    worst = {}
    for port in COMMON:
        worst[port] = relative_difference(other[port], reference[port][1:])
    print(f"{case_name}: {master} vs fmpy master, largest relative difference "
          + ", ".join(f"{p.split('.')[1]} {d:.2e}" for p, d in worst.items()))
    for port in (*SPEEDS, f"{GEAR}.theta1", f"{GEAR}.theta2"):
        assert worst[port] <= TOL, (port, worst[port])
    assert np.array_equal(other[f"{GEAR}.contact"], reference[f"{GEAR}.contact"][1:])
    # The mesh force is k f(delta) + ch delta', delta a small difference of large angles: when
    # Ecos's running-sum time drifts off the sub-step grid by ~1e-15 s, the FMU integrates to
    # that time exactly, and the force (rate ~1e8 N/s near the resonance) moves by ~1e-7 N.
    force = f"{GEAR}.meshForce"
    force_scale = float(np.max(np.abs(reference[force])))
    force_diff = float(np.max(np.abs(other[force] - reference[force][1:]))) / force_scale
    print(f"{case_name}: {master} mesh force difference {force_diff:.2e} of max |F|")
    assert force_diff <= (TOL if master == "libcosim" else 1e-8), force_diff
    if master == "libcosim":
        # same communication points, same coupling: identical numbers, the inputs included
        for port in RECORD:
            assert np.array_equal(other[port], reference[port][1:]), port


def test_coupling_is_libcosims_jacobi_scheme(case_name: str) -> None:
    """The torque on the pinion during step k (t_{k-1} -> t_k) is the motor's torque at
    t_{k-1} evaluated with the speed of one communication point earlier, omega1(t_{k-2}),
    and omega1(t_0) for the first two steps: libcosim's order of get / transfer / set."""
    case = CASES[case_name]
    r = run(case_name, "fmpy")
    s, n, ramp_time = (case.motor_value(k) for k in ("stallTorque", "noLoadSpeed", "rampTime"))
    t, w1 = r.time, r[f"{GEAR}.omega1"]
    for k in range(1, len(t)):
        elapsed = t[k - 1] - t[0]
        ramp = min(1.0, elapsed / ramp_time) if ramp_time > 0 else 1.0
        expected = ramp * s * (1.0 - w1[max(k - 2, 0)] / n)
        assert r[f"{GEAR}.T1"][k] == pytest.approx(expected, rel=1e-13, abs=1e-12), k
        assert r[f"{MOTOR}.speed"][k] == w1[k - 1], k
    if case.load == "constant":
        assert np.all(r[f"{GEAR}.T2"] == case.load_torque)
    else:
        law = case.load_law()
        w2 = r[f"{GEAR}.omega2"]
        for k in range(1, len(t)):
            assert r[f"{GEAR}.T2"][k] == law(w2[k - 1]), k


def test_startup_rises_and_settles_at_the_torque_balance() -> None:
    """Start-up under a constant 40 N.m load: after the ramp the speeds rise monotonically (in
    the mean), and settle where stallTorque (1 - omega1/noLoadSpeed) = T2 rb1/rb2, with
    omega1/omega2 = rb2/rb1."""
    case = CASES["ramp_constant_load"]
    r = run("ramp_constant_load", "fmpy")
    w1, w2 = r[f"{GEAR}.omega1"], r[f"{GEAR}.omega2"]
    steady1, steady2 = case.steady_state()
    assert (steady1, steady2) == pytest.approx((750.0, 375.0))
    # the load turns the drive backwards until the ramped torque exceeds T2 rb1/rb2
    crossover = 0.01 * (case.load_torque / case.ratio) / case.motor_value("stallTorque")
    assert w1.min() < 0 and r.time[np.argmin(w1)] < 2 * crossover + 0.001
    # rising: means over successive 20 ms windows increase once the drive moves forward
    window = round(0.02 / case.step_size)
    means = w1[: len(w1) // window * window].reshape(-1, window).mean(axis=1)
    assert np.all(np.diff(means[1:]) > -1e-3 * steady1), means
    # settled: the last 10 % (t > 7 tau)
    tail = slice(int(0.9 * len(w1)), None)
    mean1, mean2 = float(np.mean(w1[tail])), float(np.mean(w2[tail]))
    torque = float(np.mean(r[f"{GEAR}.T1"][tail]))
    print(f"settled: omega1 {mean1:.3f} (predicted {steady1:.3f}), omega2 {mean2:.3f} "
          f"(predicted {steady2:.3f}), ratio {mean1 / mean2:.6f} (rb2/rb1 {case.ratio}), "
          f"motor torque {torque:.4f} N.m vs load at the pinion {case.load_torque / case.ratio}")
    assert mean1 == pytest.approx(steady1, rel=2e-3)
    assert mean2 == pytest.approx(steady2, rel=2e-3)
    assert mean1 / mean2 == pytest.approx(case.ratio, rel=1e-4)
    assert torque == pytest.approx(case.load_torque / case.ratio, rel=5e-3)
    # the load closes the backlash (5 um at rest, delta(0) = 0) on the drive flanks within
    # sqrt(2 (backlash/2) I2 / (rb2 T2)) = 0.18 ms
    contact = r[f"{GEAR}.contact"]
    first = int(np.argmax(contact != 0))
    assert contact[0] == 0 and contact[first] == 1 and r.time[first] <= 3e-4


def test_quadratic_load_settles_at_its_balance() -> None:
    """The fan-like load settles at the root of stallTorque (1 - w/n) = T2(w/ratio)/ratio."""
    case = CASES["ramp_quadratic_load"]
    r = run("ramp_quadratic_load", "fmpy")
    w1 = r[f"{GEAR}.omega1"]
    steady1, _ = case.steady_state()
    tail = slice(int(0.9 * len(w1)), None)
    assert np.mean(w1[tail]) == pytest.approx(steady1, rel=5e-3)
    assert w1.min() >= -1e-9  # no load at rest: no roll-back


def test_example_writes_png_and_csv(tmp_path: Path) -> None:
    """``gearpair drivetrain startup`` end to end (short run): a PNG, a CSV with a header and
    one row per communication point, the result envelope with the same values; also under
    libcosim through the alias ``python -m drivetrain.example``."""
    require_fmus()
    env = dict(os.environ, PYTHONPATH=str(ROOT / "scripts"))
    png, csv, out = tmp_path / "startup.png", tmp_path / "startup.csv", tmp_path / "s.json"
    proc = subprocess.run([sys.executable, "-m", "gearpair", "drivetrain", "startup",
                           "--duration", "0.03", "--png", str(png), "--csv", str(csv), "-o",
                           str(out)], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "wrote" in proc.stdout and "omega1_end" in proc.stdout, proc.stdout
    with open(png, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size > 20_000
    header = csv.read_text().splitlines()[0].split(",")
    assert header[0] == "time" and "gear.omega1" in header and "gear.contact" in header
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert data.shape == (round(0.03 / 2e-5) + 1, len(header))
    assert data[0, 0] == 0.0 and data[-1, 0] == pytest.approx(0.03)
    result = json.loads(out.read_text())
    assert result["meta"]["study"] == "drivetrain startup"
    assert set(result["meta"]["fmus"]) == {GEAR, MOTOR}
    assert len(result["records"]) == len(data)
    assert [r["gear.omega1"] for r in result["records"]] == list(data[:, header.index(
        "gear.omega1")])
    png2, csv2 = tmp_path / "lc.png", tmp_path / "lc.csv"
    proc = subprocess.run([sys.executable, "-m", "drivetrain.example", "--duration", "0.01",
                           "--master", "libcosim", "--load", "quadratic", "--png", str(png2),
                           "--csv", str(csv2)], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert png2.stat().st_size > 20_000 and csv2.is_file()
