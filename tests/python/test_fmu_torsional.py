"""GearPairTorsional.fmu and Motor.fmu through fmpy (issue 6).

* static quality: ``fmpy.validation.validate_fmu`` and ``fmutool -check`` find nothing; the model
  descriptions carry UnitDefinitions and the unit of every physical variable;
* FMU states: get/set and serialize/deserialize into a fresh instance continue bit for bit;
* misuse (NaN parameter, negative step, fixed parameter in step mode) is refused through fmpy and
  changes nothing;
* the issue's cross-checks, run through the FMUs (the Rust unit tests check the same inside the
  library; this mirrors them independently at the FMI boundary):
  (a) at constant pinion speed (I1 = 1e20) and with the scaling of the FMU's documentation,
      meshDeflection / b_c equals GearPair's x at the mesh periods to 1e-8 relative;
  (b) rigid gears (no backlash, km = 1e10, eps = ea = 0) turn as one with the ratio rb2/rb1 and
      follow the rigid-body angle; input work = kinetic + elastic + dissipated to 1e-6.

The FMUs are ``target/fmu/*.fmu`` (``./scripts/build-fmu``) or those in ``$GEARPAIR_FMU_DIR``; a
missing FMU fails the test with the build command, it never skips.
"""

from __future__ import annotations

import math
import os
import sys
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))

from drivetrain.master import Slave  # noqa: E402
from drivetrain.system import fmu_path  # noqa: E402

MODELS = ("GearPairTorsional", "Motor")
OUTPUTS = ("theta1", "omega1", "theta2", "omega2", "meshForce", "dte", "meshDeflection",
           "contact", "dissipatedEnergy", "inputWork", "kineticEnergy", "elasticEnergy")


def require(model: str) -> Path:
    """The built FMU of ``model``; fails (never skips) when it is missing."""
    path = fmu_path(model)
    if not path.is_file():
        pytest.fail(f"{path} does not exist. Build it with ./scripts/build-fmu (from the "
                    "repository root), then run the tests again.", pytrace=False)
    return path


@pytest.fixture
def make() -> Iterator[Callable[..., Slave]]:
    """Factory of Slave instances (unique names), all freed at the end of the test."""
    made: list[Slave] = []

    def factory(model: str, **start: float | int | bool) -> Slave:
        slave = Slave(require(model), f"{model}_{len(made)}")
        made.append(slave)
        slave.set(**start)
        return slave

    yield factory
    for slave in made:
        slave.free()


def initialise(slave: Slave, start_time: float = 0.0) -> Slave:
    """setupExperiment, enter and exit initialization."""
    slave.setup(start_time)
    slave.enter_initialization()
    slave.exit_initialization()
    return slave


def equivalent_mass(i1: float, i2: float, rb1: float, rb2: float) -> float:
    """m_e of the paper's eq. 12."""
    return i1 * i2 / (i1 * rb2 ** 2 + i2 * rb1 ** 2)


def starts(model: str) -> dict[str, float]:
    """Start values of a model's parameters from its model description."""
    md = read_model_description(str(require(model)), validate=False)
    return {v.name: float(v.start) for v in md.modelVariables
            if v.start is not None and v.type in ("Real", "Integer")}


# ------------------------------------------------------------------------------------------
# static quality
@pytest.mark.parametrize("model", MODELS)
def test_validate_fmu_finds_no_problem(model: str) -> None:
    """fmpy's validator (schema, names, ModelStructure, start values, units) is silent."""
    problems = validate_fmu(str(require(model)))
    assert problems == [], "\n".join(problems)


# fmutool -check of every FMU: tests/python/test_importers.py::test_importer_fmutool_check


#: SI base-unit exponents (kg, m, s, rad) of the units the models use
SI = {"kg.m2": (1, 2, 0, 0), "m": (0, 1, 0, 0), "N/m": (1, 0, -2, 0), "N.s/m": (1, 0, -1, 0),
      "N": (1, 1, -2, 0), "N.m": (1, 2, -2, 0), "J": (1, 2, -2, 0), "rad": (0, 0, 0, 1),
      "rad/s": (0, 0, -1, 1), "s": (0, 0, 1, 0), "m/s": (0, 1, -1, 0), "m/s2": (0, 1, -2, 0),
      "W": (1, 2, -3, 0), "rad/s2": (0, 0, -2, 1)}

