"""A fast fmpy driver of one parameter point for the GearPair co-simulation FMUs: the ensemble
``GearPairEnsemble`` (FMI 3.0) with one lane, or the single ``GearPair`` (FMI 3.0 or FMI 2.0).

One extracted FMU, one instance reused through ``Reset`` for every parameter point, value
references looked up once, value arrays preallocated, and the raw entry points called directly
(status checked here). With the ensemble one ``fmi3DoStep`` covers a batch of mesh periods and
one ``fmi3GetFloat64`` reads all their Poincaré points from the FMU's arrays; with the single
GearPair FMU one mesh period costs one ``doStep`` and one read of its scalars. The states are the
same bit for bit. Many points in one instance: :mod:`gearpair.ensemble`.

Time keeping: communication points are ``t0 + k * T`` computed from an integer period counter,
never by summing steps, so they stay on the FMU's sub-step grid (h = T / stepsPerPeriod from the
start time). Dense samples use a step ``T / m`` where m divides stepsPerPeriod, so they are on the
grid too.

Lyapunov exponent: ``lyapunovStart`` is set to the start time, and the FMU's running output
``L(t)`` (mean log growth per unit time since lyapunovStart) is turned into the accumulated sum
``S(t) = L(t) * (t - lyapunovStart)``. Differences of S give the exponent over any window (the kept
periods, blocks of it for an error estimate, or one continuation step), independent of what came
before, because the tangent vector is carried along the whole run.
"""

from __future__ import annotations

import ctypes
import itertools
import math
import os
import shutil
import tempfile
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

PARAMETERS_TUNABLE = ("xi", "eps", "b", "Fm", "Fh", "lyapunovStart")
PARAMETERS_FIXED = ("omega", "phi", "stepsPerPeriod", "locateContacts")
DEFAULTS = {"xi": 0.05, "eps": 0.1, "b": 0.5, "Fm": 0.1, "Fh": 0.3, "omega": 1.0, "phi": 0.0,
            "stepsPerPeriod": 200, "locateContacts": True}

LIGHT = {"Fh": 0.3, "Fm": 0.1, "eps": 0.1, "b": 0.5, "omega": 1.0}
HEAVY = {"Fh": 0.1, "Fm": 0.1, "eps": 0.1, "b": 0.5, "omega": 1.0}
LOADS = {"light": LIGHT, "heavy": HEAVY}


class FMUError(RuntimeError):
    """An FMI call failed; the message carries the FMU's own log messages."""


class InputError(ValueError):
    """Bad input to a study (a range, a count, an option): the CLI shows it as a one-line
    error."""


class ParameterError(InputError):
    """A parameter name or value that this model does not accept (raised before any FMI call
    where possible)."""


#: the FMUs of a source tree that :func:`default_fmu_path` looks for, fastest first (relative to
#: ``target/fmu``): the ensemble (many points per instance, batched periods), the FMI 3.0 and the
#: FMI 2.0 GearPair (one point per instance, one period per call)
DEFAULT_FMUS = (("fmi3", "GearPairEnsemble.fmu"), ("fmi3", "GearPair.fmu"), ("GearPair.fmu",))
#: the model identifier of the ensemble FMU
ENSEMBLE = "GearPairEnsemble"


def default_fmu_path() -> str:
    """``$GEARPAIR_FMU``, else the first of :data:`DEFAULT_FMUS` built in ``target/fmu`` of the
    source tree this package is in (the FMI 3.0 ``GearPairEnsemble.fmu``: the fastest), else
    ``target/fmu/fmi3/GearPairEnsemble.fmu`` under the current directory (an installed
    package)."""
    env = os.environ.get("GEARPAIR_FMU")
    if env:
        return env
    here = os.path.dirname(os.path.abspath(__file__))
    for rel in DEFAULT_FMUS:
        tree = os.path.normpath(os.path.join(here, "..", "..", "target", "fmu", *rel))
        if os.path.isfile(tree):
            return tree
    return os.path.join(os.getcwd(), "target", "fmu", *DEFAULT_FMUS[0])


def default_fmu_dir() -> str:
    """Where the FMUs are (``*.fmu``: FMI 2.0, ``fmi3/*.fmu``: FMI 3.0, ``ssp/*.ssp``):
    ``$GEARPAIR_FMU_DIR``, else ``target/fmu`` of the source tree this package is in, else
    ``target/fmu`` under the current directory (an installed package)."""
    env = os.environ.get("GEARPAIR_FMU_DIR")
    if env:
        return env
    here = os.path.dirname(os.path.abspath(__file__))
    tree = os.path.normpath(os.path.join(here, "..", "..", "target", "fmu"))
    if os.path.isdir(tree):
        return tree
    return os.path.join(os.getcwd(), "target", "fmu")


#: the outputs :meth:`Driver.dense` samples (besides t)
DENSE_CHANNELS = ("x", "v", "a", "meshForce", "contact")


