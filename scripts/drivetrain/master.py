"""A fixed-step Jacobi co-simulation master over fmpy ``FMU2Slave`` instances.

The coupling scheme is libcosim's ``fixed_step_algorithm`` (and, for these FMUs, also what Ecos's
fixed-step algorithm does), so that the three masters can be compared value for value:

Initialisation
    1. every instance is instantiated, its start values are set (state Instantiated), then
       ``fmi2SetupExperiment(startTime)`` (no tolerance, no stop time) and
       ``fmi2EnterInitializationMode``;
    2. N times, N = number of instances + number of functions: every instance gets its pending
       inputs set and its outputs read; then the connections copy the outputs read into the
       pending inputs of their targets and the functions are evaluated;
    3. every instance: pending inputs set, ``fmi2ExitInitializationMode``, outputs read; then one
       more transfer. The inputs pending now are those of the first step.

Step k, from t_k to t_{k+1} = t_k + H (Jacobi: every instance steps from the values of t_k)
    every instance: pending inputs set, ``fmi2DoStep(t_k, H)``, outputs read; then the connections
    copy the outputs read into the pending inputs of their targets and the functions are
    evaluated from them. Those inputs are set before the next step.

Consequence for an output with direct feedthrough (``Motor.torque`` depends on ``Motor.speed``):
the value read after step k was computed with the input set *before* step k. In the drivetrain,
the torque driving the pinion on [t_k, t_{k+1}] is therefore ``ramp(t_k) * stallTorque *
(1 - omega1(t_{k-1}) / noLoadSpeed)``: one extra communication step of delay on the speed. It is
what libcosim and Ecos do; a master that re-reads feedthrough outputs after setting inputs would
differ by O(H) from them.

Time is counted like libcosim counts it, in integer nanoseconds: the communication points are
``t_k = (start_ns + k * step_ns) / 1e9``, never a running sum, and the step size handed to
``fmi2DoStep`` is ``t_{k+1} - t_k`` in floating point (libcosim's ``to_double_duration``), so
that ``t_k + H`` lands on ``t_{k+1}``. With ``running_time=True`` the master counts time as Ecos
does instead: ``t_{k+1} = t_k + H`` in floating point, ``fmi2DoStep(t_k, H)``.
"""

from __future__ import annotations

import atexit
import math
import shutil
import tempfile
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Mapping, Sequence
from ctypes import byref
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Generic, TypeVar

import fmpy
import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.model_description import ModelDescription

from gearpair.output import envelope, sha256_file, study_meta, write_csv, write_json

Value = float | int | bool

#: libcosim's time resolution: 1 ns
TICKS_PER_SECOND = 1_000_000_000

_EXTRACTED: dict[Path, tuple[Path, ModelDescription]] = {}


def _cleanup() -> None:
    for unzipdir, _ in _EXTRACTED.values():
        shutil.rmtree(unzipdir, ignore_errors=True)
    _EXTRACTED.clear()


atexit.register(_cleanup)


def extracted(fmu: str | Path) -> tuple[Path, ModelDescription]:
    """The FMU unpacked once per process (removed at exit) and its model description."""
    path = Path(fmu).resolve()
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist; build it with ./scripts/build-fmu")
    if path not in _EXTRACTED:
        unzipdir = Path(tempfile.mkdtemp(prefix=f"{path.stem}_"))
        extract(str(path), unzipdir=str(unzipdir))
        _EXTRACTED[path] = (unzipdir, read_model_description(str(unzipdir), validate=False))
    return _EXTRACTED[path]


def to_ticks(seconds: float, what: str = "time") -> int:
    """``seconds`` as a whole number of nanoseconds; ValueError when it is not one."""
    ticks = round(seconds * TICKS_PER_SECOND)
    if not math.isclose(ticks / TICKS_PER_SECOND, seconds, rel_tol=1e-12, abs_tol=1e-18):
        raise ValueError(f"{what} {seconds} s is not a whole number of nanoseconds "
                         "(libcosim counts time in ns; the masters must agree on the grid)")
    return ticks


