"""The FMI 2.0 Model Exchange interface of GearPair, GearPairTorsional and Motor (issue 9).

Expected values come from ``reference.py`` (scipy DOP853 at rtol = atol = 1e-12, restarted at
every located crossing of x = +-b), from the FMU's own Co-Simulation interface (an independent
integrator: fixed-step RK4 with located contacts inside the FMU, against fmpy's CVode or Euler on
the Model Exchange equations), and from physics (first-order convergence of Euler, a state at
rest that must stay at rest). Nothing is copied from the FMU.
"""

from __future__ import annotations

import math
from ctypes import byref, c_double
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Model

import reference as ref
from conftest import ROOT, LogRecord, capture_callbacks

T = 2.0 * math.pi
FMU_DIR = ROOT / "target" / "fmu"
GEARPAIR = FMU_DIR / "GearPair.fmu"
#: CVode's relative tolerance for the accuracy tests (its absolute tolerance is rtol x nominal)
RTOL = 1e-11


def require(path: Path) -> str:
    if not path.is_file():
        pytest.fail(f"{path} does not exist; build it with ./scripts/build-fmu", pytrace=False)
    return str(path)


def me(path: Path, **kwargs):
    """simulate_fmu through Model Exchange."""
    return simulate_fmu(require(path), fmi_type="ModelExchange", **kwargs)


def at_periods(result: np.ndarray, n: int, period: float = T) -> np.ndarray:
    """The rows at t = k·period, k = 0..n (the last row of each time: after an event there)."""
    t = result["time"]
    rows = []
    for k in range(n + 1):
        hits = np.where(np.isclose(t, k * period, rtol=0.0, atol=1e-9 * max(1.0, k * period)))[0]
        assert hits.size, f"no sample at t = {k} T"
        rows.append(hits[-1])
    return result[rows]


def contact_changes(result: np.ndarray) -> int:
    """How often the contact output changed between recorded rows (fmpy records every event)."""
    c = result["contact"]
    return int(np.sum(c[1:] != c[:-1]))


@cache
def reference(xi: float, Fh: float, n: int) -> tuple[np.ndarray, int]:
    """Reference (x, v) at kT from (0, 0) and the number of crossings of +-b up to nT."""
    p = ref.Params(xi=xi, Fh=Fh)
    crossings = ref.integrate(p, [0.0, 0.0], 0.0, n * T).crossings
    return ref.poincare(p, 0.0, 0.0, n), crossings


# ---- accuracy and events against the reference ----------------------------------------------

@pytest.mark.parametrize("xi, Fh", [(0.16, 0.3), (0.032, 0.1)], ids=["light-P2", "heavy-P1"])
def test_cvode_matches_the_reference_and_finds_every_contact(xi: float, Fh: float) -> None:
    """CVode at rtol 1e-11 on the Model Exchange equations is within 1e-6 of the reference over
    50 periods (the periodic cases of the Co-Simulation reference test), and the contact output
    changes exactly as often as the reference crosses x = +-b: every contact is an event."""
    n = 50
    result = me(GEARPAIR, start_values={"xi": xi, "Fh": Fh}, stop_time=n * T,
                output_interval=T, relative_tolerance=RTOL,
                output=["x", "v", "contact", "lyapunov"])
    expected, crossings = reference(xi, Fh, n)
    got = at_periods(result, n)
    error_x = np.max(np.abs(got["x"] - expected[:, 0]))
    error_v = np.max(np.abs(got["v"] - expected[:, 1]))
    print(f"xi={xi} Fh={Fh}: |x - ref| {error_x:.2e}, |v - ref| {error_v:.2e}, "
          f"{contact_changes(result)} contact changes, reference {crossings} crossings")
    assert error_x < 1e-6 and error_v < 1e-6
    assert contact_changes(result) == crossings
    assert crossings > 50, "the case must actually be in and out of contact"


def test_the_model_exchange_lyapunov_exponent_is_that_of_the_orbit() -> None:
    """The Lyapunov output of Model Exchange (from the tangent states, renormalised at events,
    started by a time event at lyapunovStart) is the exponent of the reference's period-2 orbit
    with real multipliers, log|mu|max / 2T (not -xi), to 1e-3 as in Co-Simulation."""
    xi, Fh = 0.15, 0.3
    p = ref.Params(xi=xi, Fh=Fh)
    y = ref.poincare(p, 0.0, 0.0, 300)[-1]
    orbit = ref.find_periodic_orbit(p, y, 2, t0=300 * T)
    exponent = orbit.largest_lyapunov(T)
    assert abs(exponent + xi) > 0.05
    result = me(GEARPAIR, start_values={"xi": xi, "Fh": Fh, "lyapunovStart": 200 * T},
                stop_time=1200 * T, output_interval=T, relative_tolerance=1e-10,
                output=["lyapunov", "tangentX", "tangentV"])
    print(f"ME lyapunov {result['lyapunov'][-1]:.6f}, orbit {exponent:.6f}")
    assert abs(result["lyapunov"][-1] - exponent) < 1e-3, (result["lyapunov"][-1], exponent)
    # Without renormalisation the tangent would have shrunk by e^(-0.06 * 7540) ~ 1e-196.
    norms = np.hypot(result["tangentX"], result["tangentV"])
    assert norms.min() >= 2.0 ** -12 and norms.max() <= 2.0 ** 12, "renormalised at events"