EXPECTED_UNITS = {
    "GearPairTorsional": {
        "I1": "kg.m2", "I2": "kg.m2", "rb1": "m", "rb2": "m", "km": "N/m", "ch": "N.s/m",
        "backlash": "m", "ea": "m", "phiE": "rad", "stepSize": "s", "T1": "N.m", "T2": "N.m",
        "theta1": "rad", "omega1": "rad/s", "theta2": "rad", "omega2": "rad/s",
        "meshForce": "N", "dte": "m", "meshDeflection": "m", "dissipatedEnergy": "J",
        "inputWork": "J", "kineticEnergy": "J", "elasticEnergy": "J",
        # Model Exchange states and derivatives
        "dteRate": "m/s", "der(theta1)": "rad/s", "der(omega1)": "rad/s2", "der(dte)": "m/s",
        "der(dteRate)": "m/s2", "der(dissipatedEnergy)": "W", "der(inputWork)": "W",
        # event indicators: the clearances to the two flanks
        "gapDrive": "m", "gapBack": "m"},
    "Motor": {"stallTorque": "N.m", "noLoadSpeed": "rad/s", "rampTime": "s", "speed": "rad/s",
              "torque": "N.m"},
}
#: dimensionless Reals (no unit attribute)
DIMENSIONLESS = {"GearPairTorsional": {"eps"}, "Motor": set()}


@pytest.mark.parametrize("model", MODELS)
def test_units_are_declared_and_defined(model: str) -> None:
    """Every physical Real has its SI unit, and every unit used is defined with the right base
    units in UnitDefinitions."""
    md = read_model_description(str(require(model)), validate=True)
    defined = {u.name: u for u in md.unitDefinitions}
    assert defined, "no UnitDefinitions"
    for name, unit in defined.items():
        base = unit.baseUnit
        assert base is not None, name
        got = (base.kg, base.m, base.s, base.rad)
        assert got == SI[name], f"unit {name}: base units {got}, expected {SI[name]}"
        assert base.factor == 1.0 and base.offset == 0.0, name
    reals = {v.name: v for v in md.modelVariables if v.type == "Real"}
    assert set(reals) == set(EXPECTED_UNITS[model]) | DIMENSIONLESS[model]
    for name, unit in EXPECTED_UNITS[model].items():
        assert reals[name].unit == unit, f"{name}: unit {reals[name].unit!r}, expected {unit!r}"
        assert unit in defined, f"{name}: unit {unit} not in UnitDefinitions"
    for name in DIMENSIONLESS[model]:
        assert reals[name].unit is None, name


# ------------------------------------------------------------------------------------------
# FMU states
def _drive(slave: Slave, k0: int, n: int, dt: float = 1e-4, mean: float = 25.0,
           amplitude: float = 15.0) -> np.ndarray:
    """n steps from step k0 with a driving torque that changes at every step; all outputs
    after each step."""
    rows = []
    for k in range(k0, k0 + n):
        slave.set(T1=mean + amplitude * math.sin(0.37 * k))
        slave.do_step(k * dt, dt)
        rows.append([float(slave.get(name)) for name in OUTPUTS])
    return np.asarray(rows)


def test_state_restore_and_serialization_continue_bit_for_bit(make) -> None:
    """Get/set FMU state, and serialize into a fresh instance: the continuation is identical."""
    params = {"T2": 0.0, "backlash": 2e-5, "ea": 5e-6, "phiE": 0.4, "z1": 23}
    original = initialise(make("GearPairTorsional", **params))
    drive = {"mean": 0.0, "amplitude": 30.0}  # torque reversals: rattle across the backlash
    _drive(original, 0, 300, **drive)
    state = original.fmu.getFMUstate()
    blob = original.fmu.serializeFMUstate(state)
    first = _drive(original, 300, 200, **drive)
    assert len(set(first[:, OUTPUTS.index("contact")])) > 1, "no contact switch in the window"
    original.fmu.setFMUstate(state)
    again = _drive(original, 300, 200, **drive)
    assert np.array_equal(first, again), "setFMUstate did not restore the state exactly"
    # a fresh instance with other parameters: the blob brings back parameters and state
    fresh = initialise(make("GearPairTorsional", T2=1.0, z1=20))
    restored = fresh.fmu.deSerializeFMUstate(blob)
    fresh.fmu.setFMUstate(restored)
    fresh.fmu.freeFMUstate(restored)
    assert fresh.get("T2") == params["T2"] and fresh.get("z1") == params["z1"]
    third = _drive(fresh, 300, 200, **drive)
    assert np.array_equal(first, third), "a deserialized state did not continue bit for bit"
    original.fmu.freeFMUstate(state)


