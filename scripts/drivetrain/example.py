"""Start-up of a motor-driven gear pair under load: Motor -> GearPairTorsional -> load.

Runs the coupled system with one of the masters, writes the recorded ports at every
communication point to CSV and draws speeds, torques, mesh force and the contact state over time
to a PNG. Example::

    gearpair drivetrain startup --duration 0.2 --png s.png --csv s.csv

With the defaults (see :mod:`drivetrain.system`) the motor ramps its torque up in 10 ms against a
constant 40 N.m load on the wheel. The load closes the backlash on the drive flanks at once and
turns the drive backwards for the first ~3 ms, until the motor torque exceeds the load referred
to the pinion (20 N.m); then the drive accelerates with a 50 ms time constant towards
omega1 = 750 rad/s. On the way the mesh frequency z1*omega1 approaches the linear mesh natural
frequency sqrt(km/m_e) (dash-dotted lines): the response to the transmission error grows, the
teeth separate (contact 0) and, a little below the linear resonance (the backlash softens the
mesh), rattle across the backlash onto the back flanks (contact -1) with mesh-force peaks of
several kN; after that, a loss of contact once per mesh period persists up to the steady state.
The contact state is sampled at the communication points.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .master import JacobiMaster, Result, Value, result_meta
from .system import GEAR, MOTOR, DrivetrainCase

#: the ports recorded by the example (and written to the CSV)
RECORD: tuple[str, ...] = (f"{GEAR}.omega1", f"{GEAR}.omega2", f"{GEAR}.theta1",
                           f"{GEAR}.theta2", f"{GEAR}.meshForce", f"{GEAR}.dte",
                           f"{GEAR}.meshDeflection", f"{GEAR}.contact", f"{MOTOR}.torque",
                           f"{GEAR}.T1", f"{GEAR}.T2")


def simulate(case: DrivetrainCase, master: str = "fmpy",
             record: Sequence[str] = RECORD) -> Result:
    """Run ``case`` with ``master`` ('fmpy', 'libcosim' or 'ecos'); the recorded ports at every
    communication point (the fmpy master also returns t_0)."""
    if master == "fmpy":
        with JacobiMaster(case.models(), case.step_size, case.start_values(),
                          case.connections(), case.functions(), record,
                          start_time=case.start_time) as m:
            return m.run(case.n_steps)
    load = None if case.load == "constant" else (f"{GEAR}.omega2", f"{GEAR}.T2",
                                                 case.load_law())
    if master == "libcosim":
        from . import libcosim_run
        return libcosim_run.run(case.models(), case.step_size, case.n_steps,
                                case.start_values(), case.connections(), record, load=load)
    if master == "ecos":
        from . import ecos_run
        return ecos_run.run(case.models(), case.step_size, case.n_steps, case.start_values(),
                            case.connections(), record, integer_ports=[f"{GEAR}.contact"],
                            load=load)
    raise ValueError(f"unknown master {master!r}")


def mesh_natural_frequency(case: DrivetrainCase) -> float:
    """sqrt(km/m_e) in rad/s, m_e = I1 I2 / (I1 rb2^2 + I2 rb1^2) (paper eq. 12)."""
    i1, i2, rb1, rb2 = (case.gear_value(n) for n in ("I1", "I2", "rb1", "rb2"))
    m_e = i1 * i2 / (i1 * rb2 ** 2 + i2 * rb1 ** 2)
    return math.sqrt(case.gear_value("km") / m_e)


def summary(case: DrivetrainCase, result: Result) -> dict[str, float]:
    """Measured and predicted numbers of a run."""
    w1, w2 = result[f"{GEAR}.omega1"], result[f"{GEAR}.omega2"]
    contact = result[f"{GEAR}.contact"]
    force = result[f"{GEAR}.meshForce"]
    steady1, steady2 = case.steady_state()
    tail = slice(int(0.9 * len(w1)), None)
    return {
        "omega1_end": float(w1[-1]), "omega2_end": float(w2[-1]),
        "omega1_steady_predicted": steady1, "omega2_steady_predicted": steady2,
        "speed_ratio_tail": float(np.mean(w1[tail]) / np.mean(w2[tail])),
        "gear_ratio": case.ratio,
        "mechanical_time_constant": case.mechanical_time_constant(),
        "mesh_force_max": float(force.max()), "mesh_force_min": float(force.min()),
        "fraction_drive_contact": float(np.mean(contact == 1)),
        "fraction_separated": float(np.mean(contact == 0)),
        "fraction_back_contact": float(np.mean(contact == -1)),
    }


def plot(case: DrivetrainCase, result: Result, path: str | Path, title: str = "") -> None:
    """Speeds, torques, mesh force and contact state over time, one panel each."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t_ms = result.time * 1e3
    w1, w2 = result[f"{GEAR}.omega1"], result[f"{GEAR}.omega2"]
    steady1, steady2 = case.steady_state()
    omega0 = mesh_natural_frequency(case)
    z1 = case.gear_value("z1")
    resonance = omega0 / z1  # pinion speed at which z1 omega1 = omega0
    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(10, 10.5),
                             gridspec_kw={"height_ratios": [3, 2, 3, 1.4]})
    ax = axes[0]
    ax.plot(t_ms, w1, label=r"pinion $\omega_1$")
    ax.plot(t_ms, w2, label=r"wheel $\omega_2$")
    ax.plot(t_ms, w2 * case.ratio, ":", color="k", lw=1,
            label=r"$\omega_2\,r_{b2}/r_{b1}$ (rigid gears: $=\omega_1$)")
    ax.axhline(steady1, color="C0", ls="--", lw=0.8, label=f"steady state {steady1:.0f} rad/s")
    ax.axhline(steady2, color="C1", ls="--", lw=0.8, label=f"steady state {steady2:.0f} rad/s")
    ax.axhline(resonance, color="C3", ls="-.", lw=0.8,
               label=(rf"linear mesh resonance $z_1\omega_1=\sqrt{{k_m/m_e}}$ "
                      f"({resonance:.0f} rad/s)"))
    crossing = np.nonzero(w1 >= resonance)[0]
    if crossing.size:
        for a in axes:
            a.axvline(t_ms[crossing[0]], color="C3", ls="-.", lw=0.8)
    ax.set_ylabel("speed [rad/s]")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)

    ax = axes[1]
    ax.plot(t_ms, result[f"{MOTOR}.torque"], label="motor torque (to T1)")
    ax.plot(t_ms, result[f"{GEAR}.T2"] / case.ratio, label=r"load $T_2\,r_{b1}/r_{b2}$")
    ax.set_ylabel("torque at pinion [N.m]")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)

    ax = axes[2]
    ax.plot(t_ms, result[f"{GEAR}.meshForce"], lw=0.4, color="C2")
    static = result[f"{GEAR}.T2"] / case.gear_value("rb2")
    ax.plot(t_ms, static, "--", color="k", lw=0.8, label=r"static $T_2/r_{b2}$")
    ax.set_ylabel("mesh force [N]")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)

    ax = axes[3]
    ax.step(t_ms, result[f"{GEAR}.contact"], where="post", lw=0.6, color="C4")
    ax.set_yticks([-1, 0, 1], ["back", "free", "drive"])
    ax.set_ylim(-1.4, 1.4)
    ax.set_ylabel("contact")
    ax.set_xlabel("time [ms]")
    ax.grid(alpha=0.3)
    ms = case.step_size * 1e3
    fig.suptitle(title or (f"Motor -> GearPairTorsional start-up, {case.load} load "
                           f"{case.load_torque:g} N.m, communication step {ms:g} ms"))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _parse_value(text: str) -> Value:
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    try:
        return int(text)
    except ValueError:
        return float(text)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of the start-up (``gearpair drivetrain startup``)."""
    p.add_argument("--duration", type=float, default=0.2, help="simulated time [s]")
    p.add_argument("--step", type=float, default=2e-5,
                   help="communication step [s], a whole number of ns (default 2e-5: 10 "
                        "sub-steps of the gear pair, ~20 samples per mesh period)")
    p.add_argument("--load", choices=("constant", "quadratic"), default="constant")
    p.add_argument("--load-torque", type=float, default=None,
                   help="wheel load torque [N.m] (quadratic: reached at --load-speed)")
    p.add_argument("--load-speed", type=float, default=None, help="wheel speed [rad/s] at "
                   "which the quadratic load reaches --load-torque")
    p.add_argument("--set", action="append", default=[], metavar="INSTANCE.VAR=VALUE",
                   help="a start value, e.g. gear.backlash=2e-5 or motor.rampTime=0.02")
    p.add_argument("--master", choices=("fmpy", "libcosim", "ecos"), default="fmpy")
    p.add_argument("--fmu-dir", help="directory of the FMUs (default target/fmu)")
    p.add_argument("-o", "--out", default=None,
                   help="also write the result envelope (JSON: meta and one record per "
                        "communication point)")
    p.add_argument("--png", default="drivetrain_startup.png")
    p.add_argument("--csv", default="drivetrain_startup.csv")


def run(args: argparse.Namespace) -> int:
    """Run the start-up of ``args`` (:func:`add_arguments`), write its files, print the
    summary; ValueError for a malformed ``--set``."""
    if args.fmu_dir:
        os.environ["GEARPAIR_FMU_DIR"] = args.fmu_dir
    case = DrivetrainCase(load=args.load, step_size=args.step, duration=args.duration)
    if args.load_torque is not None:
        case.load_torque = args.load_torque
    if args.load_speed is not None:
        case.load_speed = args.load_speed
    for item in args.set:
        port, sep, value = item.partition("=")
        instance, dot, variable = port.partition(".")
        if not sep or not dot or instance not in (GEAR, MOTOR):
            raise ValueError(f"--set {item!r}: expected gear.VAR=VALUE or motor.VAR=VALUE")
        (case.gear if instance == GEAR else case.motor)[variable] = _parse_value(value)
    result = simulate(case, args.master)
    written = [args.csv, args.png]
    result.to_csv(args.csv)
    plot(case, result, args.png)
    if args.out:
        values = {f"{name}.{k}": v for name, vs in case.start_values().items()
                  for k, v in vs.items()}
        meta = result_meta("drivetrain startup", case.models()[GEAR], case.models(), values,
                           master=args.master, load=case.load, load_torque=case.load_torque,
                           load_speed=case.load_speed, step=case.step_size,
                           duration=case.duration)
        result.to_json(args.out, meta)
        written.append(args.out)
    for key, value in summary(case, result).items():
        print(f"{key:28s} {value:.6g}")
    print("wrote " + " and ".join(written))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m drivetrain.example``: the same as ``gearpair drivetrain startup``."""
    p = argparse.ArgumentParser(prog="python -m drivetrain.example", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(p)
    args = p.parse_args(argv)
    try:
        return run(args)
    except ValueError as e:
        p.error(str(e))


if __name__ == "__main__":
    sys.exit(main())
