"""The physics a drivetrain SSP must show, computed from its SSD and from a run.

:func:`chain` walks the system from the Motor along the connections (motor torque -> rotor or
clutch -> shaft -> gear stage(s) -> shaft -> end load) and collects the parameters (the SSD's
parameter sets, else the FMUs' start values). A clutch counts once it has engaged: stuck, it is
one inertia J1 + J2 without resistance. From it:

* :func:`steady_state`: the operating point where the motor's linear torque-speed curve meets
  the load's resistance referred to the motor through the gear ratios N = product of rb2/rb1,
  ``stallTorque (1 - w/noLoadSpeed) = sum_i R_i(w/N_i)/N_i``; then every inertia turns at
  w/N_i, every shaft carries the torque the resistances downstream of it take (power balance)
  and twists by torque/stiffness, and every stage's mean mesh force is its pinion torque over
  rb1 (momentum balance of the pinion over whole mesh periods, with or without separations);
* :func:`time_constant`: the linearised start-up time constant
  ``tau = J / (stallTorque/noLoadSpeed + dR_eq/dw)`` with J the inertias referred to the motor
  (the shafts are rigid on that time scale): the speed approaches w as ``exp(-t/tau)``;
* :func:`energy_balance`: the motor's work against what the components stored and dissipated
  (see its docstring for the coupling defect and how it is computed exactly).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np

from . import ssd
from .master import Result, Value
from .ssd import SystemStructure

#: the angle output of each speed output (for the work over a communication step)
ANGLE_OF = {"speed": "angle", "omega1": "theta1", "omega2": "theta2"}


def parameter(system: SystemStructure, component: str, name: str) -> float:
    """A parameter of a component: its SSD parameter set, else the FMU's start value."""
    value: Value | None = system.components[component].parameters.get(name)
    if value is None:
        v = ssd.variable(system, f"{component}.{name}")
        if v.start is None:
            raise ValueError(f"{component}.{name} has no start value")
        value = float(v.start)
    return float(value)


E = TypeVar("E", "Inertia", "Shaft", "Gear", "Clutch")


@dataclass(frozen=True)
class Inertia:
    """A Load FMU (rotor or end load): inertia and resistance R(w), at motor speed / ratio."""

    component: str
    inertia: float
    ratio: float
    coulomb_torque: float
    coulomb_speed: float
    viscous: float
    quadratic: float

    @property
    def speed_port(self) -> str:
        """The output of its speed."""
        return f"{self.component}.speed"

    def resistance(self, w: float) -> float:
        """R(w) of the Load's documentation."""
        return (self.coulomb_torque * math.tanh(w / self.coulomb_speed) + self.viscous * w
                + self.quadratic * w * abs(w))

    def resistance_slope(self, w: float) -> float:
        """dR/dw."""
        sech2 = 1.0 - math.tanh(w / self.coulomb_speed) ** 2
        return (self.coulomb_torque / self.coulomb_speed * sech2 + self.viscous
                + 2.0 * self.quadratic * abs(w))


@dataclass(frozen=True)
class Clutch:
    """A Clutch FMU driven by the motor: inertias J1 (the motor's side) and J2, stuck after the
    engagement (its own tests check the slipping phase)."""

    component: str
    ratio: float
    j1: float
    j2: float

    @property
    def speed_port(self) -> str:
        """The speed of the motor's side (what the motor reads)."""
        return f"{self.component}.w1"