def test_motor_state_restores(make) -> None:
    """Motor: its clock (the ramp) comes back with the state, also serialized."""
    motor = initialise(make("Motor", rampTime=0.01), start_time=0.5)
    motor.set(speed=100.0)
    motor.do_step(0.5, 0.002)
    state = motor.fmu.getFMUstate()
    blob = motor.fmu.serializeFMUstate(state)
    motor.do_step(0.502, 0.003)
    expected = motor.get("torque")
    assert expected == pytest.approx(0.5 * 80.0 * (1 - 100.0 / 1000.0), rel=1e-12)
    motor.fmu.setFMUstate(state)
    assert motor.get("torque") == pytest.approx(0.2 * 80.0 * (1 - 100.0 / 1000.0), rel=1e-12)
    motor.do_step(0.502, 0.003)
    assert motor.get("torque") == expected
    fresh = initialise(make("Motor"))
    fresh.fmu.setFMUstate(fresh.fmu.deSerializeFMUstate(blob))
    fresh.set(speed=100.0)
    fresh.do_step(0.502, 0.003)
    assert fresh.get("torque") == expected


# ------------------------------------------------------------------------------------------
# misuse through fmpy
def test_misuse_is_refused_and_changes_nothing(make) -> None:
    """NaN parameter, negative step, fixed parameter in step mode: fmpy raises, values and the
    trajectory are kept (a twin instance that saw no misuse agrees bit for bit)."""
    gear = initialise(make("GearPairTorsional", T1=30.0, T2=40.0))
    twin = initialise(make("GearPairTorsional", T1=30.0, T2=40.0))
    for s in (gear, twin):
        _drive(s, 0, 20)
    before = [gear.get(n) for n in OUTPUTS]
    cases = [
        ("km", lambda: gear.fmu.setReal([gear.vr("km")], [float("nan")]), "km must be finite"),
        ("step", lambda: gear.fmu.doStep(20e-4, -1e-4), "communicationStepSize"),
        ("I1", lambda: gear.fmu.setReal([gear.vr("I1")], [5.0]), "Fixed parameter"),
    ]
    for what, call, message in cases:
        n = len(gear.log)
        with pytest.raises(Exception, match="status 3"):
            call()
        assert any(message in m for _, _, m in gear.log[n:]), (what, gear.log[n:])
    assert gear.get("km") == 2e8 and gear.get("I1") == 2e-3
    assert [gear.get(n) for n in OUTPUTS] == before
    assert np.array_equal(_drive(gear, 20, 50), _drive(twin, 20, 50))
    motor = initialise(make("Motor"))
    with pytest.raises(Exception, match="status 3"):
        motor.fmu.setReal([motor.vr("stallTorque")], [float("nan")])
    with pytest.raises(Exception, match="status 3"):
        motor.fmu.setReal([motor.vr("noLoadSpeed")], [-1.0])
    with pytest.raises(Exception, match="status 3"):
        motor.fmu.doStep(0.0, -1e-3)
    assert motor.get("stallTorque") == 80.0 and motor.get("noLoadSpeed") == 1000.0