def _dispatch_log(_env: Any, instance: bytes, status: int, category: bytes,
                  message: bytes) -> None:
    """The one Python logger of every Slave, routing messages by instance name.

    fmpy's native logger proxy (which formats the variadic message) keeps a single, process-wide
    Python callable -- the one of the callbacks registered last -- so per-instance loggers would
    receive each other's messages.
    """
    record = (int(status), (category or b"").decode("utf-8", "replace"),
              (message or b"").decode("utf-8", "replace"))
    for log in _LOGS.get((instance or b"").decode("utf-8", "replace"), []):
        log.append(record)


#: instance name -> the logs of the live Slaves of that name
_LOGS: dict[str, list[list[tuple[int, str, str]]]] = {}
_LOGGER = fmi2CallbackLoggerTYPE(_dispatch_log)


class FMUCallError(RuntimeError):
    """An FMI call returned an error; the message carries what the FMU logged."""


class MasterUnavailable(RuntimeError):
    """A master's Python package or native library cannot be loaded; the message says why."""


class LoggedInstance:
    """What both kinds of instance share: a name, the messages their FMU logged, FMI calls whose
    failure raises :attr:`error` with those messages, and the values of several variables read
    in one call."""

    #: raised when an FMI call fails
    error: type[Exception] = FMUCallError

    def __init__(self, name: str) -> None:
        self.name = name
        #: (status, category, message) logged by the FMU
        self.log: list[tuple[int, str, str]] = []

    def _call(self, what: str, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
        before = len(self.log)
        try:
            return fn(*args, **kwargs)
        except Exception as e:  # fmpy raises on fmiXError / fmiXFatal
            logged = "; ".join(m for _, _, m in self.log[before:])
            raise self.error(f"{self.name}: {what} failed ({e}): {logged}") from e

    def set_values(self, values: Mapping[str, Value]) -> None:
        """Set variables by name."""
        raise NotImplementedError

    def reader(self, names: Sequence[str]) -> Callable[[], list[Value]]:
        """A function returning the values of ``names`` (in that order)."""
        raise NotImplementedError

    def exit_initialization(self) -> None:
        """Leave initialization mode."""
        raise NotImplementedError

    def free(self) -> None:
        """Terminate (when possible) and free; safe to call twice."""
        raise NotImplementedError


class Slave(LoggedInstance):
    """One FMU2Slave instance with name-based access and a logger that records messages.

    Example::

        gear = Slave(fmu_path("GearPairTorsional"), "gear")
        gear.set(T2=40.0)
        gear.setup(0.0); gear.enter_initialization(); gear.exit_initialization()
        gear.do_step(0.0, 1e-4); gear.get("omega1")
    """

    def __init__(self, fmu: str | Path, name: str, logging_on: bool = False) -> None:
        super().__init__(name)
        self.path = Path(fmu)
        self.unzipdir, self.md = extracted(fmu)
        self.variables = {v.name: v for v in self.md.modelVariables}
        self._callbacks = self._make_callbacks()
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=str(self.unzipdir),
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self._freed = True  # nothing to free until fmi2Instantiate succeeds
        self._call("fmi2Instantiate", self.fmu.instantiate, callbacks=self._callbacks,
                   loggingOn=logging_on)
        self._freed = False

    def _make_callbacks(self) -> fmi2CallbackFunctions:
        _LOGS.setdefault(self.name, []).append(self.log)
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = _LOGGER
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        from fmpy.logging import addLoggerProxy
        addLoggerProxy(byref(callbacks))
        return callbacks

    # -- values by name -----------------------------------------------------------------------
    def vr(self, name: str) -> int:
        """Value reference of a variable."""
        return int(self.variables[name].valueReference)

    def type_of(self, name: str) -> str:
        """'Real', 'Integer' or 'Boolean'."""
        return str(self.variables[name].type)

    def set(self, **values: Value) -> None:
        """Set variables by name with each one's setter."""
        self.set_values(values)

    def set_values(self, values: Mapping[str, Value]) -> None:
        """Set variables by name with each one's setter, in order."""
        for name, value in values.items():
            self.set_value(name, value)

    def reader(self, names: Sequence[str]) -> Callable[[], list[Value]]:
        """A function returning the values of ``names`` (one getter call each)."""
        return lambda: [self.get(name) for name in names]

    def set_value(self, name: str, value: Value) -> None:
        """Set one variable by name."""
        var = self.variables[name]
        vr = [var.valueReference]
        if var.type == "Real":
            self._call(f"fmi2SetReal({name}={value})", self.fmu.setReal, vr, [float(value)])
        elif var.type == "Integer":
            self._call(f"fmi2SetInteger({name}={value})", self.fmu.setInteger, vr, [int(value)])
        elif var.type == "Boolean":
            self._call(f"fmi2SetBoolean({name}={value})", self.fmu.setBoolean, vr,
                       [bool(value)])
        else:
            raise TypeError(f"{self.name}.{name} has unsupported type {var.type}")

    def get(self, name: str) -> Value:
        """One variable by name."""
        var = self.variables[name]
        vr = [var.valueReference]
        if var.type == "Real":
            return float(self.fmu.getReal(vr)[0])
        if var.type == "Integer":
            return int(self.fmu.getInteger(vr)[0])
        if var.type == "Boolean":
            return bool(self.fmu.getBoolean(vr)[0])
        raise TypeError(f"{self.name}.{name} has unsupported type {var.type}")

    # -- life cycle ---------------------------------------------------------------------------
    def setup(self, start_time: float = 0.0, stop_time: float | None = None) -> None:
        """fmi2SetupExperiment without tolerance (as libcosim calls it)."""
        self._call("fmi2SetupExperiment", self.fmu.setupExperiment, startTime=start_time,
                   stopTime=stop_time)

    def enter_initialization(self) -> None:
        """fmi2EnterInitializationMode."""
        self._call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)

    def exit_initialization(self) -> None:
        """fmi2ExitInitializationMode."""
        self._call("fmi2ExitInitializationMode", self.fmu.exitInitializationMode)

    def do_step(self, t: float, dt: float) -> None:
        """fmi2DoStep(t, dt)."""
        self._call(f"fmi2DoStep({t}, {dt})", self.fmu.doStep, currentCommunicationPoint=t,
                   communicationStepSize=dt)

    def free(self) -> None:
        """Terminate (when possible) and free; safe to call twice."""
        if self._freed:
            return
        self._freed = True
        try:
            self.fmu.terminate()
        except Exception:
            pass
        self.fmu.freeInstance()
        logs = _LOGS.get(self.name, [])
        if any(log is self.log for log in logs):
            logs[:] = [log for log in logs if log is not self.log]


