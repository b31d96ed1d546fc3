"""Shared fixtures and helpers for the Python tests of the GearPair FMU.

The FMU under test is ``target/fmu/GearPair.fmu``, built by ``./scripts/build-fmu``. These tests
never build it themselves and never skip when it is missing: they fail and say how to build it.

Helpers:

* :class:`GearPair` wraps one ``fmpy.fmi2.FMU2Slave`` instance: set values by variable name,
  initialise, step whole mesh periods on exact communication points t0 + k T, read x and v.
* :func:`capture_callbacks` builds fmi2 callbacks whose logger records the FMU's messages.
"""

from __future__ import annotations

import itertools
import math
import os
import sys
import weakref
from collections.abc import Callable, Iterator, Sequence
from ctypes import byref
from pathlib import Path
from typing import Any

import pytest

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:  # make ``import reference`` work from any working directory
    sys.path.insert(0, str(HERE))

import fmpy  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import (  # noqa: E402
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.model_description import ModelDescription  # noqa: E402

ROOT: Path = HERE.parents[1]
#: the FMU under test; the environment variable GEARPAIR_FMU may point elsewhere
FMU_PATH: Path = Path(os.environ.get("GEARPAIR_FMU") or ROOT / "target" / "fmu" / "GearPair.fmu")

#: the paper's base case (light load); individual tests override xi, Fh, ...
BASE_PARAMS: dict[str, float] = {"eps": 0.1, "b": 0.5, "Fm": 0.1, "omega": 1.0, "phi": 0.0}


def require_fmu() -> Path:
    """Path of the built FMU; fails the test (never skips) when it has not been built."""
    if not FMU_PATH.is_file():
        pytest.fail(
            f"{FMU_PATH} does not exist. Build it first with ./scripts/build-fmu "
            "(run from the repository root), then run the tests again.",
            pytrace=False,
        )
    return FMU_PATH


@pytest.fixture(scope="session")
def fmu_path() -> Path:
    """The built ``GearPair.fmu``."""
    return require_fmu()


@pytest.fixture(scope="session")
def unzipdir(fmu_path: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The FMU extracted once per test session."""
    target = tmp_path_factory.mktemp("GearPair_fmu")
    extract(str(fmu_path), unzipdir=str(target))
    return target


@pytest.fixture(scope="session")
def model_description(unzipdir: Path) -> ModelDescription:
    """The FMU's parsed modelDescription.xml."""
    return read_model_description(str(unzipdir), validate=False)


class LogRecord(list):
    """Messages logged by an FMU instance: a list of (status, category, message)."""

    def text(self) -> str:
        """All messages, one per line."""
        return "\n".join(f"[{s}] {c}: {m}" for s, c, m in self)


#: fmpy's native logger proxy (it formats the variadic message before it reaches Python) keeps
#: ONE Python logger in a process-wide C global, replaced by every ``addLoggerProxy`` call: by
#: fmpy itself in ``simulate_fmu`` with a logger freed when it returns, and by any callbacks made
#: here. Once that logger is freed, the next message of an FMU instantiated with fmpy's default
#: callbacks jumps into freed memory (test_fmu_handles' refused calls crashed the process when
#: run after test_fmu_fmi3 or the GearPair helper below). So every logger of the tests is one
#: dispatcher that lives as long as the process, handing each message to the records of its
#: instance by the componentEnvironment the FMU passes back (fmpy's printing logger for
#: instances with fmpy's default callbacks), and the proxy is pointed at it before every test.
_SINKS: weakref.WeakValueDictionary[int, LogRecord] = weakref.WeakValueDictionary()
_SINK_KEYS = itertools.count(1 << 32)   # apart from gearpair.driver's keys (its own dispatcher)


def _dispatch(env: Any, instance_name: bytes, status: int, category: bytes,
              message: bytes) -> None:
    records = _SINKS.get(env or 0)
    if records is None:
        fmpy.fmi2.printLogMessage(env, instance_name, status, category, message)
        return
    records.append((int(status), (category or b"").decode("utf-8", "replace"),
                    (message or b"").decode("utf-8", "replace")))


_DISPATCH = fmi2CallbackLoggerTYPE(_dispatch)
_PROXY_CALLBACKS = fmi2CallbackFunctions()
_PROXY_CALLBACKS.logger = _DISPATCH


def point_logger_proxy_at_the_dispatcher() -> None:
    """Make fmpy's process-wide logger proxy call the tests' lasting dispatcher again."""
    from fmpy.logging import addLoggerProxy

    _PROXY_CALLBACKS.logger = _DISPATCH   # addLoggerProxy replaced it by the proxy last time
    addLoggerProxy(byref(_PROXY_CALLBACKS))


@pytest.fixture(autouse=True)
def _logger_proxy_alive() -> Iterator[None]:
    """Before every test: fmpy's logger proxy calls a logger that is alive (see _SINKS)."""
    point_logger_proxy_at_the_dispatcher()
    yield


def capture_callbacks(records: LogRecord) -> fmi2CallbackFunctions:
    """fmi2 callbacks (fmpy's calloc/free) whose logger appends to ``records`` (through the
    dispatcher above, by the componentEnvironment; fmpy's native proxy formats the variadic
    message before it reaches Python)."""
    key = next(_SINK_KEYS)
    _SINKS[key] = records
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _DISPATCH
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    callbacks.componentEnvironment = key
    point_logger_proxy_at_the_dispatcher()
    from fmpy.logging import addLoggerProxy
    addLoggerProxy(byref(callbacks))   # the proxy formats, then calls _DISPATCH
    # the records stay registered as long as the struct holds them
    callbacks._records = records  # type: ignore[attr-defined]
    return callbacks


class GearPair:
    """One FMU2Slave instance of GearPair with name-based access.

    Typical use::

        gp = GearPair(unzipdir, md)
        gp.initialize(xi=0.16, Fh=0.3)
        xv = gp.step_periods(50)          # (x, v) at t0 + k T, k = 0..50
    """

    def __init__(self, unzipdir: Path, md: ModelDescription, name: str = "gearpair",
                 logging_on: bool = False) -> None:
        self.md = md
        self.vars = {v.name: v for v in md.modelVariables}
        self.log = LogRecord()
        self._callbacks = capture_callbacks(self.log)
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipdir),
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=name)
        self.slave.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        self.t0 = 0.0
        self.t = 0.0
        self.omega = float(self.vars["omega"].start)
        self._freed = False

    # -- values by name ---------------------------------------------------------------------
    def vr(self, name: str) -> int:
        """Value reference of a variable."""
        return self.vars[name].valueReference

    def set(self, **values: float | int | bool) -> None:
        """Set variables by name, with the setter of each variable's type."""
        for name, value in values.items():
            var = self.vars[name]
            if var.type == "Real":
                self.slave.setReal([var.valueReference], [float(value)])
            elif var.type == "Integer":
                self.slave.setInteger([var.valueReference], [int(value)])
            elif var.type == "Boolean":
                self.slave.setBoolean([var.valueReference], [bool(value)])
            else:
                raise TypeError(f"unsupported type {var.type} of {name}")
            if name == "omega":
                self.omega = float(value)

    def get(self, name: str) -> float | int | bool:
        """Get one variable by name."""
        var = self.vars[name]
        if var.type == "Real":
            return self.slave.getReal([var.valueReference])[0]
        if var.type == "Integer":
            return self.slave.getInteger([var.valueReference])[0]
        if var.type == "Boolean":
            return bool(self.slave.getBoolean([var.valueReference])[0])
        raise TypeError(f"unsupported type {var.type} of {name}")

    def get_many(self, names: Sequence[str]) -> list[float | int | bool]:
        """Several variables by name."""
        return [self.get(n) for n in names]

    def xv(self) -> tuple[float, float]:
        """The state (x, v)."""
        x, v = self.slave.getReal([self.vr("x"), self.vr("v")])
        return x, v

    # -- life cycle ------------------------------------------------------------------------
    @property
    def period(self) -> float:
        """Mesh period T = 2 pi / omega."""
        return 2.0 * math.pi / self.omega

    def initialize(self, start_time: float = 0.0, **params: float | int | bool) -> None:
        """setupExperiment, set ``params`` (fixed ones included), enter and exit initialization."""
        self.slave.setupExperiment(startTime=start_time)
        self.set(**params)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()
        self.t0 = self.t = start_time

    def do_step(self, dt: float, t: float | None = None) -> None:
        """One fmi2DoStep from ``t`` (default: the current communication point) of length dt."""
        t = self.t if t is None else t
        self.slave.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
        self.t = t + dt

    def step_periods(self, n: int, per_call: int = 1) -> list[tuple[float, float]]:
        """Step n periods with ``per_call`` periods per doStep; (x, v) after each call.

        Communication points are computed as t0 + k T (never accumulated), as fmpy's
        ``simulate_fmu`` does; the first element is the state before stepping.
        """
        T = self.period
        k0 = round((self.t - self.t0) / T)
        out = [self.xv()]
        for j in range(0, n, per_call):
            t_now = self.t0 + (k0 + j) * T
            t_next = self.t0 + (k0 + j + per_call) * T
            self.slave.doStep(currentCommunicationPoint=t_now, communicationStepSize=t_next - t_now)
            self.t = t_next
            out.append(self.xv())
        return out

    def free(self) -> None:
        """Terminate (if possible) and free the instance; safe to call twice."""
        if self._freed:
            return
        self._freed = True
        try:
            self.slave.terminate()
        except Exception:
            pass
        self.slave.freeInstance()


@pytest.fixture
def make_gearpair(unzipdir: Path, model_description: ModelDescription
                  ) -> Iterator[Callable[..., GearPair]]:
    """Factory of GearPair instances, all freed at the end of the test."""
    made: list[GearPair] = []

    def make(name: str = "gearpair", logging_on: bool = False) -> GearPair:
        gp = GearPair(unzipdir, model_description, name=name, logging_on=logging_on)
        made.append(gp)
        return gp

    yield make
    for gp in made:
        gp.free()


def run_periods(make: Callable[..., GearPair], n: int, steps_per_period: int = 200,
                per_call: int = 1, **params: float | int | bool) -> list[tuple[float, float]]:
    """New instance from (x, v) = (0, 0) (unless given), ``n`` periods; (x, v) at each kT."""
    gp = make()
    gp.initialize(stepsPerPeriod=steps_per_period, **{**BASE_PARAMS, **params})
    out = gp.step_periods(n, per_call=per_call)
    gp.free()
    return out

