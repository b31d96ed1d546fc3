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
from ctypes import POINTER, c_double, c_int, c_int64, c_size_t, c_uint32
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

from . import ssd
from .master import JacobiMaster, Result, Value, to_ticks
from .ssd import SystemStructure

MASTERS = ("fmpy", "libcosim", "ecos")


class MasterUnavailable(RuntimeError):
    """The master's Python package or native library cannot be loaded; the message says why."""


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


def _libcosim() -> dict[str, Any]:
    try:
        from libcosimpy.CosimEnums import CosimVariableType
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy._internal import get_last_error_message, libcosimc, wrap_function
    except (ImportError, OSError) as e:
        raise MasterUnavailable(f"libcosimpy cannot be loaded: {e}") from e
    return dict(CosimVariableType=CosimVariableType, CosimExecution=CosimExecution,
                CosimLogLevel=CosimLogLevel, log_output_level=log_output_level,
                CosimObserver=CosimObserver, last_error=get_last_error_message,
                libcosimc=libcosimc, wrap_function=wrap_function)


def _samples_reader(lc: dict[str, Any], observer: Any, kind: str) -> Callable[..., np.ndarray]:
    """A reader of a time series from step 0 on. (libcosimpy 0.0.6's own reader trims the
    samples by counting step numbers equal to 0, which drops the last sample as soon as the
    initial one, step 0, is among them; so the C function is called directly.)"""
    c_type = c_double if kind == "real" else c_int
    fn = lc["wrap_function"](lib=lc["libcosimc"](),
                             funcname=f"cosim_observer_slave_get_{kind}_samples",
                             argtypes=[POINTER(lc["CosimObserver"]), c_int, c_uint32, c_int64,
                                       c_size_t, POINTER(c_type), POINTER(c_int64),
                                       POINTER(c_int64)], restype=c_int64)
    pointer = observer._CosimObserver__ptr  # noqa: SLF001 -- the observer's C handle

    def read(index: int, reference: int, count: int) -> tuple[np.ndarray, np.ndarray]:
        values, steps, times = (c_type * count)(), (c_int64 * count)(), (c_int64 * count)()
        got = fn(pointer, index, reference, 0, count, values, steps, times)
        if got != count or list(steps[:2]) != [0, 1][:count]:
            raise RuntimeError(f"libcosim returned {got} samples of {count} "
                               f"({lc['last_error']()})")
        return np.asarray(times[:], dtype=np.int64), np.asarray(values[:], dtype=float)

    return read


def run_libcosim(system: SystemStructure, stop: float | None = None,
                 step: float | None = None) -> Result:
    """The system under libcosim, loaded from the SSP file alone."""
    lc = _libcosim()
    lc["log_output_level"](lc["CosimLogLevel"].WARNING)
    _, h, n = experiment(system, stop, step)
    execution = lc["CosimExecution"].from_ssp_file(str(system.path),
                                                   step_size=to_ticks(h, "the step"))
    observer = lc["CosimObserver"].create_time_series(n + 1)
    if not execution.add_observer(observer):
        raise RuntimeError(f"libcosim observer: {lc['last_error']()}")
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    kinds = {"Real": (lc["CosimVariableType"].REAL, "real"),
             "Integer": (lc["CosimVariableType"].INTEGER, "integer")}
    ports = []
    for port in ssd.outputs(system):
        component, _, name = port.partition(".")
        refs = {v.name.decode(): v.reference for v in execution.slave_variables(index[component])}
        kind = ssd.variable(system, port).type
        if kind not in kinds:
            raise ValueError(f"{port}: outputs of type {kind} are not recorded")
        if not observer.start_time_series(index[component], refs[name], kinds[kind][0]):
            raise RuntimeError(f"libcosim cannot observe {port}: {lc['last_error']()}")
        ports.append((port, index[component], refs[name], kinds[kind][1]))
    if not execution.step(n):
        raise RuntimeError(f"libcosim failed: {lc['last_error']()}")
    readers = {k: _samples_reader(lc, observer, k) for k in ("real", "integer")}
    values: dict[str, np.ndarray] = {}
    times = None
    for port, i, ref, kind in ports:
        ticks, values[port] = readers[kind](i, ref, n + 1)
        times = ticks if times is None else times
    del observer, execution
    assert times is not None
    return Result(times / 1e9, values)


def run_ecos(system: SystemStructure, stop: float | None = None,
             step: float | None = None) -> Result:
    """The system under Ecos, loaded from the SSP file alone."""
    try:
        from ecospy import EcosLib, EcosSimulation
    except OSError as e:  # the native libecosc could not be loaded
        raise MasterUnavailable(
            f"ecospy cannot load its native library libecosc.so: {e}. It needs Intel TBB: on "
            "Debian/Ubuntu `apt-get install -y libtbb12`.") from e
    EcosLib.set_log_level("warn")
    _, h, n = experiment(system, stop, step)
    ports = ssd.outputs(system)
    integer = {p for p in ports if ssd.variable(system, p).type == "Integer"}
    names = [p.replace(".", "::", 1) for p in ports]
    sim = EcosSimulation(ssp_path=str(system.path), step_size=h)
    try:
        parameter_set = system.parameter_set_names[0] if system.parameter_set_names else None
        if len(system.parameter_set_names) > 1:
            raise ValueError(f"{system.path}: Ecos applies one parameter set by name; this "
                             f"system has {system.parameter_set_names}")
        if not sim.init(system.experiment.start_time, parameter_set):
            raise RuntimeError(f"Ecos init failed: {EcosLib.get_last_error()}")
        readers = [sim.get_integer if p in integer else sim.get_real for p in ports]
        times = [sim.get_time()]
        rows = [[read(name) for read, name in zip(readers, names)]]
        for _ in range(n):
            times.append(sim.step(1))
            rows.append([read(name) for read, name in zip(readers, names)])
        sim.terminate()
    finally:
        sim.free()
    data = np.asarray(rows, dtype=float)
    return Result(np.asarray(times), {p: data[:, i] for i, p in enumerate(ports)})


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