def _split(port: str) -> tuple[str, str]:
    instance, sep, variable = port.partition(".")
    if not sep or not instance or not variable:
        raise ValueError(f"port {port!r} is not 'instance.variable'")
    return instance, variable


@dataclass(frozen=True)
class Connection:
    """An output of one instance feeding an input of another: ``"motor.torque" -> "gear.T1"``."""

    source: str
    target: str


@dataclass(frozen=True)
class Function:
    """A Python block between instances, evaluated at every communication point after the
    connections (like libcosim's functions): ``target = fn(t, *inputs)``.

    Example, a load torque rising with the square of the wheel speed::

        Function(("gear.omega2",), "gear.T2", lambda t, w: 40.0 * (w / 400.0) * abs(w / 400.0))
    """

    inputs: tuple[str, ...]
    target: str
    fn: Callable[..., float]


@dataclass
class Result:
    """Values at the communication points: ``time`` and one array per recorded port."""

    time: np.ndarray
    values: dict[str, np.ndarray] = field(default_factory=dict)

    def __getitem__(self, port: str) -> np.ndarray:
        return self.values[port]

    def columns(self) -> list[str]:
        """'time' and the recorded ports, in order."""
        return ["time", *self.values]

    def records(self) -> list[dict[str, float]]:
        """One record per communication point: {"time": t, port: value, ...}."""
        columns = self.columns()
        data = np.column_stack([self.time, *self.values.values()]).tolist()
        return [dict(zip(columns, row, strict=True)) for row in data]

    def to_csv(self, path: str | Path) -> None:
        """Write a CSV file (atomically): a header of the column names, one row per
        communication point."""
        write_csv(path, self.records(), self.columns())

    def to_json(self, path: str | Path, meta: Mapping[str, Any]) -> None:
        """Write the result envelope (atomically): ``meta`` (:func:`result_meta`) and one
        record per communication point."""
        write_json(path, envelope(meta, self.records()))


def result_meta(study: str, source: str | Path, models: Mapping[str, str | Path],
                params: Mapping[str, Any], **fields: Any) -> dict[str, Any]:
    """The ``meta`` of a drivetrain result: :func:`gearpair.output.study_meta` of ``source``
    (the .ssp, or the main FMU) with the SHA-256 of every instance's FMU."""
    fmus = {name: {"path": str(Path(path).resolve()), "sha256": sha256_file(path)}
            for name, path in models.items()}
    return study_meta(study, source, params, fmus=fmus, **fields)