@dataclass(frozen=True)
class Gear:
    """A GearPairTorsional stage; ``ratio`` is motor speed / pinion speed."""

    component: str
    ratio: float
    i1: float
    i2: float
    rb1: float
    rb2: float
    z1: float
    km: float
    eps: float
    ch: float
    half_backlash: float
    ea: float
    phi_e: float

    @property
    def speed_port(self) -> str:
        """The pinion's speed."""
        return f"{self.component}.omega1"

    @property
    def stage_ratio(self) -> float:
        """rb2/rb1: pinion speed / wheel speed."""
        return self.rb2 / self.rb1

    def equivalent_mass(self) -> float:
        """m_e of the paper's eq. 12."""
        return self.i1 * self.i2 / (self.i1 * self.rb2 ** 2 + self.i2 * self.rb1 ** 2)

    def mesh_natural_frequency(self) -> float:
        """sqrt(km/m_e), rad/s."""
        return math.sqrt(self.km / self.equivalent_mass())

    def static_error(self, theta1: float | np.ndarray) -> np.ndarray:
        """e = ea sin(z1 theta1 + phiE), the static transmission error (m)."""
        error: np.ndarray = self.ea * np.sin(self.z1 * np.asarray(theta1) + self.phi_e)
        return error

    def stiffness(self, theta1: float | np.ndarray) -> np.ndarray:
        """k = km (1 + eps cos(z1 theta1)) (N/m)."""
        k: np.ndarray = self.km * (1.0 + self.eps * np.cos(self.z1 * np.asarray(theta1)))
        return k

    def clearance(self, deflection: np.ndarray) -> np.ndarray:
        """f(delta): delta - b in drive contact, 0 separated, delta + b in back contact."""
        d, b = np.asarray(deflection), self.half_backlash
        return np.where(d > b, d - b, np.where(d < -b, d + b, 0.0))


@dataclass(frozen=True)
class Shaft:
    """A Shaft FMU between the inertias whose speed outputs feed speedA and speedB."""

    component: str
    ratio: float
    stiffness: float
    damping: float
    speed_a: str
    speed_b: str


@dataclass(frozen=True)
class Chain:
    """Motor and the elements from the motor to the end load, in order."""

    motor: str
    stall_torque: float
    no_load_speed: float
    ramp_time: float
    elements: tuple[Inertia | Shaft | Gear | Clutch, ...]

    def of_type(self, kind: type[E]) -> list[E]:
        """The elements of one kind, in order."""
        return [e for e in self.elements if isinstance(e, kind)]

    @property
    def motor_speed_port(self) -> str:
        """The speed the motor reads: its rotor's or its clutch's side."""
        first = self.elements[0]
        assert isinstance(first, Inertia | Clutch)
        return first.speed_port

    @property
    def ratio(self) -> float:
        """Motor speed / end-load speed."""
        return self.elements[-1].ratio

    def motor_torque(self, w: float) -> float:
        """The motor's torque after its ramp."""
        return self.stall_torque * (1.0 - w / self.no_load_speed)


def chain(system: SystemStructure) -> Chain:
    """The drivetrain of ``system`` from the motor to the end load (ValueError if it is not
    such a chain)."""
    sources = {c.target: c.source for c in system.connections}
    targets: dict[str, list[str]] = {}
    for c in system.connections:
        targets.setdefault(c.source, []).append(c.target)
    model = system.model_identifier
    motors = [n for n in system.components if model(n) == "Motor"]
    if len(motors) != 1:
        raise ValueError(f"{system.name}: expected one Motor, found {motors}")
    motor = motors[0]
    def p(comp: str, name: str) -> float:
        return float(parameter(system, comp, name))

    elements: list[Inertia | Shaft | Gear | Clutch] = []
    ratio = 1.0
    driven = [t for t in targets.get(f"{motor}.torque", [])
              if t.endswith(".driveTorque") or (model(t.partition(".")[0]) == "Clutch"
                                                and t.endswith(".T1"))]
    if len(driven) != 1:
        raise ValueError(f"{system.name}: the motor torque drives {driven}, not one inertia")
    current = driven[0].partition(".")[0]
    while True:
        kind = model(current)
        if kind == "Load":
            elements.append(Inertia(current, p(current, "inertia"), ratio,
                                    p(current, "coulombTorque"), p(current, "coulombSpeed"),
                                    p(current, "viscousCoefficient"),
                                    p(current, "quadraticCoefficient")))
            speed = f"{current}.speed"
        elif kind == "GearPairTorsional":
            gear = Gear(current, ratio, p(current, "I1"), p(current, "I2"), p(current, "rb1"),
                        p(current, "rb2"), p(current, "z1"), p(current, "km"),
                        p(current, "eps"), p(current, "ch"), 0.5 * p(current, "backlash"),
                        p(current, "ea"), p(current, "phiE"))
            elements.append(gear)
            ratio *= gear.stage_ratio
            speed = f"{current}.omega2"
        elif kind == "Clutch":
            elements.append(Clutch(current, ratio, p(current, "J1"), p(current, "J2")))
            speed = f"{current}.w2"
        else:
            raise ValueError(f"{system.name}: {current} ({kind}) is not an inertia")
        shafts = [t.partition(".")[0] for t in targets.get(speed, []) if t.endswith(".speedA")]
        if not shafts:
            break
        shaft = shafts[0]
        elements.append(Shaft(shaft, ratio, p(shaft, "stiffness"), p(shaft, "damping"),
                              sources[f"{shaft}.speedA"], sources[f"{shaft}.speedB"]))
        downstream = sources[f"{shaft}.speedB"].partition(".")[0]
        current = downstream
    return Chain(motor, p(motor, "stallTorque"), p(motor, "noLoadSpeed"), p(motor, "rampTime"),
                 tuple(elements))