# ------------------------------------------------------------------------------------------
# cross-check (a): constant pinion speed == the dimensionless GearPair
def test_documentation_states_the_scaling() -> None:
    """The scaling used by the cross-check below is the one the FMU documents."""
    with zipfile.ZipFile(require("GearPairTorsional")) as z:
        doc = z.read("documentation/index.html").decode()
    for text in ("meshDeflection / b_c equals GearPair's x", "xi = ch/(2 sqrt(km m_e))",
                 "omega = z1 Omega1 / omega_0", "omega_0 = sqrt(km/m_e)",
                 "b = backlash/(2 b_c)", "Fh = ea/b_c", "Fm = T2/(rb2 km b_c)", "phi = phiE",
                 "t = omega_0 t_phys", "m_e = I2/rb2^2"):
        assert text in doc, text


@pytest.mark.parametrize("omega", [1.0, 0.8])
def test_constant_pinion_speed_reproduces_gearpair(make, omega: float) -> None:
    """Heavy load Fh = 0.1, xi = 0.1 (a periodic motion with contact loss): meshDeflection/b_c
    of GearPairTorsional with I1 = 1e20 equals GearPair's x at every mesh period to 1e-8, and
    at 20 points per period too; the contact states agree."""
    xi, eps, b, fm, fh, phi = 0.1, 0.1, 0.5, 0.1, 0.1, 0.3
    steps_per_period, periods = 2000, 60
    gp = initialise(make("GearPair", xi=xi, eps=eps, b=b, Fm=fm, Fh=fh, phi=phi, omega=omega,
                         stepsPerPeriod=steps_per_period))
    # physical parameters: the FMU's defaults, a huge pinion inertia, the scaling of the docs
    d = starts("GearPairTorsional")
    i1, i2, rb1, rb2, z1, km = 1e20, d["I2"], d["rb1"], d["rb2"], int(d["z1"]), d["km"]
    # displacement scale: with b = 0.5 the backlash 2 b b_c is the FMU's default, 10 um. (The
    # deflection is computed from absolute angles, rb1 theta1 - rb2 theta2 - e, so its rounding
    # floor relative to b_c grows as b_c shrinks: 1.6e-8..2.6e-8 for b_c = 1 um here.)
    b_c = 1e-5
    m_e = equivalent_mass(i1, i2, rb1, rb2)
    omega_0 = math.sqrt(km / m_e)
    mesh_frequency = omega * omega_0  # z1 * Omega1
    pinion_speed = mesh_frequency / z1
    ea = fh * b_c
    t2 = fm * rb2 * km * b_c
    period = 2 * math.pi / mesh_frequency
    gear = initialise(make(
        "GearPairTorsional", I1=i1, eps=eps, ch=2 * xi * math.sqrt(km * m_e),
        backlash=2 * b * b_c, ea=ea, phiE=phi, T2=t2, T1=t2 * rb1 / rb2,
        stepSize=period / steps_per_period,
        # delta(0) = delta'(0) = 0 like GearPair's x(0) = v(0) = 0
        omega1=pinion_speed, theta2=-ea * math.sin(phi) / rb2,
        omega2=(rb1 - ea * math.cos(phi) * z1) * pinion_speed / rb2))
    assert gear.get("meshDeflection") == pytest.approx(0.0, abs=1e-21)
    samples = 20  # per mesh period, on both sub-step grids (2000 / 20 sub-steps apart)
    xs, deltas, contacts = [], [], []
    for j in range(periods * samples):
        gp.do_step(j * 2 * math.pi / omega / samples, 2 * math.pi / omega / samples)
        gear.do_step(j * period / samples, period / samples)
        xs.append(gp.get("x"))
        deltas.append(gear.get("meshDeflection") / b_c)
        contacts.append((gp.get("contact"), gear.get("contact")))
        # the pinion speed stays constant; dte - meshDeflection is the static error e
        assert gear.get("omega1") == pytest.approx(pinion_speed, rel=1e-14)
        e = ea * math.sin(z1 * gear.get("theta1") + phi)
        assert gear.get("dte") - gear.get("meshDeflection") == pytest.approx(e, abs=1e-6 * ea)
    x, delta = np.asarray(xs), np.asarray(deltas)
    pointwise = np.max(np.abs(delta - x) / np.maximum(np.abs(x), 1e-3))
    overall = np.max(np.abs(delta - x)) / np.max(np.abs(x))
    at_periods = slice(samples - 1, None, samples)
    period_wise = np.max(np.abs(delta[at_periods] - x[at_periods])
                         / np.maximum(np.abs(x[at_periods]), 1e-3))
    print(f"omega={omega}: torsional vs GearPair over {periods} periods: largest relative "
          f"difference at the mesh periods {period_wise:.3e}, at {samples} points per period "
          f"{pointwise:.3e} (pointwise, floor 1e-3), {overall:.3e} (of max|x|); "
          f"x in {x.min():.4f}..{x.max():.4f}")
    assert all(a == b for a, b in contacts), "the contact states differ"
    assert {0, 1} <= {a for a, _ in contacts}, "the case should separate and make contact"
    assert period_wise < 1e-8, period_wise
    assert pointwise < 1e-8, pointwise