S = TypeVar("S", bound=LoggedInstance)
M = TypeVar("M", bound="CouplingMaster[Any]")


class CouplingMaster(ABC, Generic[S]):
    """The fixed-step Jacobi coupling of the module docstring over instances of one kind (the
    FMI 2.0 :class:`Slave` of :class:`JacobiMaster`, the FMI 3.0 instances of
    :class:`~drivetrain.fmi3_master.EarlyReturnMaster`): the configuration checks, the grid of
    communication points in integer nanoseconds, libcosim's initialization, the transfers of
    connections and functions, and the recorded run. A master says how to make an instance and
    how to take one communication step (:meth:`step`).

    Parameters
    ----------
    models:
        instance name -> FMU file.
    step_size:
        communication step H in seconds; a whole number of nanoseconds.
    start_values:
        instance name -> {variable: value}, set in the Instantiated state.
    connections, functions:
        the couplings; every input is fed by at most one of them.
    record:
        ports ``"instance.variable"`` recorded at every communication point (t_0 included).
    start_time:
        in seconds; a whole number of nanoseconds.
    """

    def __init__(self, models: Mapping[str, str | Path], step_size: float,
                 start_values: Mapping[str, Mapping[str, Value]] | None = None,
                 connections: Iterable[Connection] = (), functions: Iterable[Function] = (),
                 record: Sequence[str] = (), start_time: float = 0.0) -> None:
        self.models = dict(models)
        self.step_ticks = to_ticks(step_size, "the communication step")
        if self.step_ticks <= 0:
            raise ValueError(f"the communication step must be positive, got {step_size}")
        self.start_ticks = to_ticks(start_time, "the start time")
        self.start_values = {k: dict(v) for k, v in (start_values or {}).items()}
        self.connections = list(connections)
        self.functions = list(functions)
        self.record = list(record)
        fed: set[str] = set()
        for port in [c.target for c in self.connections] + [f.target for f in self.functions]:
            if port in fed:
                raise ValueError(f"{port} is fed by more than one connection or function")
            fed.add(port)
        for port in ([c.source for c in self.connections] + list(fed) + self.record
                     + [p for f in self.functions for p in f.inputs]):
            if _split(port)[0] not in self.models:
                raise ValueError(f"{port}: no instance {_split(port)[0]!r}")
        self.slaves: dict[str, S] = {}
        #: grid steps done: the communication point t_k of the grid reached last
        self.grid_steps = 0
        #: the current communication point in seconds
        self.time = self.time_at(0)
        #: outputs read after the last step: port -> value
        self.outputs: dict[str, Value] = {}
        #: inputs to set before the next step: instance -> {variable: value}
        self.pending: dict[str, dict[str, Value]] = {}
        self._readers: dict[str, tuple[list[str], Callable[[], list[Value]]]] = {}

    # -- what a master provides -----------------------------------------------------------------
    @abstractmethod
    def _instantiate(self, name: str, path: Path) -> S:
        """A new instance of ``path`` named ``name`` (state Instantiated)."""

    @abstractmethod
    def _enter_initialization(self, slave: S, start_time: float) -> None:
        """Set up the experiment at ``start_time`` and enter initialization mode."""

    @abstractmethod
    def step(self) -> None:
        """One communication step from the current communication point (advances
        :attr:`time`, and :attr:`grid_steps` when it reaches a grid point)."""

    # -- time -----------------------------------------------------------------------------------
    def time_at(self, k: int) -> float:
        """The k-th grid point in seconds, computed as libcosim computes it."""
        return (self.start_ticks + k * self.step_ticks) / TICKS_PER_SECOND

    @property
    def step_size(self) -> float:
        """H in seconds (nominal; a step receives t_{k+1} - t_k)."""
        return self.step_ticks / TICKS_PER_SECOND

    # -- the scheme ----------------------------------------------------------------------------
    def _read_ports(self) -> dict[str, list[str]]:
        ports = ([c.source for c in self.connections] + self.record
                 + [p for f in self.functions for p in f.inputs])
        by_instance: dict[str, list[str]] = {name: [] for name in self.models}
        for port in ports:
            instance, variable = _split(port)
            if variable not in by_instance[instance]:
                by_instance[instance].append(variable)
        return by_instance

    def _set_pending(self, name: str) -> None:
        values = self.pending.pop(name, {})
        if values:
            self.slaves[name].set_values(values)

    def _read(self, name: str) -> None:
        variables, read = self._readers[name]
        for variable, value in zip(variables, read(), strict=True):
            self.outputs[f"{name}.{variable}"] = value

    def _transfer(self) -> None:
        """The connections and functions, from the outputs read, into the pending inputs."""
        for c in self.connections:
            instance, variable = _split(c.target)
            self.pending.setdefault(instance, {})[variable] = self.outputs[c.source]
        for f in self.functions:
            instance, variable = _split(f.target)
            value = f.fn(self.time, *(self.outputs[p] for p in f.inputs))
            self.pending.setdefault(instance, {})[variable] = value

    def initialize(self) -> None:
        """Instantiate, set start values and initialise every instance (module docstring)."""
        if self.slaves:
            raise RuntimeError("already initialised")
        t0 = self.time_at(0)
        try:
            for name, path in self.models.items():
                self.slaves[name] = self._instantiate(name, Path(path))
                self.slaves[name].set_values(self.start_values.get(name, {}))
            self._readers = {name: (variables, self.slaves[name].reader(variables))
                             for name, variables in self._read_ports().items()}
            for slave in self.slaves.values():
                self._enter_initialization(slave, t0)
            for _ in range(len(self.slaves) + len(self.functions)):
                for name in self.slaves:
                    self._set_pending(name)
                    self._read(name)
                self._transfer()
            for name, slave in self.slaves.items():
                self._set_pending(name)
                slave.exit_initialization()
                self._read(name)
            self._transfer()
        except Exception:
            self.free()
            raise

    def run(self, n_steps: int) -> Result:
        """Initialise (if not yet) and step over ``n_steps`` grid steps; the recorded ports at
        every communication point from the current one (the initial values first)."""
        if not self.slaves:
            self.initialize()
        times = [self.time]
        rows = [[float(self.outputs[p]) for p in self.record]]
        last = self.grid_steps + n_steps
        while self.grid_steps < last:
            self.step()
            times.append(self.time)
            rows.append([float(self.outputs[p]) for p in self.record])
        data = np.asarray(rows, dtype=float).reshape(len(rows), len(self.record))
        return Result(np.asarray(times), {p: data[:, i] for i, p in enumerate(self.record)})

    def free(self) -> None:
        """Terminate and free every instance."""
        for slave in self.slaves.values():
            slave.free()

    def __enter__(self: M) -> M:
        return self

    def __exit__(self, *exc: object) -> None:
        self.free()