def _bisect(f: Callable[[float], float], lo: float, hi: float) -> float:
    flo = f(lo)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if (f(mid) > 0) == (flo > 0):
            lo, flo = mid, f(mid)
        else:
            hi = mid
    return 0.5 * (lo + hi)


def resistance_at_motor(c: Chain, w: float) -> float:
    """sum_i R_i(w/N_i)/N_i: every resistance referred to the motor shaft."""
    return sum(e.resistance(w / e.ratio) / e.ratio for e in c.of_type(Inertia))


@dataclass
class SteadyState:
    """The analytic operating point (see the module docstring)."""

    motor_speed: float
    motor_torque: float
    #: component -> speed (gears: the pinion's; the wheel turns at it / stage ratio)
    speeds: dict[str, float] = field(default_factory=dict)
    #: shaft -> transmitted torque, and twist = torque / stiffness
    shaft_torques: dict[str, float] = field(default_factory=dict)
    shaft_twists: dict[str, float] = field(default_factory=dict)
    #: gear -> pinion torque T1, mean mesh force T1/rb1, and the static deflection of teeth
    #: kept in contact: dte = b + F/km (plus the error e, whose mean over a mesh period is 0)
    pinion_torques: dict[str, float] = field(default_factory=dict)
    mesh_forces: dict[str, float] = field(default_factory=dict)
    static_dte: dict[str, float] = field(default_factory=dict)


def steady_state(c: Chain) -> SteadyState:
    """Solve stallTorque (1 - w/noLoadSpeed) = sum_i R_i(w/N_i)/N_i for w in (0, noLoadSpeed)."""
    balance = lambda w: c.motor_torque(w) - resistance_at_motor(c, w)  # noqa: E731
    w = _bisect(balance, 0.0, c.no_load_speed)
    out = SteadyState(w, c.motor_torque(w))
    for i, e in enumerate(c.elements):
        if isinstance(e, Inertia | Gear | Clutch):
            out.speeds[e.component] = w / e.ratio
        else:  # the shaft carries what the resistances after it take, at its own speed
            downstream = [d for d in c.elements[i + 1:] if isinstance(d, Inertia)]
            torque = sum(d.resistance(w / d.ratio) * e.ratio / d.ratio for d in downstream)
            out.shaft_torques[e.component] = torque
            out.shaft_twists[e.component] = torque / e.stiffness
    for i, e in enumerate(c.elements):
        if isinstance(e, Gear):
            feeding = c.elements[i - 1]
            assert isinstance(feeding, Shaft)
            t1 = out.shaft_torques[feeding.component]
            out.pinion_torques[e.component] = t1
            out.mesh_forces[e.component] = t1 / e.rb1
            out.static_dte[e.component] = e.half_backlash + t1 / e.rb1 / e.km
    return out