def dense_samples(steps_per_period: int, wanted: int = 64) -> int:
    """Largest divisor of stepsPerPeriod that is <= wanted (samples stay on the sub-step grid)."""
    for m in range(min(wanted, steps_per_period), 0, -1):
        if steps_per_period % m == 0:
            return m
    return 1


def sample_times(t0: float, T: float, k0: int, m: int, n_periods: int
                 ) -> tuple[list[float], list[float]]:
    """Where each of the n_periods·m dense samples of periods k0, k0 + 1, ... starts and ends
    (a step of T/m each; a period's last sample ends on its exact end t0 + (k + 1)·T): the one
    place these times are computed, so that every driver's samples fall on the same times."""
    dt = T / m
    starts, ends = [], []
    for i in range(n_periods * m):
        kk, j = divmod(i, m)
        tk = t0 + (k0 + kk) * T + j * dt
        starts.append(tk)
        ends.append(t0 + (k0 + kk + 1) * T if j == m - 1 else tk + dt)
    return starts, ends


@dataclass
class Run:
    """Poincaré record of one run: points at t0 + k·T for k = 1..n, and the Lyapunov sums."""
    t: np.ndarray        # (n,) times of the period ends
    xv: np.ndarray       # (n, 2) Poincaré points
    S: np.ndarray        # (n,) accumulated log growth sum at those times (see module doc)
    S0: float = 0.0      # the sum at the start of the record
    t_start: float = 0.0  # time at the start of the record

    @staticmethod
    def concat(parts: list[Run]) -> Run:
        """Consecutive records as one."""
        if len(parts) == 1:
            return parts[0]
        return Run(np.concatenate([p.t for p in parts]), np.concatenate([p.xv for p in parts]),
                   np.concatenate([p.S for p in parts]), parts[0].S0, parts[0].t_start)

    def lyapunov(self, first: int, last: int | None = None) -> float:
        """Exponent per unit time over periods first..last (indices into t; end exclusive)."""
        last = len(self.t) if last is None else last
        if last - first < 1:
            return float("nan")
        s0 = self.S[first - 1] if first > 0 else self.S0
        t0 = self.t[first - 1] if first > 0 else self.t_start
        return float((self.S[last - 1] - s0) / (self.t[last - 1] - t0))

    def block_exponents(self, first: int, blocks: int = 8) -> np.ndarray:
        n = len(self.t) - first
        size = n // blocks
        if size < 1:
            return np.array([])
        return np.array([self.lyapunov(first + i * size, first + (i + 1) * size)
                         for i in range(blocks)])


#: fmpy's native logger proxy (it formats the variadic message, which ctypes cannot) keeps ONE
#: Python logger in a process-wide C global, replaced by every ``addLoggerProxy`` call. So every
#: Fmi2Driver shares one logger, made once and never freed, which hands each message to the
#: sink of its instance by the componentEnvironment pointer the FMU passes back. (A logger per
#: driver left the global dangling once a second driver was closed, a segmentation fault at the
#: next FMU message, and sent every message to the newest driver.)
#: what a driver keeps of the FMU's messages: (status, category, message)
LogRecord = tuple[int, str, str]
_SINKS: dict[int, list[LogRecord]] = {}
_SINK_KEYS = itertools.count(1)
_PROXY_LOGGER: Any = None


def _dispatch(env: int | None, instance_name: bytes | None, status: int, category: bytes | None,
              message: bytes | None) -> None:
    sink = _SINKS.get(env or 0)
    if sink is None:
        return
    sink.append((int(status), (category or b"").decode("utf-8", "replace"),
                 (message or b"").decode("utf-8", "replace")))
    del sink[:-50]                                   # keep the last 50 messages


def _proxy_logger() -> Any:
    global _PROXY_LOGGER
    if _PROXY_LOGGER is None:
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE

        _PROXY_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)
    return _PROXY_LOGGER


def _point_proxy_here() -> None:
    """Make fmpy's process-wide proxy call the dispatcher (another fmpy user in this process,
    e.g. a test harness, may have pointed it elsewhere since)."""
    from fmpy.fmi2 import fmi2CallbackFunctions

    try:
        from fmpy.logging import addLoggerProxy
    except Exception:  # pragma: no cover - fmpy without its native proxy
        return
    cb = fmi2CallbackFunctions()
    cb.logger = _proxy_logger()
    addLoggerProxy(ctypes.byref(cb))


def _logging_callbacks(sink: list[LogRecord]) -> Any:
    """fmi2 callbacks whose logger appends (status, category, message) to ``sink`` (through
    the shared dispatcher above; ``cb._sink_key`` removes the sink again)."""
    import fmpy
    from fmpy.fmi2 import (
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
    )

    key = next(_SINK_KEYS)
    _SINKS[key] = sink
    cb = fmi2CallbackFunctions()
    cb.logger = _proxy_logger()
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    cb.componentEnvironment = key
    try:
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(ctypes.byref(cb))
    except Exception:  # pragma: no cover - fmpy without its native proxy: messages unformatted
        pass
    cb._sink_key = key
    return cb


