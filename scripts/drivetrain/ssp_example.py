"""The example of an SSP drivetrain: start-up, steady state and each stage's dynamic
transmission error, as numbers (:func:`summary`) and one figure (:func:`plot`).

The start-up comes from the SSP's default experiment (any master); the close-up of the dynamic
transmission error from a short second run with the fmpy master and a 10x finer communication
step, started at the analytic steady state (:func:`~drivetrain.ssp_physics.steady_start`), so
that a few mesh periods are resolved (the SSP's 1e-4 s step samples a 0.42 ms mesh period only
about four times).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import ssp_masters, ssp_physics
from .master import Result
from .ssd import SystemStructure
from .ssp_physics import Gear, Inertia, Shaft


def tail_windows(result: Result, width: float = 0.1) -> tuple[float, float, float]:
    """The ends of the three windows used to extrapolate the steady state: the last 40 % of the
    run in two equal spans (at most 0.2 s each)."""
    end = float(result.time[-1])
    span = min(0.2, 0.2 * (end - float(result.time[0])))
    return end - 2 * span, end - span, end


def summary(system: SystemStructure, result: Result,
            energy: bool = True) -> dict[str, float]:
    """Measured against predicted: the steady state extrapolated from the run's tail, the
    start-up time constant, shaft twists, mean mesh forces, the transmission error's mean and
    the separations, and (``energy``) the energy balance at the end. The energy balance needs
    the torques held over each step, which the fmpy master and libcosim record; Ecos records the
    feedthrough outputs after its transfer, so leave it out for Ecos runs."""
    c = ssp_physics.chain(system)
    ss = ssp_physics.steady_state(c)
    ends = tail_windows(result)
    width = min(0.1, ends[2] - ends[1])
    t = result.time
    out: dict[str, float] = {}
    rotor = c.elements[0].component
    speed, tau = ssp_physics.extrapolate(t, result[f"{rotor}.speed"], ends, width)
    out.update({"motor_speed_predicted": ss.motor_speed, "motor_speed_extrapolated": speed,
                "motor_speed_end": float(result[f"{rotor}.speed"][-1]),
                "time_constant_predicted": ssp_physics.time_constant(c),
                "time_constant_measured": tau})
    tail = t > ends[2] - width
    for e in c.elements:
        name = e.component
        if isinstance(e, Shaft):
            twist, _ = ssp_physics.extrapolate(t, result[f"{name}.twist"], ends, width)
            out[f"{name}.twist_predicted"] = ss.shaft_twists[name]
            out[f"{name}.twist_extrapolated"] = twist
        elif isinstance(e, Gear):
            dte = result[f"{name}.dte"][tail]
            out[f"{name}.mesh_force_predicted"] = ss.mesh_forces[name]
            out[f"{name}.mesh_force_tail_mean"] = float(np.mean(result[f"{name}.meshForce"][tail]))
            out[f"{name}.dte_static"] = ss.static_dte[name]
            out[f"{name}.dte_tail_mean"] = float(np.mean(dte))
            out[f"{name}.dte_tail_min"] = float(np.min(dte))
            out[f"{name}.dte_tail_max"] = float(np.max(dte))
            contact = result[f"{name}.contact"][tail]
            for code, label in ((1, "drive"), (0, "separated"), (-1, "back")):
                out[f"{name}.fraction_{label}"] = float(np.mean(contact == code))
    if not energy:
        return out
    balance = ssp_physics.energy_balance(system, result)
    out.update({"motor_work": float(balance.motor_work[-1]),
                "stored_energy": float(balance.stored[-1]),
                "dissipated_energy": float(balance.dissipated[-1]),
                "excitation_work": float(balance.excitation_work[-1]),
                "coupling_defect": float(balance.coupling[-1]),
                "coupling_defect_from_interfaces": float(balance.interface_defect[-1])})
    return out


def close_up(system: SystemStructure, step: float | None = None, stop: float = 0.01) -> Result:
    """A short run from the analytic steady state with a fine step (module docstring)."""
    fine = step or (system.experiment.step_size or 1e-4) / 10
    return ssp_masters.run_fmpy(system, stop=stop, step=fine,
                                parameters=ssp_physics.steady_start(system))


def plot(system: SystemStructure, result: Result, path: str | Path,
         fine: Result | None = None, title: str = "") -> None:
    """Speeds, shaft torques, each stage's transmission error over the run and in close-up."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = ssp_physics.chain(system)
    ss = ssp_physics.steady_state(c)
    tau = ssp_physics.time_constant(c)
    gears = c.of_type(Gear)
    fine = close_up(system) if fine is None else fine
    fig = plt.figure(figsize=(10, 11))
    grid = fig.add_gridspec(4, len(gears), height_ratios=[2.2, 1.6, 1.6, 1.8])
    t = result.time

    ax = fig.add_subplot(grid[0, :])
    for e in c.of_type(Inertia) + gears:
        speed = result[f"{e.component}.speed" if isinstance(e, Inertia)
                       else f"{e.component}.omega1"]
        ax.plot(t, speed * e.ratio, lw=1, label=f"{e.component} x {e.ratio:g}")
    ax.axhline(ss.motor_speed, color="k", ls="--", lw=0.8,
               label=f"steady state {ss.motor_speed:.2f} rad/s")
    rotor = result[f"{c.elements[0].component}.speed"]
    t_a = min(3 * tau, 0.5 * float(t[-1]))
    k = int(np.searchsorted(t, t_a))
    approach = ss.motor_speed - (ss.motor_speed - rotor[k]) * np.exp(-(t[k:] - t[k]) / tau)
    ax.plot(t[k:], approach, ":", color="k", lw=1.5,
            label=f"exp(-t/tau) from t = {t_a:.2f} s, tau = {tau * 1e3:.1f} ms (linearised)")
    for g in gears:
        resonance = g.mesh_natural_frequency() / g.z1 * g.ratio
        ax.axhline(resonance, color="C3", ls="-.", lw=0.7)
        ax.text(t[-1], resonance, f" {g.component}: z1 w1 = sqrt(km/m_e)", fontsize=7,
                va="bottom", ha="right", color="C3")
    ax.set_ylabel("speed x ratio to the motor [rad/s]")
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3)

    ax = fig.add_subplot(grid[1, :], sharex=fig.axes[0])
    for i, s in enumerate(c.of_type(Shaft)):
        ax.plot(t, result[f"{s.component}.twist"] * s.stiffness, lw=0.6, color=f"C{i}",
                label=f"{s.component}: stiffness x twist")
        ax.axhline(ss.shaft_torques[s.component], color=f"C{i}", ls="--", lw=0.8)
    ax.set_ylabel("shaft torque [N.m]")
    ax.set_xlabel("time [s]")
    ax.legend(fontsize=8, loc="upper right", title="dashed: steady state", title_fontsize=8)
    ax.grid(alpha=0.3)

    ft = fine.time
    span = max(4 * 2 * math.pi / (g.z1 * ss.speeds[g.component]) for g in gears)
    window = ft >= ft[-1] - span
    for col, g in enumerate(gears):
        name = g.component
        ax = fig.add_subplot(grid[2, col], sharex=fig.axes[0])
        ax.plot(t, result[f"{name}.dte"] * 1e6, lw=0.3, color="C2")
        ax.axhline(ss.static_dte[name] * 1e6, color="k", ls="--", lw=0.8,
                   label=f"static b + T1/(rb1 km) = {ss.static_dte[name] * 1e6:.2f} um")
        ax.axhline(g.half_backlash * 1e6, color="0.5", lw=0.6)
        ax.axhline(-g.half_backlash * 1e6, color="0.5", lw=0.6)
        ax.set_ylabel(f"{name} DTE [um]")
        ax.set_xlabel("time [s]")
        ax.legend(fontsize=7, loc="lower right")
        ax.grid(alpha=0.3)

        ax = fig.add_subplot(grid[3, col])
        t_ms = ft[window] * 1e3
        error = g.static_error(fine[f"{name}.theta1"][window])
        ax.plot(t_ms, fine[f"{name}.dte"][window] * 1e6, color="C2", label="DTE")
        ax.plot(t_ms, (error + g.half_backlash) * 1e6, color="0.4", lw=0.8, ls="--",
                label="e + b (contact above)")
        ax.plot(t_ms, (error - g.half_backlash) * 1e6, color="0.4", lw=0.8, ls=":",
                label="e - b (back contact below)")
        ax.axhline(ss.static_dte[name] * 1e6, color="k", ls="--", lw=0.8)
        mean = float(np.mean(fine[f"{name}.dte"][ft >= ft[-1] / 2]))
        ax.axhline(mean * 1e6, color="C2", ls="-.", lw=0.8, label=f"mean {mean * 1e6:.2f} um")
        ax.set_xlabel("time [ms] (steady-state start, step / 10)")
        ax.set_ylabel(f"{name} DTE [um]")
        ax.legend(fontsize=7, loc="lower right", ncol=2)
        ax.grid(alpha=0.3)
    fig.suptitle(title or f"{system.name}: start-up from rest, steady state and dynamic "
                 "transmission error", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=72)
    plt.close(fig)
