"""The SSP systems of ``target/fmu/ssp`` (issue 14): what they contain, three masters on them,
their physics, and FMI 3.0 early return at the gear's contact changes.

* Structure: each ``.ssp`` is what ``src/packaging/systems.rs`` describes (read from that file),
  and every connection joins an output to an input of the same type and unit in the FMUs' own
  model descriptions.
* Masters: libcosim and Ecos load the ``.ssp`` alone; the fmpy master (``drivetrain.master``)
  runs the FMUs the SSD names. libcosim and the fmpy master use the same Jacobi scheme and the
  same integer-nanosecond time: every output bit for bit. Ecos uses the same scheme with a
  running-sum time ``t += H``: the fmpy master counting time that way gives Ecos's state outputs
  bit for bit, and against the nanosecond masters each output differs by about its rate times
  the time shift (<= 2e-14 s over 0.3 s), until a chaotic rattle amplifies it (TwoStageGearbox,
  after its first back-flank impact). Ecos reads the outputs again after the transfer, so its
  feedthrough outputs (motor torque, shaft torques) are those of the next step's inputs.
  These comparisons run 0.3 s: the start-up, the passage through the mesh resonance with
  back-flank impacts (Drivetrain 0.19-0.28 s, TwoStageGearbox's first stage from 0.13 s) and
  the separations that persist to the steady state: every regime the systems go through.
* Physics, over the SSD's default experiment (1 s, 1.5 s, 1.5 s: about 7, 8 and 8 start-up time
  constants), run with libcosim (bit-identical to the fmpy master, as tested, and ~2x faster):
  the analytic steady state and time constant, shaft twists, mean mesh forces, the energy
  balance (closed exactly by the computed coupling defect), the transmission error.
* FMI 3.0: a master over the FMI 3.0 FMUs ending every communication step at the gear's early
  returns, against a fixed step and a 10x finer reference.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))

from drivetrain import early_return, ssd, ssp_masters, ssp_physics  # noqa: E402
from drivetrain.fmi3_master import EarlyReturnMaster, fmi3_models  # noqa: E402
from drivetrain.master import Result  # noqa: E402
from drivetrain.ssp_physics import Clutch, Gear, Inertia, Shaft  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SSP_DIR = ROOT / "target" / "fmu" / "ssp"
FMI3_DIR = ROOT / "target" / "fmu" / "fmi3"
SYSTEMS_RS = ROOT / "src" / "packaging" / "systems.rs"
NAMES = ("Drivetrain", "TwoStageGearbox", "ClutchDrivetrain")
#: the systems whose motor drives a rotor with an angle output (the energy balance needs it)
WITH_ANGLES = ("Drivetrain", "TwoStageGearbox")
#: the agreement runs (module docstring)
AGREEMENT_STOP = 0.3


def ssp_path(name: str) -> Path:
    """A built SSP; fails (never skips) when it is missing."""
    path = SSP_DIR / f"{name}.ssp"
    if not path.is_file():
        pytest.fail(f"{path} does not exist; build it with ./scripts/build-fmu", pytrace=False)
    return path


def system(name: str) -> ssd.SystemStructure:
    """The parsed system."""
    return ssd.load(ssp_path(name))


_RUNS: dict[tuple, Result] = {}


def run(name: str, master: str, stop: float | None = None, step: float | None = None,
        **options: object) -> Result:
    """A run, once per session; a master that cannot load fails the test with its reason."""
    key = (name, master, stop, step, tuple(sorted(options.items())))
    if key not in _RUNS:
        if isinstance(options.get("parameters"), tuple):  # hashable for the key
            options["parameters"] = dict(options["parameters"])
        try:
            if master == "fmpy":
                _RUNS[key] = ssp_masters.run_fmpy(system(name), stop, step, **options)
            else:
                _RUNS[key] = ssp_masters.run(system(name), master, stop, step).result
        except ssp_masters.MasterUnavailable as e:
            pytest.fail(str(e), pytrace=False)
    return _RUNS[key]


def full(name: str) -> Result:
    """The SSD's default experiment with libcosim."""
    return run(name, "libcosim")


@pytest.fixture(params=NAMES)
def name(request: pytest.FixtureRequest) -> str:
    """Each system in turn."""
    return request.param


# ---- structure ----------------------------------------------------------------------------