def release_instance(fmu: Any, fresh: bool) -> None:
    """Terminate (unless never initialized) and free an fmpy slave, ignoring the FMU's refusals:
    a driver that is closing has nothing left to report them to."""
    try:
        if not fresh:
            fmu.terminate()
    except Exception:
        pass
    try:
        fmu.freeInstance()
    except Exception:
        pass


def model_identifier(md: Any) -> str:
    """The Co-Simulation model identifier of a model description ("" without Co-Simulation)."""
    cs = getattr(md, "coSimulation", None)
    return str(cs.modelIdentifier) if cs is not None else ""


def open_driver(fmu_path: str | None = None, instance_name: str = "gearpair",
                unzipdir: str | None = None) -> Driver:
    """The single-point driver for a GearPair FMU, picked by its model identifier and FMI
    version: :class:`LaneDriver` for the ensemble ``GearPairEnsemble`` (one lane; one
    ``fmi3DoStep`` per batch of mesh periods, the Poincaré points read from its arrays),
    :class:`Fmi3Driver` for the FMI 3.0 ``GearPair`` and :class:`Fmi2Driver` for the FMI 2.0 one
    (one ``doStep`` per period, the scalars read after each). All give the same states bit for
    bit (the FMU's results do not depend on the communication step) and the same Lyapunov values
    to the last bits (the ensemble's are its log-growth sums, the others' the exponent times the
    elapsed time). Many points at once: :func:`gearpair.ensemble.open_ensemble`."""
    from fmpy import read_model_description

    path = os.path.abspath(fmu_path or default_fmu_path())
    if not os.path.isfile(path):
        raise FileNotFoundError(path)
    md = read_model_description(path)
    kind: type[Driver]
    if model_identifier(md) == ENSEMBLE:
        kind = LaneDriver
    elif md.fmiVersion.startswith("3"):
        kind = Fmi3Driver
    else:
        kind = Fmi2Driver
    return kind(path, md, instance_name, unzipdir)


D = TypeVar("D", bound="Driver")


