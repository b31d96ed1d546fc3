"""The drivetrain case: Motor -> GearPairTorsional -> load, its parameters and couplings.

Port conventions (SI units; the FMUs carry ``unit`` attributes and UnitDefinitions):

=========================  ==========  ===========================================================
port                       unit        meaning
=========================  ==========  ===========================================================
``motor.speed``            rad/s       input: shaft speed, fed by ``gear.omega1``
``motor.torque``           N.m         output: driving torque, direct feedthrough from ``speed``
``gear.T1``                N.m         input: driving torque on the pinion (positive drives)
``gear.T2``                N.m         input: load torque on the wheel (positive resists)
``gear.omega1/omega2``     rad/s       outputs: pinion / wheel speed (same sense of rotation)
``gear.theta1/theta2``     rad         outputs: pinion / wheel angle
``gear.meshForce``         N           output: dynamic mesh force along the line of action
``gear.contact``           --          output: +1 drive side, 0 separated, -1 back side
=========================  ==========  ===========================================================

Torque in, speed out: the gear pair takes torques and gives speeds, so it couples to any drive or
load with the opposite causality without algebraic loops (none of its outputs depends directly
on an input). At steady state ``T1 = T2 * rb1 / rb2`` and ``omega1 / omega2 = rb2 / rb1``.

The FMUs are looked up in the directory named by the environment variable ``GEARPAIR_FMU_DIR``,
else in ``target/fmu`` of the repository (or of the current directory, for an installed
package).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from .master import Connection, Function, Value

GEAR = "gear"
MOTOR = "motor"


def fmu_dir() -> Path:
    """Where the FMUs are: ``$GEARPAIR_FMU_DIR``, else ``target/fmu`` of the source tree, else
    ``target/fmu`` under the current directory (:func:`gearpair.driver.default_fmu_dir`)."""
    from gearpair.driver import default_fmu_dir

    return Path(default_fmu_dir())


def fmu_path(model: str) -> Path:
    """The FMU file of a model identifier (``GearPair``, ``GearPairTorsional``, ``Motor``)."""
    return fmu_dir() / f"{model}.fmu"


@functools.cache
def fmu_start_values(model: str) -> dict[str, float]:
    """Start values of a model's variables, read from its FMU's model description."""
    from fmpy import read_model_description
    md = read_model_description(str(fmu_path(model)), validate=False)
    out: dict[str, float] = {}
    for v in md.modelVariables:
        if v.start is not None and v.type in ("Real", "Integer"):
            out[v.name] = float(v.start)
    return out


#: A start-up towards the mesh resonance: the pinion settles at 750 rad/s, so the mesh frequency
#: z1*omega1 = 15 krad/s ends a little above the linear mesh natural frequency sqrt(km/m_e) =
#: 13.4 krad/s (omega1 = 671 rad/s). Near it the inertial transmission-error excitation
#: m_e*ea*(z1*omega1)^2 ~ 600 N, amplified up to 1/(2 xi) = 10 times, exceeds the 667 N mean mesh
#: force, so the teeth separate. Mechanical time constant (I1 + I2 (rb1/rb2)^2) * noLoadSpeed /
#: stallTorque = 0.05 s, so 0.2 s (1e5 sub-steps of 2 us) show the whole start-up.
#: The Motor FMU's own defaults (stallTorque 80 N.m, noLoadSpeed 1000 rad/s, rampTime 0.01 s) are
#: this start-up; nothing to override.
MOTOR_DEFAULTS: dict[str, float] = {}
LOAD_TORQUE = 40.0
#: the wheel speed at which a quadratic load reaches ``load_torque``
LOAD_SPEED = 375.0


@dataclass
class DrivetrainCase:
    """One drivetrain co-simulation: parameters, load law, communication step and duration.

    ``load`` is ``"constant"`` (``T2 = load_torque``, a start value of the gear FMU) or
    ``"quadratic"`` (a fan-like ``T2 = load_torque * (omega2/load_speed) * |omega2/load_speed|``,
    a :class:`~drivetrain.master.Function` evaluated at the communication points; fmpy master
    only).
    """

    gear: dict[str, Value] = field(default_factory=dict)
    motor: dict[str, Value] = field(default_factory=lambda: dict(MOTOR_DEFAULTS))
    load: str = "constant"
    load_torque: float = LOAD_TORQUE
    load_speed: float = LOAD_SPEED
    step_size: float = 1e-4
    duration: float = 0.2
    start_time: float = 0.0

    def __post_init__(self) -> None:
        if self.load not in ("constant", "quadratic"):
            raise ValueError(f"load must be 'constant' or 'quadratic', got {self.load!r}")

    # -- structure ----------------------------------------------------------------------------
    @property
    def n_steps(self) -> int:
        """Communication steps in ``duration``."""
        return round(self.duration / self.step_size)

    def models(self) -> dict[str, Path]:
        """Instance name -> FMU file."""
        return {MOTOR: fmu_path("Motor"), GEAR: fmu_path("GearPairTorsional")}

    def connections(self) -> list[Connection]:
        """Motor torque drives the pinion; the pinion speed feeds the motor."""
        return [Connection(f"{MOTOR}.torque", f"{GEAR}.T1"),
                Connection(f"{GEAR}.omega1", f"{MOTOR}.speed")]

    def start_values(self) -> dict[str, dict[str, Value]]:
        """Start values per instance (the constant load torque among them)."""
        gear = dict(self.gear)
        if self.load == "constant":
            gear["T2"] = self.load_torque
        return {MOTOR: dict(self.motor), GEAR: gear}

    def load_law(self) -> Callable[[float], float]:
        """T2 as a function of the wheel speed omega2."""
        if self.load == "constant":
            return lambda omega2: self.load_torque
        return lambda omega2: (self.load_torque * (omega2 / self.load_speed)
                               * abs(omega2 / self.load_speed))

    def functions(self) -> list[Function]:
        """The speed-dependent load as a function block (empty for a constant load)."""
        if self.load == "constant":
            return []
        law = self.load_law()
        return [Function((f"{GEAR}.omega2",), f"{GEAR}.T2", lambda t, omega2: law(omega2))]

    # -- physics ------------------------------------------------------------------------------
    def gear_value(self, name: str) -> float:
        """A gear parameter of this case (the FMU's start value unless overridden)."""
        if name in self.gear:
            return float(self.gear[name])
        return fmu_start_values("GearPairTorsional")[name]

    def motor_value(self, name: str) -> float:
        """A motor parameter of this case (the FMU's start value unless overridden)."""
        if name in self.motor:
            return float(self.motor[name])
        return fmu_start_values("Motor")[name]

    @property
    def ratio(self) -> float:
        """Gear ratio rb2/rb1 = omega1/omega2 of rigid gears."""
        return self.gear_value("rb2") / self.gear_value("rb1")

    def steady_state(self) -> tuple[float, float]:
        """(omega1, omega2) where the motor torque balances the load through the ratio:
        ``stallTorque (1 - omega1/noLoadSpeed) = T2(omega1/ratio) / ratio``."""
        s, n, r = (self.motor_value("stallTorque"), self.motor_value("noLoadSpeed"), self.ratio)
        if self.load == "constant":
            omega1 = n * (1.0 - self.load_torque / (r * s))
        else:
            # s (1 - w/n) = c (w/(r ws))^2 / r  with c = load_torque, ws = load_speed, w >= 0
            a = self.load_torque / (r * (r * self.load_speed) ** 2)
            b = s / n
            omega1 = (-b + math.sqrt(b * b + 4.0 * a * s)) / (2.0 * a)
        return omega1, omega1 / r

    def mechanical_time_constant(self) -> float:
        """(I1 + I2/ratio^2) * noLoadSpeed / stallTorque: the start-up time scale."""
        inertia = self.gear_value("I1") + self.gear_value("I2") / self.ratio ** 2
        return inertia * self.motor_value("noLoadSpeed") / self.motor_value("stallTorque")