def test_euler_converges_at_first_order_and_finds_every_contact() -> None:
    """fmpy's fixed-step Euler (no event location, sign changes seen at step ends): the error
    against the reference halves with the step, and every crossing is still an event."""
    xi, Fh, n = 0.16, 0.3, 10
    expected, crossings = reference(xi, Fh, n)
    errors = []
    for steps in (1000, 2000):
        h = T / steps
        result = me(GEARPAIR, solver="Euler", step_size=h, output_interval=h,
                    start_values={"xi": xi, "Fh": Fh}, stop_time=n * T,
                    output=["x", "v", "contact"])
        got = at_periods(result, n)
        errors.append(np.max(np.abs(got["x"] - expected[:, 0])))
        assert contact_changes(result) == crossings
    ratio = errors[0] / errors[1]
    print(f"Euler errors {errors}, ratio {ratio:.2f}")
    assert 1.7 < ratio < 2.4, errors


# ---- termination ----------------------------------------------------------------------------

@pytest.mark.parametrize("solver", ["CVode", "Euler"])
@pytest.mark.parametrize("Fh", [0.0, 1e-9], ids=["at-rest", "grazing"])
def test_a_state_resting_on_the_boundary_ends_with_few_events(solver: str, Fh: float) -> None:
    """x at rest exactly on the boundary x = b with no load (the event indicator x - b is zero
    throughout), and the same with a forcing too weak to leave it: the simulation reaches its
    stop time with a bounded number of events (no endless event loop, no event per step)."""
    kwargs = {"step_size": T / 200} if solver == "Euler" else {"relative_tolerance": 1e-10}
    result = me(GEARPAIR, solver=solver, stop_time=100 * T, output_interval=T, timeout=300,
                start_values={"xi": 0.1, "Fh": Fh, "Fm": 0.0, "eps": 0.0, "x": 0.5, "v": 0.0},
                output=["x", "v", "contact"], **kwargs)
    assert result["time"][-1] == pytest.approx(100 * T)
    assert np.all(np.abs(result["x"] - 0.5) < 1e-7)
    assert contact_changes(result) <= 4
    assert len(result) <= 101 + 2 * 4


# ---- the two interfaces of one FMU agree -----------------------------------------------------

@pytest.mark.parametrize("xi, Fh", [(0.16, 0.3), (0.1, 0.1), (0.05, 0.3)])
def test_model_exchange_and_co_simulation_agree(xi: float, Fh: float) -> None:
    """At communication points the CVode (ME) and the FMU's own RK4 (CS) trajectories agree to
    their accuracy over 20 periods (6 for the chaotic light-load xi = 0.05, where differences
    grow like e^(0.085 t))."""
    n = 6 if xi == 0.05 else 20
    start = {"xi": xi, "Fh": Fh, "x": 0.3, "v": -0.2}
    cs = simulate_fmu(require(GEARPAIR), fmi_type="CoSimulation", start_values=start,
                      stop_time=n * T, output_interval=T, output=["x", "v", "contact"])
    mx = at_periods(me(GEARPAIR, start_values=start, stop_time=n * T, output_interval=T,
                       relative_tolerance=RTOL, output=["x", "v", "contact"]), n)
    difference = max(np.max(np.abs(cs["x"] - mx["x"])), np.max(np.abs(cs["v"] - mx["v"])))
    print(f"xi={xi} Fh={Fh}: |CS - ME| = {difference:.2e}")
    assert difference < 1e-6


