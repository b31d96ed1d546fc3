"""The GearPair FMU through fmpy: validation, simulate_fmu, and the FMU2Slave API (issue 2).

Covers: the variable contract of the variable table (docs/FMU.md), ``fmpy.validate_fmu``,
``simulate_fmu`` with start values and an output list, set/get, reset, FMU state get/set and
(de)serialization (also restored in another process), two instances at once (interleaved and in
threads), grid invariance of the communication step, off-grid communication points,
continuation sweeps, and refusal of bad inputs with fmi2Error while the instance keeps its
values.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

import reference as ref
from conftest import BASE_PARAMS, GearPair, run_periods

T = 2.0 * math.pi
FMI2_ERROR = 3

#: the README's variable table: name -> (causality, variability, type, start, initial)
CONTRACT: dict[str, tuple[str, str, str, object, str | None]] = {
    "xi": ("parameter", "tunable", "Real", 0.05, None),
    "eps": ("parameter", "tunable", "Real", 0.1, None),
    "b": ("parameter", "tunable", "Real", 0.5, None),
    "Fm": ("parameter", "tunable", "Real", 0.1, None),
    "Fh": ("parameter", "tunable", "Real", 0.3, None),
    "omega": ("parameter", "fixed", "Real", 1.0, None),
    "phi": ("parameter", "fixed", "Real", 0.0, None),
    "stepsPerPeriod": ("parameter", "fixed", "Integer", 200, None),
    "lyapunovStart": ("parameter", "tunable", "Real", 0.0, None),
    "locateContacts": ("parameter", "fixed", "Boolean", True, None),
    "Fext": ("input", "continuous", "Real", 0.0, None),
    "x": ("output", "continuous", "Real", 0.0, "exact"),
    "v": ("output", "continuous", "Real", 0.0, "exact"),
    "a": ("output", "continuous", "Real", None, "calculated"),
    "meshForce": ("output", "continuous", "Real", None, "calculated"),
    "contact": ("output", "discrete", "Integer", None, "calculated"),
    "lyapunov": ("output", "continuous", "Real", None, "calculated"),
}

#: a non-default light-load case used by the API tests
CASE: dict[str, float] = {**BASE_PARAMS, "xi": 0.13, "Fh": 0.3}


def _parse_start(var_type: str, text: str) -> object:
    if var_type == "Real":
        return float(text)
    if var_type == "Integer":
        return int(text)
    return text.strip().lower() in ("true", "1")


def test_variables_follow_the_contract(model_description) -> None:
    """Names, causality, variability, type, start and initial as docs/FMU.md's table says."""
    md = model_description
    assert md.fmiVersion == "2.0"
    assert md.coSimulation is not None and md.coSimulation.modelIdentifier == "GearPair"
    found = {v.name: v for v in md.modelVariables}
    missing = set(CONTRACT) - set(found)
    assert not missing, f"variables missing from modelDescription.xml: {sorted(missing)}"
    for name, (causality, variability, vtype, start, initial) in CONTRACT.items():
        v = found[name]
        assert (v.causality, v.variability, v.type) == (causality, variability, vtype), name
        if start is None:
            assert v.start is None, f"{name} must not have a start value"
        else:
            assert v.start is not None, f"{name} needs a start value"
            assert _parse_start(vtype, v.start) == start, name
        if initial == "exact":
            assert v.initial == "exact", f"{name} must be declared initial=\"exact\""
        elif initial == "calculated":
            assert v.initial in (None, "calculated"), name
    outputs = {u.variable.name for u in md.outputs}
    declared_outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    assert outputs == declared_outputs, "ModelStructure/Outputs must list every output"
    # FMI 2.0 §2.2.8: calculated outputs, and the Model Exchange states and derivatives that are
    # calculated at initialization (der(x), der(v), the tangent vector and its derivatives).
    initial_unknowns = {u.variable.name for u in md.initialUnknowns}
    derivatives = [u.variable for u in md.derivatives]
    expected_iu = {v.name for v in md.modelVariables
                   if (v.causality == "output" and v.initial in (None, "approx", "calculated"))
                   or v.causality == "calculatedParameter"}
    expected_iu |= {v.name for d in derivatives for v in (d, d.derivative)
                    if v.initial in ("approx", "calculated")}
    assert initial_unknowns == expected_iu
    assert [d.derivative.name for d in derivatives] == ["x", "v", "tangentX", "tangentV"]


