"""The drivetrain and the SSP systems under libcosim (libcosimpy), for comparison with
:mod:`drivetrain.master`: :func:`run` builds the system from FMUs and connections (a Python load
law through an override manipulator), :func:`run_ssp` loads an SSP file.

What libcosim's ``fixed_step_algorithm`` does (read from libcosim's ``fixed_step_algorithm.cpp``
and ``slave_simulator.cpp``), and why :class:`~drivetrain.master.JacobiMaster` gives the same
numbers:

* the initial values given with ``*_initial_value`` are set before initialisation; every
  instance gets ``fmi2SetupExperiment(startTime)`` and ``fmi2EnterInitializationMode``; then
  N = (instances + functions) rounds of "set pending inputs, read outputs, transfer the
  connections"; then, per instance, "set pending inputs, ``fmi2ExitInitializationMode``, read
  outputs", and one more transfer. So the inputs of the first step are the outputs at t_0 after
  initialisation (here ``T1 = torque(t_0, omega1(t_0)) = 0`` because the ramp starts at 0, and
  ``speed = omega1(t_0)``);
* each step: every instance "set pending inputs, ``fmi2DoStep(t_k, H)``, read outputs" (in
  parallel: Jacobi), then the connections copy the outputs read into the targets' pending
  inputs, which are set at the start of the next step. A direct-feedthrough output read after
  step k was computed with the input set before step k;
* time is an integer count of nanoseconds; ``fmi2DoStep`` receives ``t_k = ns_k / 1e9`` and
  ``H = ns_{k+1} / 1e9 - ns_k / 1e9`` (``cosim::to_double_duration``).

A speed-dependent load (a Python function of ``omega2``) is applied with an override
manipulator: after each step the function is evaluated from the observed ``omega2(t_{k+1})`` and
the override, queued before the next ``step()``, is set by libcosim at the start of that step --
the semantics of a :class:`~drivetrain.master.Function` in the fmpy master.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from ctypes import POINTER, c_double, c_int, c_int64, c_size_t, c_uint32
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

import numpy as np

from .master import Connection, MasterUnavailable, Result, Value, to_ticks

if TYPE_CHECKING:
    from .ssd import SystemStructure


class LibcosimUnavailable(MasterUnavailable):
    """libcosimpy or its native library cannot be loaded."""


def _api() -> Any:
    """libcosimpy's classes and functions used here, its log level set to warnings."""
    try:
        from libcosimpy._internal import get_last_error_message, libcosimc, wrap_function
        from libcosimpy.CosimEnums import CosimVariableType
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimManipulator import CosimManipulator
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy.CosimSlave import CosimLocalSlave
    except (ImportError, OSError) as e:
        raise LibcosimUnavailable(f"libcosimpy cannot be loaded: {e}") from e
    log_output_level(CosimLogLevel.WARNING)
    return SimpleNamespace(CosimVariableType=CosimVariableType, CosimExecution=CosimExecution,
                           CosimManipulator=CosimManipulator, CosimObserver=CosimObserver,
                           CosimLocalSlave=CosimLocalSlave, last_error=get_last_error_message,
                           libcosimc=libcosimc, wrap_function=wrap_function)


def run(models: Mapping[str, str | Path], step_size: float, n_steps: int,
        start_values: Mapping[str, Mapping[str, Value]] | None = None,
        connections: Sequence[Connection] = (), record: Sequence[str] = (),
        load: tuple[str, str, Callable[[float], float]] | None = None) -> Result:
    """Run the system ``n_steps`` communication steps under libcosim.

    ``load = (source port, target port, law)`` feeds ``target = law(source)`` through an
    override manipulator (see the module docstring). Returns the recorded ports after every
    step (the first row is t_1: libcosim initialises inside the first ``step()``).
    """
    lc = _api()
    last_error = lc.last_error
    step_ns = to_ticks(step_size, "the communication step")
    execution = lc.CosimExecution.from_step_size(step_ns)
    slaves: list[Any] = []
    index: dict[str, int] = {}
    refs: dict[str, dict[str, int]] = {}
    types: dict[str, dict[str, int]] = {}
    for name, path in models.items():
        slave = lc.CosimLocalSlave(fmu_path=str(path), instance_name=name)
        slaves.append(slave)  # keep alive as long as the execution
        i = execution.add_local_slave(slave)
        if i < 0:
            raise RuntimeError(f"libcosim could not load {path}: {last_error()}")
        index[name] = i
        variables = execution.slave_variables(i)
        refs[name] = {v.name.decode(): v.reference for v in variables}
        types[name] = {v.name.decode(): v.type for v in variables}

    def port(p: str) -> tuple[int, int, str, str]:
        instance, _, variable = p.partition(".")
        return index[instance], refs[instance][variable], instance, variable

    for name, values in (start_values or {}).items():
        for variable, value in values.items():
            i, r = index[name], refs[name][variable]
            if isinstance(value, bool):
                ok = execution.boolean_initial_value(i, r, value)
            elif isinstance(value, int) and types[name][variable] == 1:  # Integer
                ok = execution.integer_initial_value(i, r, value)
            else:
                ok = execution.real_initial_value(i, r, float(value))
            if not ok:
                raise RuntimeError(f"libcosim refused {name}.{variable}={value}: {last_error()}")
    for c in connections:
        si, sr, _, _ = port(c.source)
        ti, tr, _, _ = port(c.target)
        if execution.connect_real_variables(si, sr, ti, tr) != 0:
            raise RuntimeError(f"libcosim could not connect {c}: {last_error()}")
    observer = lc.CosimObserver.create_last_value()
    if not execution.add_observer(observer):
        raise RuntimeError(f"libcosim observer: {last_error()}")
    manipulator = None
    if load is not None:
        manipulator = lc.CosimManipulator.create_override()
        if not execution.add_manipulator(manipulator):
            raise RuntimeError(f"libcosim manipulator: {last_error()}")

    def observe(p: str) -> float:
        i, r, instance, variable = port(p)
        if types[instance][variable] == 1:
            return float(observer.last_integer_values(i, [r])[0])
        if types[instance][variable] == 3:
            return float(observer.last_boolean_values(i, [r])[0])
        return float(observer.last_real_values(i, [r])[0])

    def apply_load(value_of_source: float) -> None:
        assert load is not None and manipulator is not None
        ti, tr, _, _ = port(load[1])
        if not manipulator.slave_real_values(ti, [tr], [load[2](value_of_source)]):
            raise RuntimeError(f"libcosim override of {load[1]}: {last_error()}")

    if load is not None:
        _, _, sname, svar = port(load[0])
        start = (start_values or {}).get(sname, {}).get(svar, 0.0)
        apply_load(float(start))  # the source's start value: omega2(t_0)
    rows = []
    try:
        for k in range(n_steps):
            if not execution.step():
                raise RuntimeError(f"libcosim step {k} failed: {last_error()}")
            rows.append([observe(p) for p in record])
            if load is not None:
                apply_load(observe(load[0]))
        status = execution.status()
        if status.current_time != n_steps * step_ns:
            raise RuntimeError(f"libcosim ended at {status.current_time} ns, "
                               f"not {n_steps * step_ns}")
    finally:  # release libcosim's objects in this order (the closures above hold them too)
        observer = manipulator = execution = None
        slaves.clear()
    data = np.asarray(rows, dtype=float).reshape(n_steps, len(record))
    time = np.arange(1, n_steps + 1) * step_ns / 1e9
    return Result(time, {p: data[:, i] for i, p in enumerate(record)})