# ------------------------------------------------------------------------------------------
# cross-check (b): rigid gears and the energy balance
def test_rigid_gears_turn_as_one_and_energy_balances(make) -> None:
    """No backlash, km = 1e10, eps = ea = 0, constant T1 and T2: omega1/omega2 -> rb2/rb1,
    theta1 follows the rigid body; input work = kinetic + elastic + dissipated to 1e-6."""
    d = starts("GearPairTorsional")
    i1, i2, rb1, rb2 = d["I1"], d["I2"], d["rb1"], d["rb2"]
    km, t1, t2, duration = 1e10, 10.0, 5.0, 0.02
    ch = 2 * 0.2 * math.sqrt(km * equivalent_mass(i1, i2, rb1, rb2))
    gear = initialise(make("GearPairTorsional", backlash=0.0, km=km, eps=0.0, ea=0.0, ch=ch,
                           stepSize=2e-7, T1=t1, T2=t2))
    n = 20
    for k in range(n):
        gear.do_step(k * duration / n, duration / n)
    out = {name: gear.get(name) for name in OUTPUTS}
    ratio = rb2 / rb1
    acceleration = (t1 - t2 / ratio) / (i1 + i2 / ratio ** 2)
    theta1 = 0.5 * acceleration * duration ** 2
    print(f"rigid: theta1 {out['theta1']!r} vs rigid body {theta1!r} "
          f"(relative {(out['theta1'] - theta1) / theta1:.2e}); omega1/omega2 - ratio "
          f"{out['omega1'] / out['omega2'] - ratio:.2e}")
    assert out["theta1"] == pytest.approx(theta1, rel=1e-5)
    assert out["omega1"] == pytest.approx(acceleration * duration, rel=1e-9)
    assert out["omega1"] / out["omega2"] == pytest.approx(ratio, rel=1e-9)
    assert out["contact"] == 1
    stored = out["kineticEnergy"] + out["elasticEnergy"] + out["dissipatedEnergy"]
    imbalance = abs(out["inputWork"] - stored) / out["inputWork"]
    print(f"rigid: energy imbalance {imbalance:.2e} (input work {out['inputWork']:.9g} J)")
    assert imbalance < 1e-6
    # the work of constant torques is exact: T1 theta1 - T2 theta2
    assert out["inputWork"] == pytest.approx(t1 * out["theta1"] - t2 * out["theta2"], rel=1e-12)


def test_energy_balances_through_backlash_impacts(make) -> None:
    """With backlash (eps = ea = 0, so no excitation does work) and a driving torque that changes
    at every communication step, the balance still holds through the contact switches."""
    gear = initialise(make("GearPairTorsional", eps=0.0, ea=0.0, T2=5.0))
    rows = _drive(gear, 0, 2000, mean=0.0, amplitude=30.0)  # torque reversals: rattle
    contact = rows[:, OUTPUTS.index("contact")]
    assert {-1.0, 0.0, 1.0} <= set(contact)
    work = rows[:, OUTPUTS.index("inputWork")]
    stored = (rows[:, OUTPUTS.index("kineticEnergy")] + rows[:, OUTPUTS.index("elasticEnergy")]
              + rows[:, OUTPUTS.index("dissipatedEnergy")])
    imbalance = np.max(np.abs(work - stored)) / np.max(np.abs(work))
    print(f"backlash impacts: energy imbalance {imbalance:.2e} over {len(rows)} steps, "
          f"contact switches {int(np.sum(np.diff(contact) != 0))}")
    assert imbalance < 1e-6