def test_capability_flags(model_description) -> None:
    """The capabilities the issue requires are declared."""
    cs = model_description.coSimulation
    assert cs.canHandleVariableCommunicationStepSize
    assert cs.canGetAndSetFMUstate
    assert cs.canSerializeFMUstate


def test_validate_fmu_reports_no_problem(fmu_path: Path) -> None:
    """fmpy.validate_fmu finds nothing wrong."""
    problems = validate_fmu(str(fmu_path))
    assert problems == [], "\n".join(problems)


def test_simulate_fmu_with_start_values_and_outputs(fmu_path: Path, make_gearpair) -> None:
    """simulate_fmu runs, records the requested outputs, and matches FMU2Slave bit for bit."""
    names = ["x", "v", "a", "meshForce", "contact", "lyapunov"]
    start = {"xi": 0.16, "Fh": 0.3, "x": 0.1, "v": -0.05, "stepsPerPeriod": 200,
             "locateContacts": True}
    n = 20
    res = simulate_fmu(str(fmu_path), start_time=0.0, stop_time=n * T, output_interval=T,
                       start_values=start, output=names)
    assert set(res.dtype.names) == {"time", *names}
    assert len(res) == n + 1
    assert np.allclose(res["time"], np.arange(n + 1) * T, rtol=0, atol=1e-9)
    gp = make_gearpair()
    gp.initialize(**{**BASE_PARAMS, **start})
    mine = np.asarray(gp.step_periods(n))
    assert np.array_equal(res["x"], mine[:, 0]) and np.array_equal(res["v"], mine[:, 1])
    # and it is the right trajectory
    p = ref.Params(xi=0.16, Fh=0.3)
    r = ref.poincare(p, 0.1, -0.05, n)
    assert np.max(np.abs(res["x"] - r[:, 0])) < 1e-6


def test_simulate_fmu_with_input_Fext(fmu_path: Path) -> None:
    """Fext adds to Fm: Fm = 0.05 with Fext = 0.05 is the case Fm = 0.1."""
    n = 10
    common = {"xi": 0.16, "Fh": 0.3}
    a = simulate_fmu(str(fmu_path), stop_time=n * T, output_interval=T,
                     start_values={**common, "Fm": 0.05, "Fext": 0.05}, output=["x", "v"])
    b = simulate_fmu(str(fmu_path), stop_time=n * T, output_interval=T,
                     start_values={**common, "Fm": 0.1}, output=["x", "v"])
    assert np.max(np.abs(a["x"] - b["x"])) < 1e-12
    c = simulate_fmu(str(fmu_path), stop_time=n * T, output_interval=T,
                     start_values={**common, "Fm": 0.1, "Fext": 0.05}, output=["x"])
    assert np.max(np.abs(c["x"] - b["x"])) > 1e-3  # the input does act


