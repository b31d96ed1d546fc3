"""The GearPair FMU under several importers: fmpy, libcosim (libcosimpy), Ecos (ecospy), and the
static checks of ``fmutool -check`` (fmu-manipulation-toolbox) (issue 2).

All importers run the same case with the same communication step (1.0, off the sub-step grid, so
that partial sub-steps are exercised too) and must produce the same x, v and lyapunov at every
communication point, to 1e-12. The fmpy run is also checked against the reference integrator.
If an importer cannot run here the test fails and says why; it is never skipped.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

import reference as ref
from conftest import BASE_PARAMS

#: the case run by every importer (light-load period-2 regime, non-default start state)
PARAMS: dict[str, float | int | bool] = {**BASE_PARAMS, "xi": 0.16, "Fh": 0.3,
                                         "stepsPerPeriod": 200, "locateContacts": True,
                                         "lyapunovStart": 10.0, "x": 0.1, "v": -0.2}
DT = 1.0
N_STEPS = 60
OUTPUTS = ("x", "v", "lyapunov")
TOL = 1e-12


def _fmpy_simulate(fmu_path: Path) -> np.ndarray:
    res = simulate_fmu(str(fmu_path), start_time=0.0, stop_time=N_STEPS * DT, output_interval=DT,
                       start_values=dict(PARAMS), output=list(OUTPUTS))
    assert len(res) == N_STEPS + 1
    return np.column_stack([res[name][1:] for name in OUTPUTS])


def _libcosim(fmu_path: Path) -> np.ndarray:
    try:
        from libcosimpy._internal import get_last_error_message
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy.CosimSlave import CosimLocalSlave
    except OSError as e:  # the native libcosimc could not be loaded
        pytest.fail(f"libcosimpy cannot load its native library libcosimc: {e}", pytrace=False)
    log_output_level(CosimLogLevel.WARNING)
    step_ns = int(round(DT * 1e9))  # libcosim counts time in integer nanoseconds
    execution = CosimExecution.from_step_size(step_ns)
    slave = CosimLocalSlave(fmu_path=str(fmu_path), instance_name="gear")
    index = execution.add_local_slave(slave)
    assert index >= 0, f"libcosim could not load the FMU: {get_last_error_message()}"
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    for name, value in PARAMS.items():
        if isinstance(value, bool):
            ok = execution.boolean_initial_value(index, refs[name], value)
        elif isinstance(value, int):
            ok = execution.integer_initial_value(index, refs[name], value)
        else:
            ok = execution.real_initial_value(index, refs[name], float(value))
        assert ok, f"libcosim refused the initial value {name}={value}: {get_last_error_message()}"
    observer = CosimObserver.create_last_value()
    assert execution.add_observer(observer)
    rows = []
    for k in range(N_STEPS):
        assert execution.step(), f"libcosim step {k} failed: {get_last_error_message()}"
        rows.append(observer.last_real_values(index, [refs[n] for n in OUTPUTS]))
    assert execution.status().current_time == N_STEPS * step_ns
    del observer, execution, slave
    return np.asarray(rows)


def _ecos(fmu_path: Path) -> np.ndarray:
    try:
        from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure
    except OSError as e:  # the native libecosc could not be loaded
        pytest.fail(
            f"ecospy cannot load its native library libecosc.so: {e}. It needs Intel TBB: on "
            "Debian/Ubuntu `apt-get install -y libtbb12`.", pytrace=False)
    EcosLib.set_log_level("warn")
    structure = EcosSimulationStructure()
    structure.add_model("gear", str(fmu_path))
    assert structure.add_parameter_set("init", {f"gear::{k}": v for k, v in PARAMS.items()}), \
        EcosLib.get_last_error()
    sim = EcosSimulation(structure=structure, step_size=DT)
    try:
        assert sim.init(0.0, "init"), f"Ecos init failed: {EcosLib.get_last_error()}"
        rows = []
        for k in range(N_STEPS):
            t = sim.step(1)
            assert t == pytest.approx(DT * (k + 1), abs=1e-12)
            rows.append([sim.get_real(f"gear::{n}") for n in OUTPUTS])
        sim.terminate()
    finally:
        sim.free()
        structure.free()
    return np.asarray(rows)


@pytest.fixture(scope="module")
def fmpy_rows(fmu_path: Path, unzipdir: Path, model_description) -> np.ndarray:
    """The fmpy FMU2Slave run, shared by the comparisons."""
    from conftest import GearPair
    gp = GearPair(unzipdir, model_description, name="fmpy")
    try:
        gp.initialize(**PARAMS)
        rows = []
        for k in range(N_STEPS):
            gp.do_step(DT * (k + 1) - DT * k, DT * k)
            rows.append(gp.get_many(list(OUTPUTS)))
    finally:
        gp.free()
    return np.asarray(rows)


def _compare(name: str, rows: np.ndarray, expected: np.ndarray) -> None:
    assert rows.shape == expected.shape, f"{name}: shape {rows.shape} != {expected.shape}"
    diff = np.abs(rows - expected).max(axis=0)
    print(f"{name}: max |diff| vs fmpy FMU2Slave (x, v, lyapunov) = {diff}")
    assert np.all(diff <= TOL), f"{name} differs from fmpy: {dict(zip(OUTPUTS, diff))}"


def test_importer_fmpy_matches_reference(fmpy_rows: np.ndarray) -> None:
    """The fmpy run (off-grid communication points) agrees with the reference integrator."""
    p = ref.Params(**{k: float(PARAMS[k]) for k in ("xi", "eps", "b", "Fm", "Fh", "omega", "phi")})
    times = [DT * k for k in range(N_STEPS + 1)]
    r = ref.sample(p, float(PARAMS["x"]), float(PARAMS["v"]), times)
    assert np.max(np.abs(fmpy_rows[:, 0] - r[1:, 0])) < 1e-6
    assert np.max(np.abs(fmpy_rows[:, 1] - r[1:, 1])) < 1e-6


def test_importer_fmpy_simulate_fmu(fmu_path: Path, fmpy_rows: np.ndarray) -> None:
    """fmpy.simulate_fmu gives the FMU2Slave results."""
    _compare("fmpy simulate_fmu", _fmpy_simulate(fmu_path), fmpy_rows)


def test_importer_libcosim(fmu_path: Path, fmpy_rows: np.ndarray) -> None:
    """libcosim (libcosimpy) gives the same results at the communication points."""
    _compare("libcosim", _libcosim(fmu_path), fmpy_rows)


def test_importer_ecos(fmu_path: Path, fmpy_rows: np.ndarray) -> None:
    """Ecos (ecospy) gives the same results at the communication points."""
    _compare("ecos", _ecos(fmu_path), fmpy_rows)


@pytest.mark.parametrize("model", ["GearPair", "GearPairTorsional", "Motor", "Shaft", "Load"])
def test_importer_fmutool_check(fmu_path: Path, model: str) -> None:
    """``fmutool -input <model>.fmu -check`` passes with no error or warning, for every FMU the
    library serves (they sit beside GearPair.fmu)."""
    fmutool = Path(sys.executable).parent / "fmutool"
    assert fmutool.is_file(), f"{fmutool} not found: install fmu-manipulation-toolbox in the venv"
    path = fmu_path.parent / f"{model}.fmu"
    assert path.is_file(), f"{path} missing: run ./scripts/build-fmu"
    proc = subprocess.run([str(fmutool), "-input", str(path), "-check"],
                          capture_output=True, text=True, timeout=120)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    bad = [ln for ln in out.splitlines()
           if ln.split("|")[0].strip() in ("WARNING", "ERROR", "CRITICAL", "FATAL")]
    assert not bad, out
    assert "compliant with FMI-2.0" in out, out
    assert "No semantic error" in out, out
