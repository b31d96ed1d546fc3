"""The FMI 3.0 FMUs (``target/fmu/fmi3/*.fmu``): Co-Simulation with event mode and early return,
Model Exchange and saved states (issue 11). The ensemble FMU, with its structural parameters and
batched Poincaré arrays, has its own tests (``test_fmu_ensemble.py``).

Expected values come from the FMI 2.0 FMUs of the same library (well tested on their own, and
an FMI 3.0 Co-Simulation step must give the same numbers bit for bit: one model core serves
both), from ``reference.py`` (scipy DOP853 with every crossing of x = +-b located) and from the
definitions of the outputs. A second importer, Ecos (ecospy), runs the FMI 3.0 Co-Simulation
FMU as well; libcosim (libcosimpy 0.0.6) has no FMI 3.0 support (it crashes on the Reference
FMUs' FMI 3.0 BouncingBall too), so it is not used here.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Model, FMU3Slave, fmi3LogMessageCallback  # noqa: F401
from fmpy.validation import validate_fmu

import reference as ref
from conftest import ROOT

T = 2.0 * math.pi
FMI2_DIR = ROOT / "target" / "fmu"
FMI3_DIR = FMI2_DIR / "fmi3"
MODELS = ("GearPair", "GearPairTorsional", "Motor", "Shaft", "Load")


def fmu(model: str, version: int = 3) -> str:
    """Path of a built FMU; fails (never skips) when it has not been built."""
    path = (FMI3_DIR if version == 3 else FMI2_DIR) / f"{model}.fmu"
    if not path.is_file():
        pytest.fail(f"{path} does not exist; build it with ./scripts/build-fmu", pytrace=False)
    return str(path)


class Fmi3:
    """One FMU3Slave or FMU3Model of a model, with values by name and a recorded log."""

    def __init__(self, unzipdir: str, model: str = "GearPair", *, exchange: bool = False,
                 event_mode: bool = False, early_return: bool = False) -> None:
        md = read_model_description(unzipdir, validate=False)
        self.vars = {v.name: v for v in md.modelVariables}
        self.log: list[tuple[int, str, str]] = []

        def logger(env, status, category, message) -> None:  # noqa: ANN001
            self.log.append((int(status), (category or b"").decode(), (message or b"").decode()))

        kind = FMU3Model if exchange else FMU3Slave
        self.fmu = kind(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=model,
                        instanceName="fmi3")
        if exchange:
            self.fmu.instantiate(logMessage=logger)
        else:
            self.fmu.instantiate(eventModeUsed=event_mode, earlyReturnAllowed=early_return,
                                 logMessage=logger)

    def vr(self, name: str) -> int:
        return self.vars[name].valueReference

    def set(self, **values: float | int | bool) -> None:
        for name, value in values.items():
            kind = self.vars[name].type
            setter = {"Float64": self.fmu.setFloat64, "Int32": self.fmu.setInt32,
                      "Boolean": self.fmu.setBoolean, "UInt64": self.fmu.setUInt64}[kind]
            setter([self.vr(name)], [value])

    def get(self, name: str, count: int = 1) -> list:
        kind = self.vars[name].type
        getter = {"Float64": self.fmu.getFloat64, "Int32": self.fmu.getInt32,
                  "Boolean": self.fmu.getBoolean, "UInt64": self.fmu.getUInt64}[kind]
        return list(getter([self.vr(name)], nValues=count))

    def errors(self) -> list[str]:
        return [m for s, _, m in self.log if s >= 3]

    def free(self) -> None:
        self.fmu.freeInstance()


@pytest.fixture(scope="module")
def gearpair3(tmp_path_factory: pytest.TempPathFactory) -> str:
    """The FMI 3.0 GearPair FMU, extracted once."""
    return extract(fmu("GearPair"), unzipdir=str(tmp_path_factory.mktemp("gp3")))


@pytest.fixture
def started(gearpair3: str) -> Iterator:
    """A factory of initialized GearPair instances (freed at the end of the test)."""
    made: list[Fmi3] = []

    def make(stop: float | None = None, **options) -> Fmi3:
        params = options.pop("params", {})
        inst = Fmi3(gearpair3, **options)
        made.append(inst)
        inst.set(**params)
        inst.fmu.enterInitializationMode(startTime=0.0, stopTime=stop)
        inst.fmu.exitInitializationMode()
        return inst

    yield make
    for inst in made:
        inst.free()


# ---- the model descriptions ---------------------------------------------------------------

@pytest.mark.parametrize("model", MODELS)
def test_fmi3_fmus_validate_and_serve_the_fmi2_variables(model: str) -> None:
    """fmpy validates each FMI 3.0 FMU; its variables are those of the FMI 2.0 FMU (names, value
    references, causality, variability, start values, units) plus the independent variable
    `time` at value reference 0, all scalars (importers that record every variable as a
    scalar, OMSimulator and fmi-sim, read them cleanly; the arrays are the ensemble's)."""
    assert validate_fmu(fmu(model)) == []
    md2 = read_model_description(fmu(model, 2))
    md3 = read_model_description(fmu(model))
    assert md3.fmiVersion == "3.0"
    assert md3.modelExchange is not None and md3.coSimulation is not None
    v2 = {v.name: v for v in md2.modelVariables}
    v3 = {v.name: v for v in md3.modelVariables}
    time = v3.pop("time")
    assert (time.valueReference, time.causality) == (0, "independent")
    assert set(v3) == set(v2)
    for name, a in v2.items():
        b = v3[name]
        assert (a.valueReference, a.causality, a.variability, a.initial) == \
            (b.valueReference, b.causality, b.variability, b.initial), name
        assert (a.start is None) == (b.start is None), name
        if a.start is not None:
            assert float(a.start) == float(b.start) if a.type == "Real" else \
                str(a.start).lower() == str(b.start).lower(), name
        # FMI 3.0 declares units through one Float64Type per quantity (declaredType)
        assert b.unit is None, name
        assert a.unit == (b.declaredType.unit if b.declaredType else None), name
    assert md3.guid != md2.guid, "the FMI 3.0 instantiation token differs from the GUID"
    assert not [v.name for v in md3.modelVariables if v.dimensions]
    n_states = len(md2.derivatives)
    assert len(md3.derivatives) == n_states
    assert len(md3.eventIndicators) == md2.numberOfEventIndicators


# ---- Co-Simulation --------------------------------------------------------------------------

CS_CASES = [
    ("GearPair", {"xi": 0.11, "Fh": 0.3, "x": 0.2}, 40 * T, T / 3),
    ("GearPairTorsional", {}, 30.0, 0.7),
    ("Motor", {}, 10.0, 0.25),
    ("Shaft", {"speedA": 3.0, "speedB": -1.0}, 0.5, 0.01),
    ("Load", {"driveTorque": 50.0}, 2.0, 0.05),
]
#: models without events: hasEventMode = false
NO_EVENTS = ("Motor", "Shaft", "Load")


@pytest.mark.parametrize("model, params, stop, dt", CS_CASES, ids=[c[0] for c in CS_CASES])
@pytest.mark.parametrize("event_mode, early_return", [(False, False), (True, False),
                                                       (False, True), (True, True)])
def test_fmi3_co_simulation_equals_fmi2_bit_for_bit(model: str, params: dict, stop: float,
                                                    dt: float, event_mode: bool,
                                                    early_return: bool) -> None:
    """fmpy's FMI 3.0 Co-Simulation loop, with any combination of event mode and early return,
    gives at every communication point the FMI 2.0 FMU's values bit for bit: early returns at
    contacts only add communication points, and results do not depend on them."""
    kwargs = dict(fmi_type="CoSimulation", start_values=params, stop_time=stop,
                  output_interval=dt)
    if event_mode and model in NO_EVENTS:
        # hasEventMode = false: asking for event mode is refused at instantiation (FMI 3.0
        # §2.3.1), with a message, instead of an instance in a mode the model does not have
        messages = []
        with pytest.raises(Exception, match="Failed to instantiate"):
            simulate_fmu(fmu(model), use_event_mode=True, early_return_allowed=early_return,
                         logger=lambda *args: messages.append(args[-1]), **kwargs)
        assert any(b"hasEventMode = false" in m for m in messages), messages
        return
    expected = simulate_fmu(fmu(model, 2), **kwargs)
    got = simulate_fmu(fmu(model), use_event_mode=event_mode,
                       early_return_allowed=early_return, **kwargs)
    grid = np.isin(got["time"], expected["time"])
    rows = got[grid]
    # after an early return exactly at a grid time fmpy may record that time twice: keep the last
    _, last = np.unique(rows["time"][::-1], return_index=True)
    rows = rows[::-1][np.sort(last)][::-1] if len(rows) != len(expected) else rows
    rows = np.sort(rows, order="time")
    assert len(rows) == len(expected)
    for name in expected.dtype.names:
        assert np.array_equal(rows[name], expected[name]), name
    if early_return and model == "GearPair":
        assert len(got) > len(expected), "contacts inside steps returned early"


def test_ecos_runs_the_fmi3_co_simulation_fmu_as_fmi2() -> None:
    """Ecos (ecospy), a second FMI 3.0 importer, runs the importers' case on the FMI 3.0 FMU with
    the same x, v and lyapunov as on the FMI 2.0 FMU (to 1e-12)."""
    from test_importers import TOL, _ecos
    fmi2 = _ecos(Path(fmu("GearPair", 2)))
    fmi3 = _ecos(Path(fmu("GearPair")))
    assert fmi3.shape == fmi2.shape
    assert np.abs(fmi3 - fmi2).max() <= TOL


def early_returns(inst: Fmi3, stop: float, dt: float) -> list[tuple[float, int, bool]]:
    """Step to `stop` in steps of `dt` and collect (lastSuccessfulTime, contact,
    eventHandlingNeeded) of every early return, going through event mode where asked."""
    returns = []
    t = 0.0
    n = round(stop / dt)
    for k in range(n):
        end = (k + 1) * dt
        while True:
            event, terminate, early, last = inst.fmu.doStep(t, end - t)
            assert not terminate
            assert last <= end
            if not early:
                assert last == end
                t = end
                break
            assert last > t, "an early return moves time"
            t = last
            returns.append((last, inst.get("contact")[0], bool(event)))
            if event:
                inst.fmu.enterEventMode()
                assert inst.fmu.updateDiscreteStates() == (False, False, False, False, False, 0.0)
                inst.fmu.enterStepMode()
    return returns


@pytest.mark.parametrize("event_mode", [False, True], ids=["no-event-mode", "event-mode"])
def test_early_returns_land_on_the_reference_contact_instants(started, event_mode: bool) -> None:
    """With earlyReturnAllowed, fmi3DoStep returns at every contact change inside a step: the
    times are the reference's crossings of x = +-b (DOP853, located by scipy) to 1e-9 at 2000
    sub-steps per period (measured 3.6e-11; 4.2e-10 at 1000 sub-steps, the RK4 error), none is
    missed or added, and the contact output changes at each of them. The reference runs at
    atol = 1e-14 here: at its default 1e-12 its own error on the slowest crossing is 1.9e-9 in
    time (the time error of a crossing is the position error over the crossing speed). With
    eventModeUsed each asks for event mode; fmi3UpdateDiscreteStates then has nothing left to
    do."""
    xi, Fh, n = 0.032, 0.1, 10
    inst = started(n * T, params={"xi": xi, "Fh": Fh, "stepsPerPeriod": 2000},
                   event_mode=event_mode, early_return=True)
    if event_mode:
        inst.fmu.updateDiscreteStates()
        inst.fmu.enterStepMode()
    contact_before = inst.get("contact")[0]
    returns = early_returns(inst, n * T, T)
    expected = ref.integrate(ref.Params(xi=xi, Fh=Fh), [0.0, 0.0], 0.0, n * T, rtol=1e-12,
                             atol=1e-14).crossing_times
    times = np.array([r[0] for r in returns])
    assert len(times) == len(expected) > 5
    assert np.abs(times - np.array(expected)).max() < 1e-9
    contacts = [contact_before] + [r[1] for r in returns]
    assert all(a != b for a, b in zip(contacts, contacts[1:])), contacts
    assert all(r[2] == event_mode for r in returns)
    assert inst.errors() == []


def test_without_early_return_a_step_never_stops_at_a_contact(started) -> None:
    """Without earlyReturnAllowed every step reaches its end, also across contacts; event mode
    is never asked for."""
    inst = started(10 * T, params={"xi": 0.032, "Fh": 0.1}, event_mode=True, early_return=False)
    inst.fmu.updateDiscreteStates()
    inst.fmu.enterStepMode()
    for k in range(10):
        event, terminate, early, last = inst.fmu.doStep(k * T, T)
        assert (event, terminate, early) == (False, False, False)
        assert last == (k + 1) * T


# ---- Model Exchange ---------------------------------------------------------------------------

@pytest.mark.parametrize("xi, Fh", [(0.16, 0.3), (0.032, 0.1)], ids=["light-P2", "heavy-P1"])
def test_fmi3_model_exchange_matches_the_reference(xi: float, Fh: float) -> None:
    """fmpy's CVode (rtol 1e-11) on the FMI 3.0 Model Exchange equations is within 1e-6 of the
    reference over 30 periods, and every crossing of x = +-b is an event (the contact output
    changes exactly as often as the reference crosses)."""
    n = 30
    result = simulate_fmu(fmu("GearPair"), fmi_type="ModelExchange",
                          start_values={"xi": xi, "Fh": Fh}, stop_time=n * T,
                          output_interval=T, relative_tolerance=1e-11, output=["x", "v",
                                                                                "contact"])
    p = ref.Params(xi=xi, Fh=Fh)
    expected = ref.poincare(p, 0.0, 0.0, n)
    t = result["time"]
    rows = [np.where(np.isclose(t, k * T, rtol=0, atol=1e-9 * max(1, k * T)))[0][-1]
            for k in range(n + 1)]
    got = np.column_stack([result["x"][rows], result["v"][rows]])
    assert np.abs(got - expected).max() < 1e-6
    c = result["contact"]
    crossings = ref.integrate(p, [0.0, 0.0], 0.0, n * T).crossings
    assert int(np.sum(c[1:] != c[:-1])) == crossings


def test_fmi3_model_exchange_event_loop_by_hand(gearpair3: str) -> None:
    """The FMI 3.0 event loop by hand: the initial event defines the Lyapunov time event; the
    derivatives are eq. 17 on the frozen branch; crossing x = b asks for an event through the
    indicators, and after it the contact output is +1."""
    inst = Fmi3(gearpair3, exchange=True)
    fmu3 = inst.fmu
    try:
        inst.set(x=0.45, v=0.3, lyapunovStart=1.0, xi=0.05, eps=0.1, b=0.5, Fm=0.1, Fh=0.3)
        fmu3.enterInitializationMode(startTime=0.0, stopTime=10.0)
        fmu3.exitInitializationMode()
        need, terminate, _, changed, defined, next_time = fmu3.updateDiscreteStates()
        assert (need, terminate, defined, next_time) == (False, False, True, 1.0)
        fmu3.enterContinuousTimeMode()
        assert fmu3.getNumberOfContinuousStates() == 4
        assert fmu3.getNumberOfEventIndicators() == 2
        from ctypes import c_double
        x = (c_double * 4)()
        dx = (c_double * 4)()
        z = (c_double * 2)()
        fmu3.getContinuousStates(x, 4)
        fmu3.getContinuousStateDerivatives(dx, 4)
        fmu3.getEventIndicators(z, 2)
        assert list(x)[:2] == [0.45, 0.3]
        # separated: x'' = Fm + Fh*sin(phi) - 2 xi v at t = 0 (phi = 0)
        assert dx[0] == 0.3 and dx[1] == pytest.approx(0.1 - 2 * 0.05 * 0.3, abs=1e-15)
        assert list(z) == [0.45 - 0.5, 0.45 + 0.5]
        # move across x = b by hand: the indicator changes sign, the event switches the branch
        fmu3.setTime(0.5)
        x[0] = 0.55
        fmu3.setContinuousStates(x, 4)
        fmu3.getEventIndicators(z, 2)
        assert z[0] > 0
        fmu3.enterEventMode()
        fmu3.updateDiscreteStates()
        assert inst.get("contact") == [1]
        assert inst.errors() == []
    finally:
        inst.free()


# ---- saved states -----------------------------------------------------------------------------

def test_fmi3_serialized_state_continues_bit_for_bit_in_another_instance(started) -> None:
    """A Co-Simulation state serialized mid-run, deserialized by a fresh FMI 3.0 instance,
    continues with the original's values bit for bit; an FMI 2.0 blob is refused (another
    instantiation token) and the FMI 3.0 state machine state is restored with it."""
    params = {"xi": 0.11, "Fh": 0.3}
    a = started(None, params=params)
    a.fmu.doStep(0.0, 7.5)
    blob = a.fmu.serializeFMUState(a.fmu.getFMUState())
    b = started(None, params={"xi": 0.5})
    b.fmu.setFMUState(b.fmu.deserializeFMUState(blob))
    for inst in (a, b):
        inst.fmu.doStep(7.5, 20.0)
    names = ["x", "v", "lyapunov", "meshForce"]
    assert [a.get(n) for n in names] == [b.get(n) for n in names]
    assert b.get("xi") == [0.11]
    # an FMI 2.0 instance's blob
    from conftest import GearPair
    md2 = read_model_description(fmu("GearPair", 2))
    gp = GearPair(extract(fmu("GearPair", 2)), md2)
    try:
        gp.initialize(**params)
        fmi2_blob = gp.slave.serializeFMUstate(gp.slave.getFMUstate())
    finally:
        gp.free()
    before = [b.get(n) for n in names]
    with pytest.raises(FMICallException):
        b.fmu.deserializeFMUState(fmi2_blob)
    assert any(m.startswith("fmi3DeserializeFMUState: ") for m in b.errors()), b.log
    assert [b.get(n) for n in names] == before


def test_the_torsional_contact_output_at_an_early_return_is_the_side_entered(
        tmp_path_factory: pytest.TempPathFactory) -> None:
    """GearPairTorsional with early return, rattling at steady speed: at every early return the
    contact output has changed (it is the branch entered, also when the deflection rounds to the
    side it left). Found by the SSP early-return study, where it was the side left about half the
    time."""
    unzipdir = extract(fmu("GearPairTorsional"), unzipdir=str(tmp_path_factory.mktemp("gt3")))
    inst = Fmi3(unzipdir, "GearPairTorsional", early_return=True)
    try:
        inst.set(omega1=750.0, omega2=375.0, T1=20.0, T2=40.0)
        inst.fmu.enterInitializationMode(startTime=0.0)
        inst.fmu.exitInitializationMode()
        t, previous, returns = 0.0, inst.get("contact")[0], 0
        while t < 0.01:
            _, _, early, t = inst.fmu.doStep(t, 1e-4)
            if early:
                contact = inst.get("contact")[0]
                assert contact != previous, f"t = {t}"
                previous = contact
                returns += 1
        assert returns > 20
    finally:
        inst.free()