def systems_rs() -> dict[str, dict]:
    """The systems of src/packaging/systems.rs: components (name, model, parameters),
    connections, stop time and step, read from the Rust source."""
    text = SYSTEMS_RS.read_text()
    constants = {m.group(1): dict(re.findall(r'\("(\w+)",\s*([-\d.eE]+)\)', m.group(2)))
                 for m in re.finditer(r"const (\w+): &\[\(&str, f64\)\] = &\[(.*?)\];", text,
                                      re.S)}
    out = {}
    for block in re.finditer(r"pub const \w+: SspSystem = SspSystem \{(.*?)\n\};", text,
                             re.S):
        body = block.group(1)
        components = []
        for c in re.finditer(r'component\("(\w+)", "(\w+)", (&\[.*?\]|\w+)\)', body):
            inline = c.group(3).startswith("&[")
            parameters = (dict(re.findall(r'\("(\w+)",\s*([-\d.eE]+)\)', c.group(3))) if inline
                          else constants[c.group(3)])
            components.append((c.group(1), c.group(2),
                                {k: float(v) for k, v in parameters.items()}))
        connections = re.findall(r'connect\(\("(\w+)", "(\w+)"\), \("(\w+)", "(\w+)"\)\)', body)
        out[re.search(r'name: "(\w+)"', body).group(1)] = {
            "components": components,
            "connections": [(f"{a}.{b}", f"{c}.{d}") for a, b, c, d in connections],
            "stop": float(re.search(r"stop_time: ([\d.eE+-]+)", body).group(1)),
            "step": float(re.search(r"step_size: ([\d.eE+-]+)", body).group(1)),
        }
    return out


def test_the_ssp_is_the_system_systems_rs_describes(name: str) -> None:
    """Components (names, FMUs, parameter sets), connections, stop time and the OSP step of the
    archive are those of src/packaging/systems.rs; the archive holds the FMI 2.0 FMUs."""
    expected = systems_rs()[name]
    s = system(name)
    assert s.name == name
    assert [(c.name, c.fmu.stem, c.parameters) for c in s.components.values()] == \
        expected["components"]
    assert [(c.source, c.target) for c in s.connections] == expected["connections"]
    assert len(s.connections) == {"Drivetrain": 10, "TwoStageGearbox": 14,
                                  "ClutchDrivetrain": 10}[name]
    assert (s.experiment.start_time, s.experiment.stop_time, s.experiment.step_size) == \
        (0.0, expected["stop"], expected["step"])
    assert s.parameter_set_names == ("initialValues",)
    for c in s.components.values():
        assert c.source == f"resources/{c.fmu.stem}.fmu"
        assert ssd.model_description(c.fmu).fmiVersion == "2.0"
    # the chain the physics reads: motor -> rotor or clutch -> shaft -> stage(s) -> shaft -> load
    kinds = [type(e).__name__ for e in ssp_physics.chain(s).elements]
    first = "Clutch" if name == "ClutchDrivetrain" else "Inertia"
    stages = {"TwoStageGearbox": 2}.get(name, 1)
    assert kinds == [first] + ["Shaft", "Gear"] * stages + ["Shaft", "Inertia"]


def test_every_connection_joins_an_output_to_an_input_with_the_same_unit(name: str) -> None:
    """Every connection's ends are variables of the FMUs' model descriptions: an output to an
    input, same type, same unit (the SSD connectors declare the FMUs' units too); every
    input is fed at most once; nothing in the SSD disagrees with the FMUs."""
    s = system(name)
    for c in s.connections:
        start, end = ssd.variable(s, c.source), ssd.variable(s, c.target)
        assert (start.causality, end.causality) == ("output", "input"), c
        assert start.type == end.type == "Real", c
        assert ssd.unit_of(start) == ssd.unit_of(end) is not None, c
        connector = s.components[c.source.partition(".")[0]].connector(start.name)
        assert connector is not None and connector.unit == ssd.unit_of(start), c
    assert ssd.check_against_fmus(s) == []
    units = {ssd.unit_of(ssd.variable(s, c.target)) for c in s.connections}
    assert units == {"N.m", "rad/s"}


def test_a_directory_with_the_ssd_reads_the_same(name: str, tmp_path: Path) -> None:
    """The unpacked archive (a directory with SystemStructure.ssd) is the same system."""
    with zipfile.ZipFile(ssp_path(name)) as archive:
        archive.extractall(tmp_path)
    a, b = system(name), ssd.load(tmp_path)
    assert b.root == tmp_path.resolve()
    assert [(c.name, c.source, c.parameters, c.connectors) for c in a.components.values()] == \
        [(c.name, c.source, c.parameters, c.connectors) for c in b.components.values()]
    assert (a.connections, a.experiment) == (b.connections, b.experiment)


