"""What ending communication steps at the gear's contact changes does to a drivetrain.

The SSP's system is run with the FMI 3.0 FMUs (``target/fmu/fmi3``, the same instances,
parameters and connections as the SSD) by :class:`~drivetrain.fmi3_master.EarlyReturnMaster`,
once with a fixed communication step H and once with early return allowed for every
GearPairTorsional stage (each contact change a communication point), for several H, against a
reference with a 10x smaller step (with early return, so that its separation instants are
exact; its fixed-step twin is reported too).

The case starts at the analytic steady state (:func:`~drivetrain.ssp_physics.steady_start`)
where, with the default parameters, the teeth separate once per mesh period; after ``settle``
seconds the mesh transient has decayed and the motion repeats every mesh period, so runs can be
compared point by point. (During the start-up's passage through the mesh resonance the rattling
is sensitive to any perturbation and two coupling schemes differ by the size of the force
itself: a point-by-point comparison there says nothing.)

Measured, per run, over ``t >= settle``:

* ``force_rms``: RMS difference of the mesh force from the reference at the grid points both have;
* ``separation_mean`` / ``separation_max``: error of the separation instants (the deflection
  crossing +b downwards): exact communication points with early return, linear interpolation of
  the deflection between the two bracketing points otherwise;
* ``peak_error_mean``: relative error of the largest sampled mesh force between two separations;
* ``mean_force``: the mean of the mesh force at the grid points (the transmitted torque / rb1).

Example::

    study = early_return_study("target/fmu/ssp/Drivetrain.ssp")
    print(markdown_table(study))
    plot(study, "early-return.png")
"""

from __future__ import annotations

import time as clock
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import ssd, ssp_physics
from .fmi3_master import EarlyReturnMaster, fmi3_models
from .master import Result, Value
from .ssd import SystemStructure
from .system import fmu_dir


@dataclass
class Run:
    """One run of the FMI 3.0 system."""

    label: str
    step: float
    early_return: bool
    result: Result
    early_returns: list[tuple[float, str]]
    seconds: float


@dataclass
class Study:
    """The runs, the reference and the measures of each run (module docstring)."""

    system: SystemStructure
    gear: str
    settle: float
    reference: Run
    runs: list[Run]
    measures: dict[str, dict[str, float]] = field(default_factory=dict)


def fmi3_run(system: SystemStructure, step: float, stop: float, early_return: bool,
             parameters: dict[str, Value] | None = None, fmi3_dir: Path | None = None,
             label: str = "") -> Run:
    """The system with its FMI 3.0 FMUs; early return (and event mode) for every gear stage."""
    start_values = system.start_values()
    for port, value in (parameters or {}).items():
        component, _, variable = port.partition(".")
        start_values.setdefault(component, {})[variable] = value
    gears = [g.component for g in ssp_physics.chain(system).of_type(ssp_physics.Gear)]
    models = fmi3_models(system.models(), fmi3_dir or fmu_dir() / "fmi3")
    started = clock.perf_counter()
    with EarlyReturnMaster(models, step, start_values, system.connections,
                           ssd.outputs(system), early_return=gears if early_return else (),
                           event_mode=early_return) as master:
        result = master.run(round(stop / step))
        returns = list(master.early_returns)
    return Run(label or f"{'early' if early_return else 'fixed'} {step:g}", step, early_return,
               result, returns, clock.perf_counter() - started)


def on_boundary(deflection: np.ndarray, half_backlash: float) -> np.ndarray:
    """Points where the deflection is at +-b to 1e-9 b: the early returns' points."""
    tolerance = 1e-9 * half_backlash
    at: np.ndarray = ((np.abs(deflection - half_backlash) <= tolerance)
                      | (np.abs(deflection + half_backlash) <= tolerance))
    return at