def test_torsional_model_exchange_matches_co_simulation() -> None:
    """GearPairTorsional under a driving torque and a load, through backlash impacts: CVode on
    the ME equations (states theta1, omega1, dte, dteRate, energies) and the FMU's RK4 agree, and
    the energy balance inputWork = kinetic + elastic + dissipated holds in ME (eps = ea = 0)."""
    path = FMU_DIR / "GearPairTorsional.fmu"
    start = {"T1": 20.0, "T2": 38.0, "omega1": 100.0, "omega2": 50.0, "eps": 0.0, "ea": 0.0}
    outputs = ["omega1", "omega2", "meshDeflection", "contact", "inputWork", "kineticEnergy",
               "elasticEnergy", "dissipatedEnergy"]
    stop, dt = 0.02, 1e-4
    cs = simulate_fmu(require(path), fmi_type="CoSimulation", start_values=start,
                      stop_time=stop, output_interval=dt, output=outputs)
    mx = at_periods(me(path, start_values=start, stop_time=stop, output_interval=dt,
                       relative_tolerance=1e-10, output=outputs), round(stop / dt), dt)
    assert np.max(np.abs(cs["omega1"] - mx["omega1"])) < 1e-6 * 100
    assert np.max(np.abs(cs["meshDeflection"] - mx["meshDeflection"])) < 1e-3 * 1e-5
    assert contact_changes(cs) > 0, "the case goes through the backlash"
    final = mx[-1]
    stored = final["kineticEnergy"] + final["elasticEnergy"] + final["dissipatedEnergy"]
    initial_kinetic = 0.5 * (2e-3 * 100.0 ** 2 + 8e-3 * 50.0 ** 2)
    assert abs(final["inputWork"] - (stored - initial_kinetic)) < 1e-6 * abs(final["inputWork"])


def test_motor_model_exchange_has_the_torque_curve_and_a_ramp_event() -> None:
    """Motor in ME: no states; the torque at the importer's time follows ramp x curve, and the
    end of the ramp is a time event (so a sample lands on it)."""
    path = FMU_DIR / "Motor.fmu"
    result = me(path, start_values={"speed": 150.0, "rampTime": 0.0123, "stallTorque": 20.0,
                                    "noLoadSpeed": 300.0}, stop_time=0.05,
                output_interval=0.01, output=["torque"])
    t = result["time"]
    assert np.any(np.isclose(t, 0.0123)), "the ramp end is an event"
    for ti, torque in zip(t, result["torque"]):
        expected = min(1.0, ti / 0.0123) * 20.0 * (1.0 - 150.0 / 300.0)
        assert torque == pytest.approx(expected, rel=1e-12, abs=1e-12)


# ---- the ME call sequence through fmpy's low-level class --------------------------------------

def test_event_iteration_and_completed_step_through_the_api(tmp_path: Path) -> None:
    """The event loop by hand: after initialization one event update ends the iteration
    (newDiscreteStatesNeeded false) and asks for no time event (lyapunovStart = 0); the event
    indicators are the continuous residuals x - b and x + b; a state set past the boundary
    without an event makes fmi2CompletedIntegratorStep ask for one, and the event takes the
    new contact."""
    from fmpy import extract
    path = require(GEARPAIR)
    md = read_model_description(path)
    unzipdir = extract(path, unzipdir=str(tmp_path / "fmu"))
    log = LogRecord()
    fmu = FMU2Model(guid=md.guid, unzipDirectory=unzipdir,
                    modelIdentifier=md.modelExchange.modelIdentifier, instanceName="me")
    fmu.instantiate(callbacks=capture_callbacks(log))
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    needed, terminate, _, _, time_defined, _ = fmu.newDiscreteStates()
    assert not needed and not terminate and not time_defined
    fmu.enterContinuousTimeMode()
    assert md.numberOfContinuousStates == 4 and md.numberOfEventIndicators == 2
    x = np.zeros(4)
    fmu.getContinuousStates(x.ctypes.data_as(type(byref(c_double()))), 4) if False else None
    states = (c_double * 4)()
    fmu.getContinuousStates(states, 4)
    assert list(states)[:2] == [0.0, 0.0]
    z = (c_double * 2)()
    fmu.getEventIndicators(z, 2)
    assert list(z) == [-0.5, 0.5]
    states[0] = 0.7  # jump past the boundary, as a master that missed the crossing
    fmu.setContinuousStates(states, 4)
    enter, _ = fmu.completedIntegratorStep()
    assert enter, "the inconsistent branch asks for an event"
    fmu.enterEventMode()
    fmu.newDiscreteStates()
    contact = fmu.getInteger([md_vr(md, "contact")])[0]
    assert contact == 1
    fmu.enterContinuousTimeMode()
    enter, _ = fmu.completedIntegratorStep()
    assert not enter
    fmu.terminate()
    fmu.freeInstance()
    assert not [m for s, _, m in log if s >= 3], log


def md_vr(md, name: str) -> int:
    return next(v.valueReference for v in md.modelVariables if v.name == name)