def test_a_broken_ssd_is_refused_with_a_reason(tmp_path: Path) -> None:
    """A connection to an unknown variable is reported by the check, a missing FMU refused by
    the reader, both with what is wrong."""
    for copy in ("wrong-variable", "missing-fmu"):
        with zipfile.ZipFile(ssp_path("Drivetrain")) as archive:
            archive.extractall(tmp_path / copy)
    ssd_file = tmp_path / "wrong-variable" / "SystemStructure.ssd"
    ssd_file.write_text(ssd_file.read_text().replace('endConnector="T2"', 'endConnector="T3"'))
    problems = ssd.check_against_fmus(ssd.load(tmp_path / "wrong-variable"))
    assert problems == ["outputShaft.torque -> gear.T3: resources/GearPairTorsional.fmu has "
                        "no variable T3"], problems
    (tmp_path / "missing-fmu" / "resources" / "Shaft.fmu").unlink()
    with pytest.raises(ssd.SspError, match="inputShaft: resources/Shaft.fmu is not in the "):
        ssd.load(tmp_path / "missing-fmu")


# ---- three masters ------------------------------------------------------------------------

def test_libcosim_gives_the_fmpy_masters_numbers_bit_for_bit(name: str) -> None:
    """libcosim from the .ssp alone and the fmpy master from the SSD's FMUs: the same times and
    every output of every component identical at every communication point (feedthrough
    outputs included: both read them right after the step)."""
    fmpy = run(name, "fmpy", AGREEMENT_STOP)
    libcosim = run(name, "libcosim", AGREEMENT_STOP)
    assert len(fmpy.time) == round(AGREEMENT_STOP / 1e-4) + 1
    assert np.array_equal(libcosim.time, fmpy.time)
    assert set(libcosim.values) == set(fmpy.values) == set(ssd.outputs(system(name)))
    for port in fmpy.values:
        assert np.array_equal(libcosim[port], fmpy[port]), port


def test_ecos_is_the_same_jacobi_scheme_with_a_running_sum_time(name: str) -> None:
    """The fmpy master counting time as Ecos does (t += H) gives Ecos's times and every state
    output bit for bit, through the rattling too. Ecos's feedthrough outputs are re-read after
    the transfer: the motor torque at t_k is computed from the rotor speed at t_k (the fmpy
    master and libcosim record it from the speed at t_{k-1}, the input of step k), and a shaft
    torque from the speeds at t_k."""
    s = system(name)
    ecos = run(name, "ecos", AGREEMENT_STOP)
    twin = run(name, "fmpy", AGREEMENT_STOP, running_time=True)
    assert np.array_equal(ecos.time, twin.time)
    for port in ssp_masters.state_outputs(s):
        assert np.array_equal(ecos[port], twin[port]), port
    c = ssp_physics.chain(s)
    rotor = c.motor_speed_port

    def motor(time: np.ndarray, speed: np.ndarray) -> np.ndarray:
        if c.ramp_time == 0.0:  # the full stall torque from the start
            return c.stall_torque * (1.0 - speed / c.no_load_speed)
        ramp = np.minimum(1.0, (time - time[0]) / c.ramp_time)
        return ramp * c.stall_torque * (1.0 - speed / c.no_load_speed)

    assert np.allclose(ecos[f"{c.motor}.torque"], motor(ecos.time, ecos[rotor]),
                       rtol=1e-13, atol=1e-12)
    nanosecond = run(name, "fmpy", AGREEMENT_STOP)
    held = np.concatenate([[0.0], nanosecond[rotor][:-1]])  # the speed of t_{k-1}
    assert np.allclose(nanosecond[f"{c.motor}.torque"], motor(nanosecond.time, held),
                       rtol=1e-13, atol=1e-12)
    for shaft in c.of_type(Shaft):
        torque = (shaft.stiffness * ecos[f"{shaft.component}.twist"]
                  + shaft.damping * (ecos[shaft.speed_a] - ecos[shaft.speed_b]))
        assert np.allclose(ecos[f"{shaft.component}.torque"], torque, rtol=1e-12, atol=1e-12)


def _rate_bound(x: np.ndarray, h: float) -> float:
    """max |dx/dt| estimated by central differences (a signal at four samples per mesh period
    is underestimated by up to ~1.5x: the caller's factor covers it)."""
    return float(np.max(np.abs(x[2:] - x[:-2]))) / (2.0 * h)