def test_outputs_are_consistent_with_the_model(make_gearpair) -> None:
    """a, meshForce and contact agree with the model equation at each communication point."""
    p = ref.Params(xi=0.05, Fh=0.3, phi=0.7, omega=1.2)
    gp = make_gearpair()
    gp.initialize(xi=p.xi, eps=p.eps, b=p.b, Fm=p.Fm, Fh=p.Fh, omega=p.omega, phi=p.phi)
    dt = 0.37  # arbitrary, mostly off-grid communication points
    seen = set()
    for k in range(1, 120):
        t_prev, t_now = (k - 1) * dt, k * dt
        gp.do_step(t_now - t_prev, t_prev)
        x, v, a, fmesh = gp.get_many(["x", "v", "a", "meshForce"])
        contact = gp.get("contact")
        f = ref.clearance(x, p.b)
        stiff = 1.0 + p.eps * math.cos(p.omega * t_now)
        expect_mesh = stiff * f + 2 * p.xi * v
        expect_a = p.Fm + p.Fh * p.omega ** 2 * math.sin(p.omega * t_now + p.phi) - expect_mesh
        assert fmesh == pytest.approx(expect_mesh, abs=1e-12, rel=1e-12), k
        assert a == pytest.approx(expect_a, abs=1e-12, rel=1e-12), k
        expect_contact = 1 if x > p.b else (-1 if x < -p.b else 0)
        assert contact == expect_contact, (k, x)
        seen.add(contact)
    assert seen == {-1, 0, 1}, "the chaotic case should visit both contacts and separation"


def test_set_get_roundtrip(make_gearpair) -> None:
    """Values set are read back exactly, before and after initialization."""
    gp = make_gearpair()
    gp.slave.setupExperiment(startTime=0.0)
    values = {"xi": 0.123, "eps": 0.07, "b": 0.45, "Fm": 0.11, "Fh": 0.29, "omega": 1.1,
              "phi": 0.3, "stepsPerPeriod": 150, "lyapunovStart": 12.5,
              "locateContacts": False, "Fext": 0.01, "x": 0.2, "v": -0.3}
    gp.set(**values)
    assert gp.get_many(list(values)) == list(values.values())
    gp.slave.enterInitializationMode()
    gp.slave.exitInitializationMode()
    assert gp.get_many(list(values)) == list(values.values())
    gp.set(xi=0.2, Fh=0.25)
    assert gp.get("xi") == 0.2 and gp.get("Fh") == 0.25


def _enter_init(gp: GearPair) -> None:
    gp.slave.setupExperiment(startTime=0.0)
    gp.slave.enterInitializationMode()


def test_start_values_are_defaults(make_gearpair) -> None:
    """A new instance has the start values of the table (read in initialization mode)."""
    gp = make_gearpair()
    _enter_init(gp)
    for name, (_, _, _, start, _) in CONTRACT.items():
        if start is not None:
            assert gp.get(name) == start, name


def _trajectory(gp: GearPair, n: int) -> list[tuple[float, ...]]:
    """(x, v, lyapunov) after each of n one-period steps."""
    out = []
    for _ in range(n):
        x, v = gp.step_periods(1)[-1]
        out.append((x, v, gp.get("lyapunov")))
    return out


def test_reset_gives_a_fresh_instance(make_gearpair) -> None:
    """After fmi2Reset: start values again, and the same results as a new instance."""
    gp = make_gearpair()
    gp.initialize(**{**CASE, "xi": 0.05, "stepsPerPeriod": 120, "x": 0.3}, lyapunovStart=T)
    gp.step_periods(7)
    gp.slave.reset()
    _enter_init(gp)
    for name, (_, _, _, start, _) in CONTRACT.items():
        if start is not None:
            assert gp.get(name) == start, f"{name} not back to its start value after reset"
    gp.slave.reset()
    gp.initialize(**CASE, lyapunovStart=2 * T)
    after_reset = _trajectory(gp, 10)
    fresh = make_gearpair()
    fresh.initialize(**CASE, lyapunovStart=2 * T)
    assert _trajectory(fresh, 10) == after_reset