def referred_inertia(c: Chain) -> float:
    """All inertias referred to the motor shaft: sum I_i / N_i^2."""
    total = 0.0
    for e in c.elements:
        if isinstance(e, Inertia):
            total += e.inertia / e.ratio ** 2
        elif isinstance(e, Clutch):
            total += (e.j1 + e.j2) / e.ratio ** 2
        elif isinstance(e, Gear):
            total += e.i1 / e.ratio ** 2 + e.i2 / (e.ratio * e.stage_ratio) ** 2
    return total


def time_constant(c: Chain) -> float:
    """tau = J / (stallTorque/noLoadSpeed + dR_eq/dw) at the steady state."""
    w = steady_state(c).motor_speed
    slope = sum(e.resistance_slope(w / e.ratio) / e.ratio ** 2 for e in c.of_type(Inertia))
    return referred_inertia(c) / (c.stall_torque / c.no_load_speed + slope)


def window_mean(time: np.ndarray, x: np.ndarray, end: float, width: float) -> float:
    """The mean of the samples in (end - width, end]."""
    m = (time > end - width) & (time <= end + 1e-12)
    return float(np.mean(x[m]))


def extrapolate(time: np.ndarray, x: np.ndarray, ends: tuple[float, float, float],
                width: float = 0.02) -> tuple[float, float]:
    """(limit, time constant) of an exponential approach ``x_inf - A exp(-t/tau)`` through the
    means over three equally spaced windows ending at ``ends`` (Aitken's delta-squared)."""
    a, b, c = (window_mean(time, x, e, width) for e in ends)
    if not math.isclose(ends[1] - ends[0], ends[2] - ends[1], rel_tol=1e-9):
        raise ValueError(f"the windows must be equally spaced, got {ends}")
    ratio = (c - b) / (b - a)
    limit = c - (c - b) ** 2 / ((c - b) - (b - a))
    tau = (ends[2] - ends[1]) / math.log(1.0 / ratio) if 0 < ratio < 1 else math.nan
    return limit, tau


@dataclass
class EnergyBalance:
    """Energies (J) at every communication point, from t_0.

    ``motor_work`` = sum over steps of the motor torque held over the step times the rotor's
    angle over it (exact: the rotor's input is constant over a step). ``stored`` = kinetic +
    elastic energy gained since t_0, ``dissipated`` = by the shafts' and the mesh's damping and
    the loads' resistance. ``excitation_work`` = the work the mesh excitation (stiffness
    variation k(theta1) and static error e(theta1)) does on each stage, which is not energy of
    any component: GearPairTorsional's inputWork = kinetic + elastic + dissipated - that work
    (its documentation), so it is read from the gear's outputs.

    ``coupling`` = motor_work + excitation_work - stored - dissipated: the input work not found
    in the components (negative: energy the co-simulation created). It is not zero because the
    two sides of a shaft flange integrate different powers over a step: the inertia takes the
    torque T_k held from the last communication point times its own angle increment, the shaft
    takes its own torque T(t) (its twist grows linearly under the held speeds) times the speed
    omega_k held from t_k. Per step, with ``int T dt = H (stiffness (twist_k + twist_k+1)/2 +
    damping (omegaA_k - omegaB_k))``, the flange A (inertia drives the shaft) loses
    ``T_k dthetaA - omegaA_k int T dt`` and the flange B (the shaft drives the inertia) loses
    ``omegaB_k int T dt - T_k dthetaB``; ``interface_defect`` sums these from the
    communication-point values alone, and equals ``coupling`` up to the components' own
    integration error. A zero-order hold of torque against speed: O(H) over a fixed time for
    smooth signals, and 0 as H -> 0.
    """

    time: np.ndarray
    motor_work: np.ndarray
    stored: np.ndarray
    dissipated: np.ndarray
    excitation_work: np.ndarray
    coupling: np.ndarray
    interface_defect: np.ndarray