def test_ecos_differs_from_libcosim_by_its_time_shift_until_a_rattle_amplifies_it(
        name: str) -> None:
    """Ecos's communication points drift from k H by <= 3 n eps t (measured 1.7e-14 s after
    3000 steps); each state output then differs from libcosim's by at most 5 x (time shift) x
    (its largest rate) + 1e-12 of its size -- 1e-13 relative for speeds and angles, 2e-10 for
    the mesh quantities that change at the mesh frequency. That holds over the whole run for the
    Drivetrain, and for the TwoStageGearbox until its first back-flank impact: its rattle is
    chaotic, so the 1e-14 s perturbation grows (printed) to the size of the vibration."""
    s = system(name)
    ecos, libcosim = run(name, "ecos", AGREEMENT_STOP), run(name, "libcosim", AGREEMENT_STOP)
    n = len(ecos.time) - 1
    shift = np.abs(ecos.time - libcosim.time)
    assert shift.max() <= 3 * n * np.finfo(float).eps * AGREEMENT_STOP
    back = [libcosim.time[np.argmax(libcosim[f"{g.component}.contact"] == -1)]
            for g in ssp_physics.chain(s).of_type(Gear)
            if np.any(libcosim[f"{g.component}.contact"] == -1)]
    until = min(back, default=AGREEMENT_STOP)
    print(f"{name}: time shift {shift.max():.1e} s; compared up to t = {until} s")
    m = libcosim.time <= until
    for port in ssp_masters.state_outputs(s):
        x = libcosim[port][m]
        bound = 1e-12 * np.max(np.abs(x)) + 5.0 * shift.max() * _rate_bound(x, 1e-4)
        assert np.max(np.abs(ecos[port][m] - x)) <= bound, port
    if name == "TwoStageGearbox":
        later = {t: relative_difference_until(ecos, libcosim, "stage1.dte", t)
                 for t in (0.15, 0.2, 0.25, AGREEMENT_STOP)}
        print("stage1.dte, largest relative difference up to t: "
              + ", ".join(f"{t} s {d:.1e}" for t, d in later.items()))


def relative_difference_until(a: Result, b: Result, port: str, until: float) -> float:
    """max |a - b| up to ``until`` over max |b|."""
    m = b.time <= until
    return float(np.max(np.abs(a[port][m] - b[port][m])) / np.max(np.abs(b[port][m])))


# ---- physics ------------------------------------------------------------------------------

def ends(result: Result) -> tuple[float, float, float]:
    """Three windows of 0.1 s ending 0.4, 0.2 and 0 s before the end (the last ~3 tau)."""
    end = float(result.time[-1])
    return end - 0.4, end - 0.2, end


def test_the_start_up_reaches_the_analytic_steady_state(name: str) -> None:
    """stallTorque (1 - w/noLoadSpeed) = R(w/N)/N (N = product of rb2/rb1): Drivetrain w = 750
    rad/s, TwoStageGearbox 949.874 rad/s. The speed approaches it as exp(-t/tau) with the
    linearised tau = J/(stallTorque/noLoadSpeed + dR_eq/dw) (J: the inertias referred to the
    motor): three window means of the last 0.5 s give tau within 1 % (measured 0.3 %, 0.05 %,
    0.013 % with the clutch, locked from 0.315 s)
    and their Aitken limit the steady state within 1e-4 (measured 1e-5, 2e-7); at the end the
    run is still below it by the predicted exp(-t/tau) tail. Every inertia turns at w/N_i."""
    s = system(name)
    c = ssp_physics.chain(s)
    ss = ssp_physics.steady_state(c)
    assert ss.motor_speed == pytest.approx({"Drivetrain": 750.0, "ClutchDrivetrain": 750.0,
                                            "TwoStageGearbox": 949.8743710662}[name], rel=1e-12)
    assert c.motor_torque(ss.motor_speed) == pytest.approx(
        ssp_physics.resistance_at_motor(c, ss.motor_speed), rel=1e-12)
    r = full(name)
    rotor = c.motor_speed_port
    limit, tau = ssp_physics.extrapolate(r.time, r[rotor], ends(r), 0.1)
    predicted_tau = ssp_physics.time_constant(c)
    print(f"{name}: steady state {ss.motor_speed:.6f} rad/s, extrapolated {limit:.6f}; "
          f"tau {predicted_tau * 1e3:.3f} ms predicted, {tau * 1e3:.3f} ms measured; "
          f"end {r[rotor][-1]:.6f}")
    assert tau == pytest.approx(predicted_tau, rel=0.01)
    assert limit == pytest.approx(ss.motor_speed, rel=1e-4)
    assert r[rotor][-1] < ss.motor_speed
    tail = r.time > r.time[-1] - 0.1
    reference = np.mean(r[rotor][tail])
    for e in c.elements:
        if isinstance(e, Inertia | Gear | Clutch):
            speed = r[e.speed_port]
        else:
            continue
        assert np.mean(speed[tail]) * e.ratio == pytest.approx(reference, rel=1e-5), e.component