def _samples_reader(lc: Any, observer: Any, kind: str
                    ) -> Callable[[int, int, int], tuple[np.ndarray, np.ndarray]]:
    """A reader of a time series from step 0 on. (libcosimpy 0.0.6's own reader trims the
    samples by counting step numbers equal to 0, which drops the last sample as soon as the
    initial one, step 0, is among them; so the C function is called directly.)"""
    c_type = c_double if kind == "real" else c_int
    fn = lc.wrap_function(lib=lc.libcosimc(),
                          funcname=f"cosim_observer_slave_get_{kind}_samples",
                          argtypes=[POINTER(lc.CosimObserver), c_int, c_uint32, c_int64,
                                    c_size_t, POINTER(c_type), POINTER(c_int64),
                                    POINTER(c_int64)], restype=c_int64)
    pointer = observer._CosimObserver__ptr  # noqa: SLF001 -- the observer's C handle

    def read(index: int, reference: int, count: int) -> tuple[np.ndarray, np.ndarray]:
        values, steps, times = (c_type * count)(), (c_int64 * count)(), (c_int64 * count)()
        got = fn(pointer, index, reference, 0, count, values, steps, times)
        if got != count or list(steps[:2]) != [0, 1][:count]:
            raise RuntimeError(f"libcosim returned {got} samples of {count} "
                               f"({lc.last_error()})")
        return np.asarray(times[:], dtype=np.int64), np.asarray(values[:], dtype=float)

    return read


def run_ssp(system: SystemStructure, step_size: float, n_steps: int) -> Result:
    """The SSP system under libcosim, loaded from the SSP file alone (components, parameter
    sets, connections); every output of every component from a time-series observer, whose
    step 0 is the initial values."""
    from . import ssd

    lc = _api()
    execution = lc.CosimExecution.from_ssp_file(str(system.path),
                                                step_size=to_ticks(step_size, "the step"))
    observer = lc.CosimObserver.create_time_series(n_steps + 1)
    if not execution.add_observer(observer):
        raise RuntimeError(f"libcosim observer: {lc.last_error()}")
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    kinds = {"Real": (lc.CosimVariableType.REAL, "real"),
             "Integer": (lc.CosimVariableType.INTEGER, "integer")}
    ports = []
    for port in ssd.outputs(system):
        component, _, name = port.partition(".")
        refs = {v.name.decode(): v.reference for v in execution.slave_variables(index[component])}
        kind = ssd.variable(system, port).type
        if kind not in kinds:
            raise ValueError(f"{port}: outputs of type {kind} are not recorded")
        if not observer.start_time_series(index[component], refs[name], kinds[kind][0]):
            raise RuntimeError(f"libcosim cannot observe {port}: {lc.last_error()}")
        ports.append((port, index[component], refs[name], kinds[kind][1]))
    if not execution.step(n_steps):
        raise RuntimeError(f"libcosim failed: {lc.last_error()}")
    readers = {k: _samples_reader(lc, observer, k) for k in ("real", "integer")}
    values: dict[str, np.ndarray] = {}
    times = None
    for port, i, ref, kind in ports:
        ticks, values[port] = readers[kind](i, ref, n_steps + 1)
        times = ticks if times is None else times
    del observer, execution
    if times is None:
        raise ValueError(f"{system.path}: the system has no outputs to record")
    return Result(times / 1e9, values)