class Driver(ABC):
    """One GearPair FMU instance, reused across parameter points.

    >>> gp = open_driver("target/fmu/fmi3/GearPairEnsemble.fmu")
    >>> gp.start(dict(xi=0.16, Fh=0.1), x0=0.0, v0=0.0)
    >>> run = gp.periods(1000)      # Poincaré points after each of 1000 periods

    Errors of FMI calls raise :class:`FMUError` whose text includes the messages the FMU logged
    (e.g. "fmi2SetReal: xi = -0.1 is below its minimum 0"). Subclasses provide the FMI calls:
    ``_reset``, ``_set_value``, ``_initialize``, ``_step``, ``_read`` and ``_batch``."""

    #: the name of the function family in messages ("fmi2", "fmi3")
    fmi = ""
    #: fmpy's FMU2Slave or FMU3Slave
    fmu: Any

    def __init__(self, fmu_path: str, md: Any, instance_name: str, unzipdir: str | None) -> None:
        from fmpy import extract

        self.fmu_path = fmu_path
        self.model_description = md
        self._own_dir = unzipdir is None
        self.unzipdir: str = unzipdir or extract(self.fmu_path,
                                                 unzipdir=tempfile.mkdtemp(prefix="gearpair-"))
        self.vars = {v.name: v for v in md.modelVariables}
        self.vr = {n: v.valueReference for n, v in self.vars.items()}
        for name in ("x", "v", "a", "meshForce", "contact", "lyapunov", *PARAMETERS_TUNABLE,
                     *PARAMETERS_FIXED):
            if name not in self.vr:
                raise FMUError(f"variable {name!r} missing from the model description")
        #: settable model parameters (name -> variable), lyapunovStart excluded: the driver
        #: keeps it at the start time
        self.parameters = {n: v for n, v in self.vars.items()
                           if v.causality == "parameter" and n != "lyapunovStart"}
        self.defaults = {n: _typed(v, v.start) for n, v in self.parameters.items()}
        self.log: list[LogRecord] = []
        self._fresh = True
        self.params: dict[str, Any] = {}
        self.t0 = 0.0
        self.k = 0          # whole periods done since t0
        self.T = 2 * math.pi
        self._S_last = 0.0
        self._instantiate(instance_name)

    # -- the FMI calls of a version ------------------------------------------------------------
    @abstractmethod
    def _instantiate(self, instance_name: str) -> None:
        """Load the FMU and instantiate it (sets :attr:`fmu`)."""

    @abstractmethod
    def _reset(self) -> None:
        """Reset the instance to its state after instantiation."""

    @abstractmethod
    def _set_value(self, var: Any, value: Any) -> None:
        """Set one variable (a model description variable) with its type's setter."""

    @abstractmethod
    def _initialize(self, t0: float) -> None:
        """Enter and leave initialization mode at start time t0."""

    @abstractmethod
    def _step(self, t: float, dt: float) -> None:
        """One communication step from t (status checked)."""

    @abstractmethod
    def _read(self) -> tuple[float, float, float, float, float, int]:
        """(x, v, a, meshForce, lyapunov, contact) now."""

    def _read_state(self) -> tuple[float, float, float]:
        """(x, v, lyapunov) now, in one call."""
        x, v, _, _, lyapunov, _ = self._read()
        return x, v, lyapunov

    @abstractmethod
    def _read_transition(self) -> tuple[float, float, float, float, int]:
        """(stmXX, stmXV, stmVX, stmVV, stmExponent) of the last step."""

    @abstractmethod
    def _batch(self, n: int, t: np.ndarray, xv: np.ndarray, S: np.ndarray) -> int:
        """Up to n periods into t, xv, S (the Poincaré record); returns how many were done."""

    # -- errors ----------------------------------------------------------------------------
    def _error(self, what: str, mark: int, detail: str = "") -> FMUError:
        """FMUError for a failed call, with the messages the FMU logged since ``mark``."""
        msgs = [m for _, _, m in self.log[mark:]] if mark <= len(self.log) else []
        text = what + (": " + "; ".join(msgs) if msgs else (": " + detail if detail else ""))
        return FMUError(text)

    def _check(self, status: int, what: str, mark: int) -> None:
        if status > 1:
            raise self._error(f"{what} returned status {status} with parameters {self.params}",
                              mark)

    def check_parameters(self, params: Mapping[str, Any]) -> dict[str, Any]:
        """Names and types checked against the model description; returns the typed values.

        Raises :class:`ParameterError` for an unknown name or a value of the wrong type. Range
        checks are the FMU's (its message reaches the caller through :class:`FMUError`)."""
        return typed_parameters(self.parameters, params)

    # -- life cycle ---------------------------------------------------------------------------
    def start(self, params: Mapping[str, Any] | None = None, x0: float = 0.0, v0: float = 0.0,
              t0: float = 0.0) -> None:
        """Reset (after the first use), set parameters and the initial state, initialise.

        ``params`` may contain any parameter of the model (xi, eps, b, Fm, Fh, omega, phi,
        stepsPerPeriod, locateContacts, ...); missing ones take the model's start values.
        lyapunovStart is set to t0."""
        p = dict(self.defaults)
        p.update(self.check_parameters(params or {}))
        mark = len(self.log)
        what = "initialisation"
        try:
            if not self._fresh:
                what = f"{self.fmi}Reset"
                self._reset()
            self._fresh = False
            # after a reset (or instantiation) every variable has its start value again:
            # only the parameters that differ from it are set (half the calls of a start)
            values = {n: v for n, v in p.items() if v != self.defaults.get(n)}
            values.update(lyapunovStart=float(t0), x=float(x0), v=float(v0))
            for n, v in values.items():      # one call per value: the message names the value
                what = f"setting {n} = {v!r}"
                self._set_value(self.vars[n], v)
            what = f"initialisation at t0 = {t0!r}"
            self._initialize(float(t0))
        except FMUError:
            raise
        except Exception as e:
            raise self._error(f"the FMU refused {what}", mark, str(e)) from None
        self.params = p
        self.t0 = float(t0)
        self.k = 0
        self.T = 2 * math.pi / float(p["omega"])
        self._S_last = 0.0

    def set(self, name: str, value: float) -> None:
        """Change a tunable Real parameter between steps (continuation)."""
        var = self.parameters.get(name)
        if var is None or var.variability != "tunable" or var.type not in ("Real", "Float64"):
            raise ParameterError(f"{name} is not a tunable Real parameter of the model (fixed "
                                 "parameters such as omega need a new start(); lyapunovStart is "
                                 "kept at the start time by this driver)")
        mark = len(self.log)
        try:
            self._set_value(var, float(value))
        except Exception as e:
            raise self._error(f"setting {name} = {value!r}", mark, str(e)) from None
        self.params[name] = float(value)

    def close(self) -> None:
        release_instance(self.fmu, self._fresh)
        key = getattr(getattr(self, "_callbacks", None), "_sink_key", None)
        if key is not None:
            _SINKS.pop(key, None)
        if self._own_dir:
            shutil.rmtree(self.unzipdir, ignore_errors=True)

    def __enter__(self: D) -> D:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- stepping -----------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.t0 + self.k * self.T

    def periods(self, n: int) -> Run:
        """Advance n mesh periods; return the Poincaré record of their ends."""
        t = np.empty(n)
        xv = np.empty((n, 2))
        S = np.empty(n)
        done = 0
        while done < n:
            got = self._batch(n - done, t[done:], xv[done:], S[done:])
            done += got
            self.k += got
        run = Run(t, xv, S, self._S_last, self.t0 + (self.k - n) * self.T)
        if n:
            self._S_last = S[-1]
        return run

    def dense(self, n_periods: int, samples_per_period: int = 64,
              channels: Sequence[str] = DENSE_CHANNELS) -> dict[str, Any]:
        """Advance n_periods sampling (t, x, v, a, meshForce, contact) m times per period, where
        m is the largest divisor of stepsPerPeriod not above samples_per_period. The Poincaré
        record of the same periods is returned under "run" (a :class:`Run`). ``channels``: the
        outputs sampled (some of :data:`DENSE_CHANNELS`; t always): x and v alone take one
        read per sample instead of two, the same values."""
        unknown = set(channels) - set(DENSE_CHANNELS)
        if unknown:
            raise InputError(f"unknown dense channels {sorted(unknown)}; choose from "
                             f"{', '.join(DENSE_CHANNELS)}")
        m = dense_samples(int(self.params["stepsPerPeriod"]), samples_per_period)
        N = n_periods * m
        out: dict[str, Any] = {k: np.empty(N) for k in ("t", "x", "v", "a", "meshForce")}
        out["contact"] = np.empty(N, dtype=np.int32)
        T, t0, k0 = self.T, self.t0, self.k
        dt = T / m
        starts, ends = sample_times(t0, T, k0, m, n_periods)
        pt = np.empty(n_periods)
        pxv = np.empty((n_periods, 2))
        pS = np.empty(n_periods)
        if set(channels) <= {"x", "v"}:
            # one read of (x, v, lyapunov) per sample: the same numbers as _read's
            ts, xs, vs = out["t"], out["x"], out["v"]
            step, read = self._step, self._read_state
            for i in range(N):
                kk, j = divmod(i, m)
                step(starts[i], dt)
                x, v, lyapunov = read()
                te = ends[i]
                ts[i], xs[i], vs[i] = te, x, v
                if j == m - 1:
                    pt[kk] = te
                    pxv[kk] = x, v
                    pS[kk] = lyapunov * (te - t0)
        else:
            for i in range(N):
                kk, j = divmod(i, m)
                self._step(starts[i], dt)
                x, v, a, force, lyapunov, contact = self._read()
                te = ends[i]
                out["t"][i] = te
                out["x"][i], out["v"][i], out["a"][i], out["meshForce"][i] = x, v, a, force
                out["contact"][i] = contact
                if j == m - 1:
                    pt[kk] = te
                    pxv[kk] = x, v
                    pS[kk] = lyapunov * (te - t0)
        for k in set(DENSE_CHANNELS) - set(channels):
            del out[k]
        run = Run(pt, pxv, pS, self._S_last, t0 + k0 * T)
        self.k = k0 + n_periods
        if n_periods:
            self._S_last = pS[-1]
        out["samples_per_period"] = m
        out["run"] = run
        return out

    def state(self) -> tuple[float, float]:
        """The current (x, v)."""
        x, v = self._read()[:2]
        return x, v

    def step(self, t: float, dt: float) -> None:
        """One communication step from t, nothing recorded (benchmarks, custom loops)."""
        self._step(t, dt)

    def floquet(self, n: int) -> tuple[float, np.ndarray]:
        """For an instance on a period-n orbit, at a period end: the largest Floquet exponent
        (per unit time) and the log-moduli of the two multipliers, from the FMU's
        state-transition matrix over the next n periods (one step; the instance is then restored
        to where it was, so the run goes on unchanged). Exact up to the integration error,
        unlike the finite-window estimate from the tangent growth."""
        mark = len(self.log)
        saved = self.fmu.getFMUstate() if self.fmi == "fmi2" else self.fmu.getFMUState()
        try:
            self._step(self.time, n * self.T)
            xx, xv, vx, vv, exponent = self._read_transition()
        finally:
            if self.fmi == "fmi2":
                self.fmu.setFMUstate(saved)
                self.fmu.freeFMUstate(saved)
            else:
                self.fmu.setFMUState(saved)
                self.fmu.freeFMUState(saved)
        try:
            return floquet_exponent(xx, xv, vx, vv, exponent, n, self.T)
        except ValueError as e:
            raise self._error(str(e), mark) from None

    def return_map(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """One communication step of n mesh periods from the current period end: the state at
        its end and the FMU's state-transition matrix of that step (its stmXX ... stmVV outputs
        scaled back by 2^stmExponent), i.e. the n-fold Poincaré map of the current state and
        its Jacobian, the monodromy matrix. The instance stays at the end of the step (the
        period counter moves on by n)."""
        mark = len(self.log)
        self._step(self.time, n * self.T)
        self.k += n
        x, v, _, _, lyapunov, _ = self._read()
        self._S_last = lyapunov * (self.time - self.t0)
        xx, xv, vx, vv, exponent = self._read_transition()
        matrix = np.ldexp(np.array([[xx, xv], [vx, vv]]), int(exponent))
        if not np.all(np.isfinite(matrix)):
            raise self._error("the state-transition matrix is not finite", mark)
        return np.array([x, v]), matrix

    def read(self) -> dict[str, float]:
        """The current x, v, a, meshForce, lyapunov and contact by name."""
        return dict(zip(("x", "v", "a", "meshForce", "lyapunov", "contact"), self._read()))


class Fmi2Driver(Driver):
    """FMI 2.0 Co-Simulation through fmpy's ``FMU2Slave``, the raw ``fmi2DoStep`` /
    ``fmi2GetReal`` entry points called directly (status checked here), one period per call."""

    fmi = "fmi2"

    def _instantiate(self, instance_name: str) -> None:
        from fmpy.fmi2 import FMU2Slave

        md = self.model_description
        self._callbacks = _logging_callbacks(self.log)
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=instance_name)
        self.fmu.instantiate(callbacks=self._callbacks)
        c_uint, c_double = ctypes.c_uint, ctypes.c_double
        self._c = self.fmu.component
        self._do_step = self.fmu._functions["fmi2DoStep"]
        self._get_real = self.fmu._functions["fmi2GetReal"]
        self._get_int = self.fmu._functions["fmi2GetInteger"]
        self._pvr = (c_uint * 3)(self.vr["x"], self.vr["v"], self.vr["lyapunov"])
        self._pval = (c_double * 3)()
        self._rvr = (c_uint * 5)(*(self.vr[n] for n in ("x", "v", "a", "meshForce",
                                                        "lyapunov")))
        self._rval = (c_double * 5)()
        self._cvr = (c_uint * 1)(self.vr["contact"])
        self._cval = (ctypes.c_int * 1)()

    def _reset(self) -> None:
        _point_proxy_here()
        self.fmu.reset()

    def _set_value(self, var: Any, value: Any) -> None:
        ref = [var.valueReference]
        if var.type == "Real":
            self.fmu.setReal(ref, [float(value)])
        elif var.type == "Integer":
            self.fmu.setInteger(ref, [int(value)])
        else:
            self.fmu.setBoolean(ref, [bool(value)])

    def _initialize(self, t0: float) -> None:
        self.fmu.setupExperiment(startTime=t0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def _step(self, t: float, dt: float) -> None:
        mark = len(self.log)
        st = self._do_step(self._c, ctypes.c_double(t), ctypes.c_double(dt), 1)
        if st > 1:  # the message only on failure: two float reprs cost more than the step
            self._check(st, f"fmi2DoStep(t={t!r}, h={dt!r})", mark)

    def _read(self) -> tuple[float, float, float, float, float, int]:
        self._get_real(self._c, self._rvr, 5, self._rval)
        self._get_int(self._c, self._cvr, 1, self._cval)
        x, v, a, force, lyapunov = self._rval
        return x, v, a, force, lyapunov, int(self._cval[0])

    def _read_state(self) -> tuple[float, float, float]:
        self._get_real(self._c, self._pvr, 3, self._pval)
        x, v, lyapunov = self._pval
        return x, v, lyapunov

    def _read_transition(self) -> tuple[float, float, float, float, int]:
        refs = [self.vr[n] for n in ("stmXX", "stmXV", "stmVX", "stmVV")]
        xx, xv, vx, vv = self.fmu.getReal(refs)
        return xx, xv, vx, vv, int(self.fmu.getInteger([self.vr["stmExponent"]])[0])

    def _batch(self, n: int, t: np.ndarray, xv: np.ndarray, S: np.ndarray) -> int:
        """n periods, one fmi2DoStep each, the Poincaré point read after each."""
        T, t0, k0 = self.T, self.t0, self.k
        do_step, get_real, c = self._do_step, self._get_real, self._c
        pvr, pval = self._pvr, self._pval
        cd = ctypes.c_double
        dT = cd(T)
        mark = len(self.log)
        for i in range(n):
            tk = t0 + (k0 + i) * T
            st = do_step(c, cd(tk), dT, 1)
            if st > 1:
                self.k = k0 + i
                self._check(st, f"fmi2DoStep(t={tk!r}, h={T!r})", mark)
            get_real(c, pvr, 3, pval)
            te = t0 + (k0 + i + 1) * T
            t[i] = te
            xv[i, 0] = pval[0]
            xv[i, 1] = pval[1]
            S[i] = pval[2] * (te - t0)
        return n


def fmi3_logger(log: list[LogRecord]) -> Any:
    """An fmpy FMI 3.0 log-message callback that keeps the last 50 messages in ``log``."""
    def logger(env: Any, status: int, category: bytes | None, message: bytes | None) -> None:
        log.append((int(status), (category or b"").decode("utf-8", "replace"),
                    (message or b"").decode("utf-8", "replace")))
        del log[:-50]

    return logger


def set_fmi3_value(fmu: Any, var: Any, value: Any) -> None:
    """Set one FMI 3.0 variable (a value or, for an array, a sequence of values) with its type's
    setter."""
    ref = [var.valueReference]
    values = list(value) if isinstance(value, (list, tuple, np.ndarray)) else [value]
    if var.type == "Float64":
        fmu.setFloat64(ref, [float(u) for u in values])
    elif var.type == "Int32":
        fmu.setInt32(ref, [int(u) for u in values])
    elif var.type == "UInt64":
        fmu.setUInt64(ref, [int(u) for u in values])
    else:
        fmu.setBoolean(ref, [bool(u) for u in values])


class Fmi3Driver(Driver):
    """FMI 3.0 Co-Simulation of the plain GearPair FMU through fmpy's ``FMU3Slave``, the raw
    ``fmi3DoStep`` / ``fmi3GetFloat64`` entry points called directly (status checked here): one
    mesh period per call and its scalars read after it, as :class:`Fmi2Driver` does."""

    fmi = "fmi3"

    def _instantiate(self, instance_name: str) -> None:
        from fmpy.fmi3 import FMU3Slave

        md = self.model_description
        self.fmu = FMU3Slave(guid=md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=instance_name)
        self.fmu.instantiate(logMessage=fmi3_logger(self.log))
        c_uint, c_double, c_bool = ctypes.c_uint, ctypes.c_double, ctypes.c_bool
        self._c = self.fmu.component
        self._do_step = self.fmu._functions["fmi3DoStep"]
        self._get_float64 = self.fmu._functions["fmi3GetFloat64"]
        self._get_int32 = self.fmu._functions["fmi3GetInt32"]
        self._flags = [c_bool() for _ in range(3)]
        self._last = c_double()
        self._flag_refs = [ctypes.byref(f) for f in self._flags] + [ctypes.byref(self._last)]
        self._pvr = (c_uint * 3)(self.vr["x"], self.vr["v"], self.vr["lyapunov"])
        self._pval = (c_double * 3)()
        self._rvr = (c_uint * 5)(*(self.vr[n] for n in ("x", "v", "a", "meshForce",
                                                        "lyapunov")))
        self._rval = (c_double * 5)()
        self._cvr = (c_uint * 1)(self.vr["contact"])
        self._cval = (ctypes.c_int32 * 1)()

    def _reset(self) -> None:
        self.fmu.reset()

    def _set_value(self, var: Any, value: Any) -> None:
        set_fmi3_value(self.fmu, var, value)

    def _initialize(self, t0: float) -> None:
        self.fmu.enterInitializationMode(startTime=t0)
        self.fmu.exitInitializationMode()

    def _step(self, t: float, dt: float) -> None:
        mark = len(self.log)
        st = self._do_step(self._c, ctypes.c_double(t), ctypes.c_double(dt), True,
                           *self._flag_refs)
        if st > 1:  # the message only on failure: two float reprs cost more than the step
            self._check(st, f"fmi3DoStep(t={t!r}, h={dt!r})", mark)

    def _read(self) -> tuple[float, float, float, float, float, int]:
        self._get_float64(self._c, self._rvr, 5, self._rval, 5)
        self._get_int32(self._c, self._cvr, 1, self._cval, 1)
        x, v, a, force, lyapunov = self._rval
        return x, v, a, force, lyapunov, int(self._cval[0])

    def _read_state(self) -> tuple[float, float, float]:
        self._get_float64(self._c, self._pvr, 3, self._pval, 3)
        x, v, lyapunov = self._pval
        return x, v, lyapunov

    def _read_transition(self) -> tuple[float, float, float, float, int]:
        refs = [self.vr[n] for n in ("stmXX", "stmXV", "stmVX", "stmVV")]
        xx, xv, vx, vv = self.fmu.getFloat64(refs)
        return xx, xv, vx, vv, int(self.fmu.getInt32([self.vr["stmExponent"]])[0])

    def _batch(self, n: int, t: np.ndarray, xv: np.ndarray, S: np.ndarray) -> int:
        """n periods, one fmi3DoStep each, the Poincaré point read after each."""
        T, t0, k0 = self.T, self.t0, self.k
        do_step, get_float64, c = self._do_step, self._get_float64, self._c
        pvr, pval, flags = self._pvr, self._pval, self._flag_refs
        cd = ctypes.c_double
        dT = cd(T)
        mark = len(self.log)
        for i in range(n):
            tk = t0 + (k0 + i) * T
            st = do_step(c, cd(tk), dT, True, *flags)
            if st > 1:
                self.k = k0 + i
                self._check(st, f"fmi3DoStep(t={tk!r}, h={T!r})", mark)
            get_float64(c, pvr, 3, pval, 3)
            te = t0 + (k0 + i + 1) * T
            t[i] = te
            xv[i, 0] = pval[0]
            xv[i, 1] = pval[1]
            S[i] = pval[2] * (te - t0)
        return n


class LaneDriver(Fmi3Driver):
    """One lane of the ensemble FMU ``GearPairEnsemble`` (``lanes`` = 1, set again after every
    reset): one ``fmi3DoStep`` over up to ``BATCH`` mesh periods, then one ``fmi3GetFloat64`` of
    the four Poincaré arrays (times, x, v and the Lyapunov sums at every period end), so the
    per-period cost is the FMU's work. Every variable is an array of one element, the grid
    parameters (omega, stepsPerPeriod) are scalars: set and read like the plain FMU's."""

    #: periods per fmi3DoStep: the poincareCapacity set at every start
    BATCH = 256

    def _instantiate(self, instance_name: str) -> None:
        for name in ("lanes", "poincareCapacity", "poincareCount", "poincareTime", "poincareX",
                     "poincareV", "poincareLyapunovSum"):
            if name not in self.vr:
                raise FMUError(f"variable {name!r} missing from the ensemble's model description")
        super()._instantiate(instance_name)
        self._one_lane()
        c_uint, c_double = ctypes.c_uint, ctypes.c_double
        self._avr = (c_uint * 4)(*(self.vr[n] for n in ("poincareTime", "poincareX",
                                                        "poincareV", "poincareLyapunovSum")))
        self._aval = np.empty(4 * self.BATCH)
        self._aptr = self._aval.ctypes.data_as(ctypes.POINTER(c_double))
        self._nvr = (c_uint * 1)(self.vr["poincareCount"])
        self._nval = (ctypes.c_int32 * 1)()

    def _one_lane(self) -> None:
        """One lane and BATCH Poincaré points per step (structural parameters: set while the
        instance is in Instantiated mode)."""
        set_fmi3_value(self.fmu, self.vars["lanes"], 1)
        set_fmi3_value(self.fmu, self.vars["poincareCapacity"], self.BATCH)

    def _reset(self) -> None:
        self.fmu.reset()            # back to the default lanes and capacity
        self._one_lane()

    def _batch(self, n: int, t: np.ndarray, xv: np.ndarray, S: np.ndarray) -> int:
        """Up to BATCH periods in one fmi3DoStep; returns how many were done."""
        n = min(n, self.BATCH)
        tk = self.t0 + self.k * self.T
        te = self.t0 + (self.k + n) * self.T
        self._step(tk, te - tk)
        mark = len(self.log)
        st = self._get_float64(self._c, self._avr, 4, self._aptr, 4 * self.BATCH)
        self._check(st, "fmi3GetFloat64(poincare arrays)", mark)
        self._get_int32(self._c, self._nvr, 1, self._nval, 1)
        if self._nval[0] != n:
            raise FMUError(f"fmi3DoStep over {n} periods recorded {self._nval[0]} period ends")
        a = self._aval.reshape(4, self.BATCH)
        t[:n] = a[0, :n]
        xv[:n, 0] = a[1, :n]
        xv[:n, 1] = a[2, :n]
        S[:n] = a[3, :n]
        return n


def floquet_exponent(xx: float, xv: float, vx: float, vv: float, exponent: int, n: int,
                     T: float) -> tuple[float, np.ndarray]:
    """The largest Floquet exponent (per unit time) and the log-moduli of the two multipliers
    (largest first) of a period-n orbit of period T whose monodromy matrix is
    2^exponent · [[xx, xv], [vx, vv]] (the FMU's stm* locals); ValueError if it is not finite."""
    multipliers = np.linalg.eigvals(np.array([[xx, xv], [vx, vv]]))
    if not np.all(np.isfinite(multipliers)):
        raise ValueError("the state-transition matrix is not finite")
    with np.errstate(divide="ignore"):
        log_moduli = np.sort(np.log(np.abs(multipliers)))[::-1] + exponent * math.log(2.0)
    return float(log_moduli[0] / (n * T)), log_moduli


def typed_parameters(parameters: Mapping[str, Any], params: Mapping[str, Any]
                     ) -> dict[str, Any]:
    """``params`` checked against the model's ``parameters`` (name -> model variable): each value
    converted to its variable's type; :class:`ParameterError` for an unknown name or a value of
    the wrong type."""
    out = {}
    for name, value in params.items():
        var = parameters.get(name)
        if var is None:
            known = ", ".join(sorted(parameters))
            raise ParameterError(f"unknown parameter {name!r} (the model's parameters: "
                                 f"{known})")
        out[name] = _typed(var, value)
    return out


def _typed(var: Any, value: Any) -> float | int | bool:
    """``value`` converted to the type of model variable ``var`` (Real, Integer, Boolean)."""
    name = var.name
    if var.type in ("Real", "Float64"):
        try:
            return float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"{name} must be a number, not {value!r}") from None
    if var.type in ("Integer", "Int32", "UInt64"):
        try:
            f = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"{name} must be an integer, not {value!r}") from None
        if not math.isfinite(f) or f != int(f):
            raise ParameterError(f"{name} must be an integer, not {value!r}")
        return int(f)
    if var.type == "Boolean":
        if isinstance(value, str):
            low = value.strip().lower()
            if low in ("true", "1", "yes", "on"):
                return True
            if low in ("false", "0", "no", "off"):
                return False
            raise ParameterError(f"{name} must be true or false, not {value!r}")
        if value in (0, 1, True, False):
            return bool(value)
        raise ParameterError(f"{name} must be true or false, not {value!r}")
    raise ParameterError(f"{name} has the unsupported type {var.type}")