def separation_instants(result: Result, gear: ssp_physics.Gear, after: float) -> np.ndarray:
    """When the deflection crosses +b downwards (drive contact -> separated): a communication
    point on the boundary where the points around it are on either side, else the linear
    interpolation between two points on either side."""
    t, gap = result.time, result[f"{gear.component}.meshDeflection"] - gear.half_backlash
    exact = on_boundary(gap + gear.half_backlash, gear.half_backlash)
    out = []
    for i in range(1, len(t) - 1):
        if exact[i]:
            if gap[i - 1] > 0 > gap[i + 1]:
                out.append(t[i])
        elif not exact[i + 1] and gap[i] > 0 > gap[i + 1]:
            out.append(t[i] + (t[i + 1] - t[i]) * gap[i] / (gap[i] - gap[i + 1]))
    instants = np.asarray(out)
    return instants[instants > after]


def region_entered(result: Result, gear: ssp_physics.Gear) -> np.ndarray:
    """The contact region at each communication point from the deflection: +1 above b, -1
    below -b, 0 between, and at an early return (on +-b) the region of the point after it,
    the one entered. (GearPairTorsional's own ``contact`` output there is the region of the
    deflection as rounded at the crossing: the region left about half the time.)"""
    delta, b = result[f"{gear.component}.meshDeflection"], gear.half_backlash
    region = np.where(delta > b, 1, np.where(delta < -b, -1, 0))
    at = on_boundary(delta, b)
    for i in reversed(np.nonzero(at)[0]):
        if i + 1 < len(region):
            region[i] = region[i + 1]
    return region


def on_grid(result: Result, step: float) -> np.ndarray:
    """The communication points that are grid points k H (not early returns)."""
    k = np.round(result.time / step)
    grid: np.ndarray = np.abs(result.time - k * step) <= 1e-9 * step
    return grid


def measures(run: Run, reference: Run, gear: ssp_physics.Gear, settle: float) -> dict[str, float]:
    """The measures of the module docstring for one run."""
    force = f"{gear.component}.meshForce"
    grid = on_grid(run.result, run.step) & (run.result.time >= settle)
    times = run.result.time[grid]
    index = {round(t * 1e9): i for i, t in enumerate(reference.result.time)}
    common = [(i, index[round(t * 1e9)]) for i, t in zip(np.nonzero(grid)[0], times)
              if round(t * 1e9) in index]
    mine, theirs = (np.array(ix) for ix in zip(*common))
    error = run.result[force][mine] - reference.result[force][theirs]
    ref_sep = separation_instants(reference.result, gear, settle)
    sep = separation_instants(run.result, gear, settle)
    n = min(len(sep), len(ref_sep))
    sep_error = np.abs(sep[:n] - ref_sep[:n]) if len(sep) == len(ref_sep) else np.array([np.inf])
    peaks: list[float] = []
    ref_peaks: list[float] = []
    for a, b in zip(ref_sep[:-1], ref_sep[1:]):
        for result, out in ((run.result, peaks), (reference.result, ref_peaks)):
            m = (result.time > a) & (result.time < b)
            out.append(result[force][m].max())
    peak_error = np.asarray(peaks) / np.asarray(ref_peaks) - 1.0
    return {
        "force_rms": float(np.sqrt(np.mean(error ** 2))),
        "force_max": float(np.max(np.abs(error))),
        "separations": float(len(sep)),
        "separation_mean": float(np.mean(sep_error)),
        "separation_max": float(np.max(sep_error)),
        "peak_error_mean": float(np.mean(peak_error)),
        "mean_force": float(np.mean(run.result[force][grid])),
        "points": float(len(run.result.time)),
        "early_returns": float(len(run.early_returns)),
        "seconds": run.seconds,
    }


def early_return_study(ssp: str | Path, steps: Sequence[float] = (1e-4, 5e-5, 2.5e-5),
                       reference_step: float = 1e-5, stop: float = 0.05, settle: float = 0.02,
                       fmi3_dir: Path | None = None) -> Study:
    """Fixed step against early return at each H, both against the reference (module
    docstring). The first gear stage is measured."""
    system = ssd.load(ssp)
    gear = ssp_physics.chain(system).of_type(ssp_physics.Gear)[0]
    start = ssp_physics.steady_start(system)
    reference = fmi3_run(system, reference_step, stop, True, start, fmi3_dir,
                         label=f"reference: early {reference_step:g}")
    runs = [fmi3_run(system, reference_step, stop, False, start, fmi3_dir)]
    for h in steps:
        runs += [fmi3_run(system, h, stop, False, start, fmi3_dir),
                 fmi3_run(system, h, stop, True, start, fmi3_dir)]
    study = Study(system, gear.component, settle, reference, runs)
    for run in runs:
        study.measures[run.label] = measures(run, reference, gear, settle)
    return study