def test_shaft_twists_carry_the_transmitted_torque(name: str) -> None:
    """Each shaft's twist tends to the torque it transmits at the steady state over its
    stiffness (the resistances downstream of it, by the power balance: 20 and 40 N.m in the
    Drivetrain, 4.01, 8.02 and 16.04 N.m in the TwoStageGearbox), extrapolated like the speed,
    within 5e-4 (measured <= 9e-5; 4e-7 and 1.8e-6 behind the clutch); the motor torque tends
    to stallTorque (1 - w/noLoadSpeed)."""
    s = system(name)
    c = ssp_physics.chain(s)
    ss = ssp_physics.steady_state(c)
    r = full(name)
    for shaft in c.of_type(Shaft):
        twist, _ = ssp_physics.extrapolate(r.time, r[f"{shaft.component}.twist"], ends(r), 0.1)
        expected = ss.shaft_torques[shaft.component] / shaft.stiffness
        print(f"{shaft.component}: twist {twist:.7e} rad, torque/stiffness {expected:.7e}")
        assert twist == pytest.approx(expected, rel=5e-4), shaft.component
    torque, _ = ssp_physics.extrapolate(r.time, r[f"{c.motor}.torque"], ends(r), 0.1)
    assert torque == pytest.approx(ss.motor_torque, rel=5e-4)


@pytest.mark.parametrize("name", WITH_ANGLES)
def test_the_energy_balance_closes_with_the_coupling_defect(name: str) -> None:
    """Motor work = kinetic + elastic energy gained + dissipated - work of the mesh excitation
    + coupling defect. The defect, computed from the communication-point values at every shaft
    flange (ssp_physics.EnergyBalance), closes the balance to 1e-12 of the motor work at every
    communication point (measured 2e-14): nothing else is missing. It is the co-simulation's
    own error: below 1e-3 of the motor work at the SSD's step (measured 1.7e-4 and 6.8e-4 over
    the default experiment), and at least halved with the step halved (measured over 0.3 s:
    x5)."""
    s = system(name)
    balance = ssp_physics.energy_balance(s, full(name))
    work = balance.motor_work[-1]
    closure = np.abs(balance.coupling - balance.interface_defect).max()
    print(f"{name}: motor work {work:.3f} J, stored {balance.stored[-1]:.3f}, dissipated "
          f"{balance.dissipated[-1]:.3f}, mesh excitation {balance.excitation_work[-1]:.4f}, "
          f"coupling {balance.coupling[-1]:.4f} ({balance.coupling[-1] / work:.2e}); "
          f"closure {closure:.1e} J")
    assert closure <= 1e-12 * work
    assert abs(balance.coupling[-1]) <= 1e-3 * work
    assert np.all(balance.dissipated >= -1e-12)
    coarse = ssp_physics.energy_balance(s, run(name, "libcosim", AGREEMENT_STOP))
    fine = ssp_physics.energy_balance(s, run(name, "libcosim", AGREEMENT_STOP, 5e-5))
    ratio = coarse.coupling[-1] / fine.coupling[-1]
    print(f"{name}: coupling defect at 0.3 s, H = 1e-4: {coarse.coupling[-1]:.4f} J, "
          f"H = 5e-5: {fine.coupling[-1]:.4f} J (ratio {ratio:.2f})")
    assert ratio >= 2.0