class JacobiMaster(CouplingMaster[Slave]):
    """Fixed-step Jacobi co-simulation of FMI 2.0 FMUs (the scheme of the module docstring).

    Parameters are those of :class:`CouplingMaster`, plus ``running_time``: Ecos's time
    arithmetic, ``t_{k+1} = t_k + H`` in floating point, instead of libcosim's integer
    nanoseconds.
    """

    def __init__(self, models: Mapping[str, str | Path], step_size: float,
                 start_values: Mapping[str, Mapping[str, Value]] | None = None,
                 connections: Iterable[Connection] = (), functions: Iterable[Function] = (),
                 record: Sequence[str] = (), start_time: float = 0.0,
                 running_time: bool = False) -> None:
        super().__init__(models, step_size, start_values, connections, functions, record,
                         start_time)
        self.running_time = running_time

    def _instantiate(self, name: str, path: Path) -> Slave:
        return Slave(path, name)

    def _enter_initialization(self, slave: Slave, start_time: float) -> None:
        slave.setup(start_time)
        slave.enter_initialization()

    def step(self) -> None:
        """One communication step of every instance from the current communication point."""
        t = self.time
        if self.running_time:  # Ecos: t += H
            dt = self.step_size
            following = t + dt
        else:
            following = self.time_at(self.grid_steps + 1)
            dt = following - t  # libcosim's to_double_duration(H, t_k)
        for name, slave in self.slaves.items():
            self._set_pending(name)
            slave.do_step(t, dt)
            self._read(name)
        self.grid_steps += 1
        self.time = following
        self._transfer()
