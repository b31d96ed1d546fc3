"""One SSP system under three fixed-step masters, with one result type.

* ``fmpy``: :class:`~drivetrain.master.JacobiMaster` over the FMUs the SSD names (libcosim's
  coupling: Jacobi, the inputs of step k+1 are the outputs read right after step k);
* ``libcosim``: ``CosimExecution.from_ssp_file`` on the ``.ssp`` (or directory) alone: libcosim
  reads the components, parameter sets, connections and the OSP step-size annotation itself;
  the values come from a time-series observer (the initial values are its step 0);
* ``ecos``: ``EcosSimulation(ssp_path=...)`` on the SSP alone, initialised with its parameter
  set (``initialValues``), stepped one communication step at a time.

Every run returns a :class:`~drivetrain.master.Result`: ``time`` (t_0 included) and every output
of every component as ``"component.variable"``.

What differs between them, and why (see also :func:`feedthrough_outputs`):

* libcosim and the fmpy master compute the communication points from an integer count of
  nanoseconds; Ecos adds ``t += H`` in floating point (after 10^4 steps of 1e-4 s its time is
  0.9999999999999062). The FMUs snap their sub-step grids to the time they are given, so the
  states differ only in the last bits (the Shaft integrates exactly over the time it is given,
  and a few of those ~1e-17 s steps add up).
* Ecos reads the outputs again after it has transferred the connections and set the new
  inputs, so an output with direct feedthrough (``motor.torque``, the shafts' ``torque``)
  reflects the inputs of the *next* step; libcosim and the fmpy master record it as it was right
  after the step. The values sent over the connections are the same in all three.
"""

from __future__ import annotations

import math
import time as clock
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from . import ssd
from .master import JacobiMaster, MasterUnavailable, Result, Value, to_ticks
from .ssd import SystemStructure

__all__ = ["MASTERS", "MasterUnavailable", "Run", "experiment", "feedthrough_outputs",
           "run", "run_ecos", "run_fmpy", "run_libcosim", "state_outputs"]

MASTERS = ("fmpy", "libcosim", "ecos")


@dataclass(frozen=True)
class Run:
    """A result and how long the run took (wall clock, seconds, the FMUs' loading included)."""

    result: Result
    seconds: float
    master: str


def experiment(system: SystemStructure, stop: float | None = None,
               step: float | None = None) -> tuple[float, float, int]:
    """(stop time, communication step, number of steps): the arguments, else the SSD's default
    experiment. The stop time must be a whole number of steps."""
    stop = system.experiment.stop_time if stop is None else stop
    step = system.experiment.step_size if step is None else step
    if stop is None or step is None:
        raise ValueError(f"{system.path}: no default stop time / step size; give --stop / --step")
    start = system.experiment.start_time
    n = round((stop - start) / step)
    if n < 1 or not math.isclose(start + n * step, stop, rel_tol=1e-9, abs_tol=1e-12):
        raise ValueError(f"the run {start}..{stop} s is not a whole number of {step} s steps")
    to_ticks(step, "the communication step")
    return stop, step, n


def feedthrough_outputs(system: SystemStructure) -> list[str]:
    """The outputs that depend directly on an input of their FMU (ModelStructure): their
    recorded values depend on when a master reads them (see the module docstring)."""
    out = []
    for name, component in system.components.items():
        md = ssd.model_description(component.fmu)
        for unknown in md.outputs:
            if any(d.causality == "input" for d in (unknown.dependencies or [])):
                out.append(f"{name}.{unknown.variable.name}")
    return out


def state_outputs(system: SystemStructure) -> list[str]:
    """The outputs that are not feedthrough: functions of the FMUs' states."""
    feedthrough = set(feedthrough_outputs(system))
    return [p for p in ssd.outputs(system) if p not in feedthrough]


def run_fmpy(system: SystemStructure, stop: float | None = None, step: float | None = None,
             parameters: Mapping[str, Value] | None = None, running_time: bool = False) -> Result:
    """The system under the fmpy Jacobi master; ``parameters`` ("component.variable" -> value)
    override the SSD's parameter sets; ``running_time`` counts time as Ecos does."""
    _, h, n = experiment(system, stop, step)
    start_values = system.start_values()
    for port, value in (parameters or {}).items():
        component, _, variable = port.partition(".")
        start_values.setdefault(component, {})[variable] = value
    with JacobiMaster(system.models(), h, start_values, system.connections,
                      record=ssd.outputs(system),
                      start_time=system.experiment.start_time,
                      running_time=running_time) as master:
        return master.run(n)


def run_libcosim(system: SystemStructure, stop: float | None = None,
                 step: float | None = None) -> Result:
    """The system under libcosim, loaded from the SSP file alone
    (:func:`drivetrain.libcosim_run.run_ssp`)."""
    from . import libcosim_run

    _, h, n = experiment(system, stop, step)
    return libcosim_run.run_ssp(system, h, n)


def run_ecos(system: SystemStructure, stop: float | None = None,
             step: float | None = None) -> Result:
    """The system under Ecos, loaded from the SSP file alone
    (:func:`drivetrain.ecos_run.run_ssp`)."""
    from . import ecos_run

    _, h, n = experiment(system, stop, step)
    return ecos_run.run_ssp(system, h, n)


def run(system: SystemStructure | str, master: str = "fmpy", stop: float | None = None,
        step: float | None = None) -> Run:
    """Run ``system`` (parsed or a path) with ``master`` ('fmpy', 'libcosim', 'ecos'), timed."""
    if not isinstance(system, SystemStructure):
        system = ssd.load(system)
    runners: dict[str, Callable[..., Result]] = {"fmpy": run_fmpy, "libcosim": run_libcosim,
                                                 "ecos": run_ecos}
    if master not in runners:
        raise ValueError(f"unknown master {master!r}; choose one of {', '.join(MASTERS)}")
    started = clock.perf_counter()
    result = runners[master](system, stop, step)
    return Run(result, clock.perf_counter() - started, master)