def test_get_set_fmu_state_reproduces_bit_for_bit(make_gearpair) -> None:
    """getFMUstate / setFMUstate, and serialize / deserialize: the same trajectory again."""
    gp = make_gearpair()
    gp.initialize(**CASE, lyapunovStart=2 * T)
    gp.step_periods(5)
    state = gp.slave.getFMUstate()
    t_saved = gp.t
    first = _trajectory(gp, 8)
    gp.slave.setFMUstate(state)
    gp.t = t_saved
    assert _trajectory(gp, 8) == first
    blob = gp.slave.serializeFMUstate(state)
    assert isinstance(blob, bytes) and len(blob) > 0
    restored = gp.slave.deSerializeFMUstate(blob)
    gp.slave.setFMUstate(restored)
    gp.t = t_saved
    assert _trajectory(gp, 8) == first
    gp.slave.freeFMUstate(restored)
    gp.slave.freeFMUstate(state)
    # the parameters are part of the state too
    gp.set(xi=0.2, Fh=0.25)
    gp.slave.setFMUstate(gp.slave.deSerializeFMUstate(blob))
    assert gp.get_many(["xi", "Fh"]) == [CASE["xi"], CASE["Fh"]]
    gp.t = t_saved
    assert _trajectory(gp, 8) == first


def test_state_restored_off_grid_into_instance_with_other_parameters(make_gearpair) -> None:
    """A state taken between grid points (after off-grid communication points), restored into
    an instance initialised with other (also fixed) parameters, brings its parameters along and
    continues bit for bit."""
    params = {**BASE_PARAMS, "omega": 1.1, "xi": 0.13, "Fh": 0.3, "stepsPerPeriod": 150,
              "lyapunovStart": 3.3}
    a = make_gearpair("a")
    a.initialize(**params)
    for k in range(39):
        a.do_step(0.5, 0.5 * k)
    blob = a.slave.serializeFMUstate(a.slave.getFMUstate())
    b = make_gearpair("b")
    b.initialize(**BASE_PARAMS)
    b.slave.setFMUstate(b.slave.deSerializeFMUstate(blob))
    names = ["xi", "omega", "stepsPerPeriod", "lyapunovStart"]
    assert b.get_many(names) == [params[n] for n in names]
    outs = ["x", "v", "a", "meshForce", "contact", "lyapunov"]
    for k in range(39, 80):
        a.do_step(0.5, 0.5 * k)
        b.do_step(0.5, 0.5 * k)
        assert a.get_many(outs) == b.get_many(outs), k


_CONTINUE_IN_SUBPROCESS = textwrap.dedent(
    """
    import json, sys
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave
    unzipdir, blob_file, t_saved, period, n = sys.argv[1:6]
    t_saved, period, n = float(t_saved), float(period), int(n)
    md = read_model_description(unzipdir, validate=False)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="other")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.setFMUstate(s.deSerializeFMUstate(open(blob_file, "rb").read()))
    out = []
    k0 = round(t_saved / period)
    for k in range(n):
        t_now, t_next = (k0 + k) * period, (k0 + k + 1) * period
        s.doStep(currentCommunicationPoint=t_now, communicationStepSize=t_next - t_now)
        x, v, lam, xi = s.getReal([vr["x"], vr["v"], vr["lyapunov"], vr["xi"]])
        out.append([x.hex(), v.hex(), lam.hex(), xi.hex()])
    s.terminate()
    s.freeInstance()
    print(json.dumps(out))
    """
)