def test_the_mean_mesh_force_is_the_transmitted_torque_over_the_base_radius(name: str) -> None:
    """Over the last 0.1 s each stage's mean mesh force, separations or not, is the torque it
    transmits over the base radius:

    * exactly, from the momentum balances: (sum of the held T1 H - I1 delta omega1) / rb1 (the
      pinion) equals (sum of the held T2 H + I2 delta omega2) / rb2 (the wheel) to 1e-9, and
      it is the analytic steady-state T1/rb1 within 5e-3 (the run ends 0.1 % short of the
      steady state and the rattle moves the speeds at the window's ends: measured <= 2.1e-3);
    * the sampled ``meshForce`` output averages to it within 5e-3: the force is sampled only
      ~4 (stage 2: ~9) times per mesh period (measured <= 3.2e-3)."""
    s = system(name)
    c = ssp_physics.chain(s)
    ss = ssp_physics.steady_state(c)
    r = full(name)
    tail = r.time > r.time[-1] - 0.1 - 1e-9
    k0, k1 = int(np.argmax(tail)), len(r.time) - 1
    span = r.time[k1] - r.time[k0]
    for i, e in enumerate(c.elements):
        if not isinstance(e, Gear):
            continue
        driving, driven = c.elements[i - 1], c.elements[i + 1]
        held_in = r[f"{driving.component}.torque"][k0:k1]  # held over steps k0 .. k1-1
        held_out = r[f"{driven.component}.torque"][k0:k1]
        h = np.diff(r.time[k0:k1 + 1])
        d_omega1 = r[f"{e.component}.omega1"][k1] - r[f"{e.component}.omega1"][k0]
        d_omega2 = r[f"{e.component}.omega2"][k1] - r[f"{e.component}.omega2"][k0]
        pinion = (np.sum(held_in * h) - e.i1 * d_omega1) / (e.rb1 * span)
        wheel = (np.sum(held_out * h) + e.i2 * d_omega2) / (e.rb2 * span)
        sampled = float(np.mean(r[f"{e.component}.meshForce"][tail]))
        t_in, t_out = float(np.mean(held_in)), float(np.mean(held_out))
        print(f"{e.component}: mean force from the pinion {pinion:.6f} N, from the wheel "
              f"{wheel:.6f}; sampled {sampled:.3f}, T_in/rb1 {t_in / e.rb1:.3f}, T_out/rb2 "
              f"{t_out / e.rb2:.3f}, steady state {ss.mesh_forces[e.component]:.3f}")
        assert pinion == pytest.approx(wheel, rel=1e-9)
        assert pinion == pytest.approx(ss.mesh_forces[e.component], rel=5e-3)
        assert sampled == pytest.approx(pinion, rel=5e-3)


def test_the_transmission_error_is_the_documented_quantity(name: str) -> None:
    """For every stage at every communication point (GearPairTorsional's documentation):
    dte - meshDeflection = e = ea sin(z1 theta1 + phiE) to 1e-12 ea, and the contact code is
    the region of the deflection (drive contact above b, back contact below -b)."""
    s = system(name)
    r = full(name)
    for g in ssp_physics.chain(s).of_type(Gear):
        dte, delta = r[f"{g.component}.dte"], r[f"{g.component}.meshDeflection"]
        error = g.static_error(r[f"{g.component}.theta1"])
        assert np.max(np.abs(dte - delta - error)) <= 1e-12 * g.ea
        region = np.where(delta > g.half_backlash, 1, np.where(delta < -g.half_backlash, -1, 0))
        assert np.array_equal(r[f"{g.component}.contact"], region)