def markdown_table(study: Study) -> str:
    """The measures as a Markdown table."""
    lines = ["| run | communication points (early returns) | mesh force RMS error [N] | "
             "separation instant error mean / max [us] | peak force error (mean) | "
             "mean force [N] | time [s] |", "|---|---|---|---|---|---|---|"]
    for label, m in study.measures.items():
        lines.append(f"| {label} | {m['points']:.0f} ({m['early_returns']:.0f}) | "
                     f"{m['force_rms']:.2f} | {m['separation_mean'] * 1e6:.2f} / "
                     f"{m['separation_max'] * 1e6:.2f} | {m['peak_error_mean'] * 100:+.2f} % | "
                     f"{m['mean_force']:.2f} | {m['seconds']:.2f} |")
    return "\n".join(lines)


def plot(study: Study, path: str | Path, span: float = 1.3e-3) -> None:
    """Mesh force and contact around separations (reference, fixed step and early return at
    the largest H), and the errors against the step."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    gear = ssp_physics.chain(study.system).of_type(ssp_physics.Gear)[0]
    coarse = max(r.step for r in study.runs)
    fixed = next(r for r in study.runs if r.step == coarse and not r.early_return)
    early = next(r for r in study.runs if r.step == coarse and r.early_return)
    end = fixed.result.time[-1]
    window = (end - span, end)
    fig = plt.figure(figsize=(10, 7.5))
    grid = fig.add_gridspec(3, 2, height_ratios=[2.2, 1, 1.6])
    force = fig.add_subplot(grid[0, :])
    contact = fig.add_subplot(grid[1, :], sharex=force)
    styles: tuple[tuple[Run, dict[str, Any]], ...] = (
        (study.reference, dict(color="k", lw=0.8)),
        (fixed, dict(color="C0", marker="o", ms=4, lw=1)),
        (early, dict(color="C3", marker="s", ms=3.5, lw=1, ls="--")))
    for run, style in styles:
        r = run.result
        m = (r.time >= window[0]) & (r.time <= window[1])
        t_ms = r.time[m] * 1e3
        force.plot(t_ms, r[f"{gear.component}.meshForce"][m], label=run.label, **style)
        contact.step(t_ms, region_entered(r, gear)[m], where="post",
                     color=style["color"], lw=1, ls=style.get("ls", "-"))
    for t_sep in separation_instants(study.reference.result, gear, window[0]):
        if t_sep <= window[1]:
            for ax in (force, contact):
                ax.axvline(t_sep * 1e3, color="0.6", lw=0.6, ls=":")
    force.set_ylabel("mesh force [N]")
    force.legend(fontsize=8, loc="upper right")
    force.set_title(f"{study.system.name}, {gear.component}: steady state, teeth separating once "
                    f"per mesh period (dotted: reference separation instants)", fontsize=10)
    contact.set_yticks([0, 1], ["free", "drive"])
    contact.set_ylabel("contact entered")
    contact.set_xlabel("time [ms]")
    for col, (key, label, scale) in enumerate((("force_rms", "mesh force RMS error [N]", 1.0),
                                               ("separation_mean",
                                                "separation instant error [us]", 1e6))):
        ax = fig.add_subplot(grid[2, col])
        for early_return, color, name in ((False, "C0", "fixed step"),
                                          (True, "C3", "early return")):
            runs = [r for r in study.runs if r.early_return == early_return
                    and r.step != study.reference.step]
            ax.loglog([r.step for r in runs], [study.measures[r.label][key] * scale
                                               for r in runs], "o-", color=color, label=name)
        ax.set_xlabel("communication step H [s]")
        ax.set_ylabel(label, fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