def test_serialized_state_continues_in_another_process(make_gearpair, unzipdir: Path,
                                                       tmp_path: Path) -> None:
    """A state serialized here, restored in a fresh instance in another process (started with
    default parameters), continues bit for bit."""
    gp = make_gearpair()
    gp.initialize(**CASE, lyapunovStart=2 * T)
    gp.step_periods(6)
    state = gp.slave.getFMUstate()
    blob_file = tmp_path / "state.bin"
    blob_file.write_bytes(gp.slave.serializeFMUstate(state))
    here = [(x.hex(), v.hex(), lam.hex(), CASE["xi"].hex()) for x, v, lam in _trajectory(gp, 9)]
    proc = subprocess.run(
        [sys.executable, "-c", _CONTINUE_IN_SUBPROCESS, str(unzipdir), str(blob_file),
         repr(6 * T), repr(T), "9"],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, f"subprocess failed:\n{proc.stdout}\n{proc.stderr}"
    there = [tuple(r) for r in json.loads(proc.stdout.strip().splitlines()[-1])]
    assert there == here


_CORRUPT_BLOBS = textwrap.dedent(
    """
    import sys
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi1 import FMICallException
    unzipdir, blob_file = sys.argv[1:3]
    blob = open(blob_file, "rb").read()
    md = read_model_description(unzipdir, validate=False)
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="corrupt")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    bad = {
        "truncated": blob[: len(blob) // 2],
        "empty-ish": blob[:1],
        "bit flipped": blob[:-9] + bytes([blob[-9] ^ 0x10]) + blob[-8:],
        "first byte flipped": bytes([blob[0] ^ 0xFF]) + blob[1:],
        "garbage": bytes(range(256)) * (len(blob) // 256 + 1),
    }
    for name, b in bad.items():
        try:
            s.deSerializeFMUstate(b)
        except FMICallException as e:
            print(name, "refused", e.status)
        else:
            print(name, "ACCEPTED")
    s.terminate()
    s.freeInstance()
    """
)


def test_corrupted_serialized_state_is_refused(make_gearpair, unzipdir: Path,
                                               tmp_path: Path) -> None:
    """Truncated or altered blobs give fmi2Error, never a crash (run in a child process)."""
    gp = make_gearpair()
    gp.initialize(**CASE)
    gp.step_periods(3)
    blob_file = tmp_path / "state.bin"
    blob_file.write_bytes(gp.slave.serializeFMUstate(gp.slave.getFMUstate()))
    proc = subprocess.run([sys.executable, "-c", _CORRUPT_BLOBS, str(unzipdir), str(blob_file)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"child crashed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    lines = [ln for ln in proc.stdout.splitlines() if "refused" in ln or "ACCEPTED" in ln]
    assert len(lines) == 5, proc.stdout
    assert all(ln.endswith("refused 3") for ln in lines), proc.stdout


def test_two_instances_interleaved_equal_alone(make_gearpair) -> None:
    """Two instances stepped alternately give exactly what each gives alone."""
    p1 = {**CASE, "xi": 0.05}
    p2 = {**BASE_PARAMS, "xi": 0.1, "Fh": 0.1, "stepsPerPeriod": 160, "x": 0.4}
    a, b = make_gearpair("a"), make_gearpair("b")
    a.initialize(**p1, lyapunovStart=T)
    b.initialize(**p2, lyapunovStart=3 * T)
    ta, tb = [], []
    for _ in range(30):
        ta.append((*a.step_periods(1)[-1], a.get("lyapunov")))
        tb.append((*b.step_periods(1)[-1], b.get("lyapunov")))
    alone_a = make_gearpair("alone_a")
    alone_a.initialize(**p1, lyapunovStart=T)
    alone_b = make_gearpair("alone_b")
    alone_b.initialize(**p2, lyapunovStart=3 * T)
    assert _trajectory(alone_a, 30) == ta
    assert _trajectory(alone_b, 30) == tb


def test_instances_in_threads_equal_alone(make_gearpair) -> None:
    """Instances stepped concurrently in threads (ctypes releases the GIL) equal the serial run."""
    cases = [{**CASE, "xi": xi} for xi in (0.03, 0.05, 0.08, 0.12)]
    serial = [run_periods(make_gearpair, 300, per_call=1, **c) for c in cases]
    gps = [make_gearpair(f"thread{i}") for i in range(len(cases))]
    for gp, c in zip(gps, cases):
        gp.initialize(stepsPerPeriod=200, **c)
    results: list[list[tuple[float, float]] | None] = [None] * len(cases)
    errors: list[BaseException] = []

    def work(i: int) -> None:
        try:
            results[i] = gps[i].step_periods(300)
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(cases))]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors, errors
    assert results == serial


def test_grid_invariance_of_communication_steps(make_gearpair) -> None:
    """One doStep of 10 T == 10 doSteps of T == 2000 doSteps of h, bit for bit."""
    params = {**CASE, "xi": 0.05}
    one = make_gearpair()
    one.initialize(**params)
    one.do_step(10 * T, 0.0)
    ten = make_gearpair()
    ten.initialize(**params)
    ten.step_periods(10)
    many = make_gearpair()
    many.initialize(**params)
    h = T / 200
    for k in range(2000):
        many.do_step((k + 1) * h - k * h, k * h)
    assert one.xv() == ten.xv() == many.xv()
    assert one.get("lyapunov") == ten.get("lyapunov") == many.get("lyapunov")


def test_off_grid_communication_points(make_gearpair) -> None:
    """Communication steps of 1.0 (off the sub-step grid) give partial steps and stay accurate,
    and the following grid-aligned point is reached again."""
    params = {**CASE, "xi": 0.16}
    gp = make_gearpair()
    gp.initialize(**params)
    t = 0.0
    for k in range(1, 63):
        gp.do_step(float(k) - t, t)
        t = float(k)
    gp.do_step(10 * T - t, t)
    aligned = make_gearpair()
    aligned.initialize(**params)
    aligned.step_periods(10)
    r = ref.poincare(ref.Params(xi=0.16, Fh=0.3), 0.0, 0.0, 10)[-1]
    assert np.max(np.abs(np.asarray(gp.xv()) - r)) < 1e-6
    assert np.max(np.abs(np.asarray(gp.xv()) - np.asarray(aligned.xv()))) < 1e-7
    # the next period lands on the grid again and continues normally
    gp.step_periods(1)
    aligned.step_periods(1)
    assert np.max(np.abs(np.asarray(gp.xv()) - np.asarray(aligned.xv()))) < 1e-7


def test_nonzero_start_time_uses_absolute_time(make_gearpair) -> None:
    """With setupExperiment(startTime=t0) the forcing is sin(omega t + phi) at absolute t."""
    t0 = 3.0
    gp = make_gearpair()
    gp.initialize(start_time=t0, **{**CASE, "xi": 0.16}, x=0.2, v=0.1)
    n = 10
    fmu = np.asarray(gp.step_periods(n))
    r = ref.poincare(ref.Params(xi=0.16, Fh=0.3), 0.2, 0.1, n, t0=t0)
    assert np.max(np.abs(fmu - r)) < 1e-6


def test_continuation_sets_xi_between_steps(make_gearpair) -> None:
    """A continuation sweep sets xi between doSteps; the state is kept and xi takes effect."""
    gp = make_gearpair()
    gp.initialize(**{**CASE, "xi": 0.16})
    gp.step_periods(10)
    mid = gp.xv()
    gp.set(xi=0.15)
    assert gp.get("xi") == 0.15
    assert gp.xv() == mid, "setting a parameter must not touch the state"
    after = np.asarray(gp.step_periods(10))
    p1 = ref.Params(xi=0.16, Fh=0.3)
    r1 = ref.poincare(p1, 0.0, 0.0, 10)
    r2 = ref.poincare(p1.with_(xi=0.15), *r1[-1], 10, t0=10 * T)
    assert np.max(np.abs(np.asarray(mid) - r1[-1])) < 1e-6
    assert np.max(np.abs(after - r2)) < 1e-6
    # and differs from not switching
    r_same = ref.poincare(p1, *r1[-1], 10, t0=10 * T)
    assert np.max(np.abs(r_same - r2)) > 1e-3


def _assert_refused(gp: GearPair, call, what: str) -> None:
    n_before = len(gp.log)
    with pytest.raises(FMICallException) as info:
        call()
    assert info.value.status == FMI2_ERROR, f"{what}: status {info.value.status}, want fmi2Error"
    new = gp.log[n_before:]
    assert any(s >= FMI2_ERROR for s, _, _ in new), f"{what}: no error was logged"


def test_bad_inputs_are_refused_and_values_kept(make_gearpair) -> None:
    """NaN parameter, negative/NaN/infinite step, wrong communication point: fmi2Error with a
    log message naming the function; the instance keeps its values (and, if it accepts
    further calls, continues exactly as an undisturbed instance)."""
    gp = make_gearpair()
    gp.initialize(**CASE)
    gp.step_periods(3)
    snapshot = gp.get_many(["x", "v", "xi", "lyapunov", "contact"])
    t = gp.t

    n_before = len(gp.log)
    _assert_refused(gp, lambda: gp.slave.setReal([gp.vr("xi")], [float("nan")]), "xi = NaN")
    assert "SetReal" in "\n".join(m for _, _, m in gp.log[n_before:]), gp.log.text()
    assert gp.get_many(["x", "v", "xi", "lyapunov", "contact"]) == snapshot

    for dt in (-T, float("nan"), float("inf")):
        n_before = len(gp.log)
        _assert_refused(gp, lambda dt=dt: gp.slave.doStep(currentCommunicationPoint=t,
                                                          communicationStepSize=dt),
                        f"step size {dt}")
        assert "DoStep" in "\n".join(m for _, _, m in gp.log[n_before:]), gp.log.text()
        assert gp.get_many(["x", "v", "xi", "lyapunov", "contact"]) == snapshot

    _assert_refused(gp, lambda: gp.slave.doStep(currentCommunicationPoint=t + 0.5,
                                                communicationStepSize=T),
                    "wrong communication point")
    assert gp.get_many(["x", "v", "xi", "lyapunov", "contact"]) == snapshot

    _assert_refused(gp, lambda: gp.slave.getReal([10_000]), "unknown value reference")

    undisturbed = make_gearpair()
    undisturbed.initialize(**CASE)
    expected = undisturbed.step_periods(5)[-1]
    try:
        got = gp.step_periods(2)[-1]
    except FMICallException:
        pass  # an FMU may stay in its error state; it just must not give wrong values
    else:
        assert got == expected
    # fmi2Reset recovers in any case
    gp.slave.reset()
    gp.initialize(**CASE)
    assert gp.step_periods(5)[-1] == expected


@pytest.mark.parametrize("name, value", [("b", -0.1), ("xi", -0.01), ("stepsPerPeriod", 0),
                                         ("omega", float("nan"))])
def test_out_of_range_parameters_refused(make_gearpair, name: str, value: float) -> None:
    """b < 0, xi < 0, stepsPerPeriod < 1, NaN omega: refused when set or at exit of init."""
    gp = make_gearpair()
    gp.slave.setupExperiment(startTime=0.0)
    before = gp.get(name)
    with pytest.raises(FMICallException):
        try:
            gp.set(**{name: value})
        except FMICallException:
            assert gp.get(name) == before
            raise
        gp.slave.enterInitializationMode()
        gp.slave.exitInitializationMode()


def test_fixed_parameter_refused_in_step_mode(make_gearpair) -> None:
    """omega and stepsPerPeriod are fixed: setting them after initialization is an error."""
    gp = make_gearpair()
    gp.initialize(**CASE)
    gp.step_periods(1)
    _assert_refused(gp, lambda: gp.set(omega=2.0), "omega in step mode")
    assert gp.get("omega") == 1.0
    _assert_refused(gp, lambda: gp.set(stepsPerPeriod=100), "stepsPerPeriod in step mode")
    assert gp.get("stepsPerPeriod") == 200


def test_do_step_before_initialization_refused(make_gearpair) -> None:
    """fmi2DoStep in the Instantiated state is a call in the wrong state."""
    gp = make_gearpair()
    _assert_refused(gp, lambda: gp.slave.doStep(currentCommunicationPoint=0.0,
                                                communicationStepSize=T), "doStep too early")


FMI2_CS_FUNCTIONS = (
    "fmi2GetTypesPlatform fmi2GetVersion fmi2SetDebugLogging fmi2Instantiate fmi2FreeInstance "
    "fmi2SetupExperiment fmi2EnterInitializationMode fmi2ExitInitializationMode fmi2Terminate "
    "fmi2Reset fmi2GetReal fmi2GetInteger fmi2GetBoolean fmi2GetString fmi2SetReal "
    "fmi2SetInteger fmi2SetBoolean fmi2SetString fmi2GetFMUstate fmi2SetFMUstate "
    "fmi2FreeFMUstate fmi2SerializedFMUstateSize fmi2SerializeFMUstate fmi2DeSerializeFMUstate "
    "fmi2GetDirectionalDerivative fmi2SetRealInputDerivatives fmi2GetRealOutputDerivatives "
    "fmi2DoStep fmi2CancelStep fmi2GetStatus fmi2GetRealStatus fmi2GetIntegerStatus "
    "fmi2GetBooleanStatus fmi2GetStringStatus"
).split()


def test_all_34_cs_functions_exported(unzipdir: Path) -> None:
    """binaries/linux64/GearPair.so exports every FMI 2.0 co-simulation function."""
    import ctypes
    assert len(FMI2_CS_FUNCTIONS) == 34
    lib_path = unzipdir / "binaries" / "linux64" / "GearPair.so"
    assert lib_path.is_file(), "the shared library must be binaries/linux64/GearPair.so"
    lib = ctypes.CDLL(str(lib_path))
    missing = [f for f in FMI2_CS_FUNCTIONS if not hasattr(lib, f)]
    assert not missing, f"not exported: {missing}"
    lib.fmi2GetVersion.restype = ctypes.c_char_p
    lib.fmi2GetTypesPlatform.restype = ctypes.c_char_p
    assert lib.fmi2GetVersion() == b"2.0"
    assert lib.fmi2GetTypesPlatform() == b"default"


def test_long_run_communication_points_stay_exact(make_gearpair) -> None:
    """After 10^5 periods the master's k T is still accepted, one long doStep equals two halves
    bit for bit, and the forcing phase in the outputs is that of t = k T."""
    n = 100_000
    params = {**CASE, "xi": 0.16, "stepsPerPeriod": 20}
    one = make_gearpair("one")
    one.initialize(**params)
    one.do_step(n * T, 0.0)
    two = make_gearpair("two")
    two.initialize(**params)
    two.do_step((n // 2) * T, 0.0)
    two.do_step(n * T - (n // 2) * T, (n // 2) * T)
    assert one.xv() == two.xv()
    for gp in (one, two):
        gp.step_periods(3)
    assert one.xv() == two.xv()
    x, v, a, fmesh = one.get_many(["x", "v", "a", "meshForce"])
    t = (n + 3) * T
    p = ref.Params(xi=0.16, Fh=0.3)
    assert fmesh == pytest.approx((1 + p.eps * math.cos(t)) * ref.clearance(x, p.b) + 2 * p.xi * v,
                                  abs=1e-9)
    assert a == pytest.approx(p.Fm + p.Fh * math.sin(t) - fmesh, abs=1e-9)


def test_fmu_archive_contents(fmu_path: Path) -> None:
    """The .fmu holds the model description, the linux64 library and the documentation, which
    names every variable of the contract."""
    import zipfile
    with zipfile.ZipFile(fmu_path) as zf:
        names = set(zf.namelist())
        for required in ("modelDescription.xml", "binaries/linux64/GearPair.so",
                         "documentation/index.html"):
            assert required in names, f"{required} missing from the FMU"
        html = zf.read("documentation/index.html").decode("utf-8")
    missing = [n for n in CONTRACT if n not in html]
    assert not missing, f"documentation/index.html does not mention {missing}"