def energy_balance(system: SystemStructure, result: Result) -> EnergyBalance:
    """The energy balance of a run of ``system`` (recorded with the fmpy or libcosim semantics:
    the torque recorded at t_k is the one held over step k). The motor's work over a step needs
    the angle its rotor turned, so a system whose motor drives a clutch (which has no angle
    output) is refused with ValueError."""
    c = chain(system)
    t = result.time
    rotor = c.elements[0]
    if not isinstance(rotor, Inertia):
        raise ValueError(f"{system.name}: the motor drives {rotor.component}, which has no "
                         "angle output: its work over a step is not known exactly")
    motor_work = np.concatenate([[0.0], np.cumsum(result[f"{c.motor}.torque"][:-1]
                                                  * np.diff(result[f"{rotor.component}.angle"]))])
    kinetic_elastic = np.zeros_like(t)
    dissipated = np.zeros_like(t)
    excitation = np.zeros_like(t)
    defect = np.zeros(len(t) - 1)
    for e in c.elements:
        name = e.component
        if isinstance(e, Inertia):
            kinetic_elastic += result[f"{name}.kineticEnergy"]
            dissipated += result[f"{name}.dissipatedEnergy"]
        elif isinstance(e, Gear):
            own = (result[f"{name}.kineticEnergy"] + result[f"{name}.elasticEnergy"]
                   + result[f"{name}.dissipatedEnergy"])
            kinetic_elastic += result[f"{name}.kineticEnergy"] + result[f"{name}.elasticEnergy"]
            dissipated += result[f"{name}.dissipatedEnergy"]
            excitation += own - result[f"{name}.inputWork"]
        elif isinstance(e, Shaft):
            kinetic_elastic += result[f"{name}.elasticEnergy"]
            dissipated += result[f"{name}.dissipatedEnergy"]
            defect += _shaft_defect(e, result)
        else:
            raise ValueError(f"{system.name}: {name} has no angle outputs for its flanges")
    stored = kinetic_elastic - kinetic_elastic[0]
    excitation = excitation - excitation[0]
    dissipated = dissipated - dissipated[0]
    coupling = motor_work + excitation - stored - dissipated
    return EnergyBalance(t, motor_work, stored, dissipated, excitation, coupling,
                         np.concatenate([[0.0], np.cumsum(defect)]))


def _shaft_defect(s: Shaft, result: Result) -> np.ndarray:
    """Energy created per step at both flanges of a shaft (EnergyBalance's docstring)."""
    h = np.diff(result.time)
    torque, twist = result[f"{s.component}.torque"], result[f"{s.component}.twist"]
    wa, wb = result[s.speed_a][:-1], result[s.speed_b][:-1]

    def angle(speed_port: str) -> np.ndarray:
        component, _, variable = speed_port.partition(".")
        return np.diff(result[f"{component}.{ANGLE_OF[variable]}"])

    integral = h * (s.stiffness * 0.5 * (twist[:-1] + twist[1:]) + s.damping * (wa - wb))
    side_a = torque[:-1] * angle(s.speed_a) - wa * integral  # the inertia gives, the shaft takes
    side_b = wb * integral - torque[:-1] * angle(s.speed_b)  # the shaft gives, the inertia takes
    defect: np.ndarray = side_a + side_b
    return defect


def steady_start(system: SystemStructure) -> dict[str, Value]:
    """Start values ("component.variable") that put the system at its analytic steady state:
    every speed at w/N_i, every shaft at its static twist, every stage at its static mesh
    deflection (theta1 = 0, so e = ea sin(phiE)), and the motor without its start-up ramp.
    Only the mesh excitation and the coupling then move it."""
    c = chain(system)
    ss = steady_state(c)
    values: dict[str, Value] = {f"{c.motor}.rampTime": 0.0}
    for e in c.elements:
        name = e.component
        if isinstance(e, Inertia):
            values[f"{name}.speed"] = ss.speeds[name]
        elif isinstance(e, Shaft):
            values[f"{name}.twist"] = ss.shaft_twists[name]
        elif isinstance(e, Clutch):
            values[f"{name}.w1"] = values[f"{name}.w2"] = ss.speeds[name]
        else:
            w1 = ss.speeds[name]
            dte = ss.static_dte[name] + float(e.static_error(0.0))
            values[f"{name}.omega1"] = w1
            values[f"{name}.omega2"] = w1 / e.stage_ratio
            values[f"{name}.theta2"] = -dte / e.rb2
    return values