def test_the_mean_transmission_error_is_the_static_deflection_only_while_in_contact() -> None:
    """From the analytic steady state (fmpy master, 0.05 s, means after 0.02 s):

    * without error excitation and stiffness variation (ea = eps = 0) the DTE is the static
      deflection b + T1/(rb1 km) to 1e-9;
    * without error excitation (ea = 0) the teeth stay in contact and the mean DTE is the
      static deflection within 1.5 % (measured -0.7 %: the response to the stiffness variation
      just above the mesh resonance correlates with k);
    * with the default excitation the teeth separate once per mesh period (41 % of the
      samples) and the mean DTE is 14 % below the static deflection (the separated part has
      |delta| < b), while the mean mesh force stays T1/rb1 (0.5 %).

    At the TwoStageGearbox's steady state both stages rattle on both flanks (checked on the
    default experiment's last 0.1 s)."""
    s = system("Drivetrain")
    gear = ssp_physics.chain(s).of_type(Gear)[0]
    ss = ssp_physics.steady_state(ssp_physics.chain(s))
    start = ssp_physics.steady_start(s)
    static = ss.static_dte[gear.component]

    def settled(**gear_parameters: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        overrides = {f"{gear.component}.{k}": v for k, v in gear_parameters.items()}
        r = run("Drivetrain", "fmpy", 0.05, None, parameters=tuple({**start,
                                                                      **overrides}.items()))
        m = r.time >= 0.02
        return (r[f"{gear.component}.dte"][m], r[f"{gear.component}.contact"][m],
                r[f"{gear.component}.meshForce"][m])

    dte, contact, _ = settled(ea=0.0, eps=0.0)
    assert np.max(np.abs(dte - static)) <= 1e-9 * static and np.all(contact == 1)
    dte, contact, _ = settled(ea=0.0)
    print(f"ea = 0: mean DTE {np.mean(dte):.5e} m, static {static:.5e} m "
          f"({np.mean(dte) / static - 1:+.2%})")
    assert np.all(contact == 1)
    assert np.mean(dte) == pytest.approx(static, rel=0.015)
    dte, contact, force = settled()
    separated = float(np.mean(contact == 0))
    print(f"default: separated {separated:.0%} of the samples, mean DTE {np.mean(dte):.5e} m "
          f"({np.mean(dte) / static - 1:+.1%}), mean force {np.mean(force):.2f} N")
    assert 0.3 < separated < 0.5 and not np.any(contact == -1)
    assert np.mean(dte) < 0.9 * static
    assert np.mean(force) == pytest.approx(ss.mesh_forces[gear.component], rel=5e-3)
    r = full("TwoStageGearbox")
    tail = r.time > r.time[-1] - 0.1
    for g in ssp_physics.chain(system("TwoStageGearbox")).of_type(Gear):
        contact = r[f"{g.component}.contact"][tail]
        assert min(np.mean(contact == k) for k in (-1, 0, 1)) > 0.1, g.component


# ---- FMI 3.0: early return ------------------------------------------------------------------

@pytest.fixture(scope="module")
def study() -> early_return.Study:
    """Fixed step and early return at H = 1e-4 and 2.5e-5 against the early-return reference
    at 1e-5, from the Drivetrain's steady state, 0.05 s, measured after 0.02 s."""
    for model in ("GearPairTorsional", "Motor", "Load", "Shaft"):
        if not (FMI3_DIR / f"{model}.fmu").is_file():
            pytest.fail(f"{FMI3_DIR / model}.fmu does not exist; build it with "
                        "./scripts/build-fmu", pytrace=False)
    return early_return.early_return_study(ssp_path("Drivetrain"), steps=(1e-4, 2.5e-5),
                                           fmi3_dir=FMI3_DIR)


def test_the_fmi3_master_without_early_return_is_the_fmi2_master() -> None:
    """The FMI 3.0 FMUs under the FMI 3.0 master with a fixed step give the FMI 2.0 fmpy
    master's numbers bit for bit (one model core; the same coupling), from rest, 0.05 s."""
    s = system("Drivetrain")
    fmi2 = run("Drivetrain", "fmpy", 0.05)
    with EarlyReturnMaster(fmi3_models(s.models(), FMI3_DIR), 1e-4, s.start_values(),
                           s.connections, ssd.outputs(s)) as master:
        fmi3 = master.run(500)
    assert np.array_equal(fmi3.time, fmi2.time)
    for port in fmi2.values:
        assert np.array_equal(fmi3[port], fmi2[port]), port


def test_every_early_return_is_a_contact_change(study: early_return.Study) -> None:
    """With earlyReturnAllowed (and eventModeUsed) the gear ends a step at every contact
    change and nowhere else: at each early return the deflection is on +-b (to 1e-12 b), the
    regions before and after it are the two sides of that boundary, and the region never
    changes between two communication points without an early return between them. That is
    about two per mesh period here (separation and re-contact: 237 in 0.05 s).

    (The gear's ``contact`` output at an early-return point is the region of the deflection
    as rounded at the crossing -- the old region about half the time -- so the regions are
    taken from the deflection at the points around it.)"""
    gear = ssp_physics.chain(study.system).of_type(Gear)[0]
    for run_ in [study.reference] + [r for r in study.runs if r.early_return]:
        r = run_.result
        delta = r[f"{gear.component}.meshDeflection"]
        at = early_return.on_boundary(delta, gear.half_backlash)
        returned = {round(t * 1e12) for t, _ in run_.early_returns}
        assert {round(t * 1e12) for t in r.time[at]} == returned
        assert len(returned) == len(run_.early_returns) > 100
        b = gear.half_backlash
        region = np.where(delta > b, 1, np.where(delta < -b, -1, 0))
        current = region[0]
        assert np.all(np.minimum(np.abs(delta[at] - b), np.abs(delta[at] + b)) <= 1e-12 * b)
        for i in range(1, len(r.time)):
            if at[i]:
                boundary = 1 if abs(delta[i] - b) <= 1e-9 * b else -1
                sides = {0, boundary}
                assert current in sides, (run_.label, r.time[i])
                current = (sides - {current}).pop()
            else:
                assert region[i] == current, (run_.label, r.time[i])


def test_early_return_locates_separations_but_does_not_converge_faster(
        study: early_return.Study) -> None:
    """Against the reference (1e-5, early return), per communication step H:

    * separation instants: exact communication points with early return, interpolated between
      two points otherwise: 7x more accurate at H = 1e-4 (1.2 vs 8.7 us), 1.9x at 2.5e-5;
    * the mesh force at the grid points both runs have: early return is better only at the
      coarsest step (RMS 28 vs 35 N at H = 1e-4: its ~50 % more communication points) and no
      better at 2.5e-5 (3.0 vs 2.9 N): both converge alike. The contact change is no
      discontinuity of what is coupled (the mesh force k f(delta) + ch delta' is continuous
      where f vanishes at +-b, so the gear speeds are smooth to the second derivative): the
      error is the zero-order hold of the shaft torques over H, wherever the steps end;
    * the peak mesh force per mesh period is sampled alike by both (-6.6 % at H = 1e-4: the
      early returns sample the force where it is small, at the contact changes)."""
    m = study.measures
    for label, values in m.items():
        print(f"{label:22s} force RMS {values['force_rms']:7.3f} N, separations "
              f"{values['separation_mean'] * 1e6:6.3f} us, peak {values['peak_error_mean']:+.3%}")
    coarse_fixed, coarse_early = m["fixed 0.0001"], m["early 0.0001"]
    fine_fixed, fine_early = m["fixed 2.5e-05"], m["early 2.5e-05"]
    assert coarse_early["separations"] == coarse_fixed["separations"] == 72
    assert coarse_early["separation_mean"] < coarse_fixed["separation_mean"] / 3
    assert fine_early["separation_mean"] < fine_fixed["separation_mean"]
    assert coarse_early["force_rms"] < coarse_fixed["force_rms"]
    assert 0.8 < fine_early["force_rms"] / fine_fixed["force_rms"] < 1.25
    for fixed, early in ((coarse_fixed, coarse_early), (fine_fixed, fine_early)):
        assert early["peak_error_mean"] == pytest.approx(fixed["peak_error_mean"], abs=0.005)
    assert m["fixed 1e-05"]["force_rms"] < 0.1 * fine_fixed["force_rms"]  # the reference holds


# ---- command line ---------------------------------------------------------------------------

def test_the_command_line_runs_an_ssp_and_refuses_bad_input(tmp_path: Path) -> None:
    """``gearpair drivetrain run`` writes the result envelope (strict JSON, one record per
    communication point), the CSV (every output) and the PNG; a missing file is one line on
    stderr and status 2, also through the alias ``python -m drivetrain.ssp``."""
    env = dict(os.environ, PYTHONPATH=str(ROOT / "scripts"))
    out, csv, png = tmp_path / "out.json", tmp_path / "out.csv", tmp_path / "out.png"
    proc = subprocess.run([sys.executable, "-m", "gearpair", "drivetrain", "run",
                           str(ssp_path("Drivetrain")), "--master", "libcosim", "--stop", "0.02",
                           "-o", str(out), "--csv", str(csv), "--png", str(png)], env=env,
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    header = csv.read_text().splitlines()[0].split(",")
    assert header == ["time", *ssd.outputs(system("Drivetrain"))]
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert data.shape == (201, len(header)) and data[-1, 0] == pytest.approx(0.02)
    result = json.loads(out.read_text(), parse_constant=_refuse)
    meta = result["meta"]
    assert meta["study"] == "drivetrain run" and meta["master"] == "libcosim"
    assert meta["fmu_sha256"] == hashlib.sha256(ssp_path("Drivetrain").read_bytes()).hexdigest()
    assert set(meta["fmus"]) == set(system("Drivetrain").components)
    assert [r["time"] for r in result["records"]] == pytest.approx(list(data[:, 0]))
    assert [r[header[3]] for r in result["records"]] == pytest.approx(list(data[:, 3]))
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "motor_work" in proc.stdout
    for command in (["-m", "gearpair", "drivetrain"], ["-m", "drivetrain.ssp"]):
        proc = subprocess.run([sys.executable, *command, "run", str(tmp_path / "missing.ssp")],
                              env=env, capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2
        assert proc.stderr.count("\n") == 1 and "does not exist" in proc.stderr


def _refuse(name: str) -> None:
    raise ValueError(f"not strict JSON: {name}")
