"""A fast fmpy driver for the GearPair co-simulation FMU.

One extracted FMU, one ``FMU2Slave`` instance reused through ``fmi2Reset`` for every parameter
point, value references looked up once, ctypes value arrays preallocated, and the raw
``fmi2DoStep`` / ``fmi2GetReal`` entry points called directly (status checked here) so that one mesh
period costs one ``doStep`` and one ``getReal``.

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
import math
import os
import shutil
import tempfile
from dataclasses import dataclass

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


def default_fmu_path() -> str:
    """``$GEARPAIR_FMU``, else ``target/fmu/GearPair.fmu`` of the source tree this package is in,
    else ``target/fmu/GearPair.fmu`` under the current directory (for an installed package)."""
    env = os.environ.get("GEARPAIR_FMU")
    if env:
        return env
    here = os.path.dirname(os.path.abspath(__file__))
    tree = os.path.normpath(os.path.join(here, "..", "..", "target", "fmu", "GearPair.fmu"))
    if os.path.isfile(tree):
        return tree
    return os.path.join(os.getcwd(), "target", "fmu", "GearPair.fmu")


def dense_samples(steps_per_period: int, wanted: int = 64) -> int:
    """Largest divisor of stepsPerPeriod that is <= wanted (samples stay on the sub-step grid)."""
    for m in range(min(wanted, steps_per_period), 0, -1):
        if steps_per_period % m == 0:
            return m
    return 1


@dataclass
class Run:
    """Poincaré record of one run: points at t0 + k·T for k = 1..n, and the Lyapunov sums."""
    t: np.ndarray        # (n,) times of the period ends
    xv: np.ndarray       # (n, 2) Poincaré points
    S: np.ndarray        # (n,) accumulated log growth sum at those times (see module doc)
    S0: float = 0.0      # the sum at the start of the record
    t_start: float = 0.0  # time at the start of the record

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


def _logging_callbacks(sink: list):
    """fmi2 callbacks whose logger appends (status, category, message) to ``sink``.

    fmpy's native logger proxy formats the variadic message before it reaches Python."""
    import fmpy
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

    def logger(component, instance_name, status, category, message):
        sink.append((int(status), (category or b"").decode("utf-8", "replace"),
                     (message or b"").decode("utf-8", "replace")))
        del sink[:-50]                                   # keep the last 50 messages

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    try:
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(ctypes.byref(cb))
    except Exception:  # pragma: no cover - fmpy without its native proxy: messages unformatted
        pass
    cb._py_logger = logger                               # keep the callable alive
    return cb


class GearPair:
    """One GearPair FMU instance, reused across parameter points.

    >>> gp = GearPair("target/fmu/GearPair.fmu")
    >>> gp.start(dict(xi=0.16, Fh=0.1), x0=0.0, v0=0.0)
    >>> run = gp.periods(1000)      # Poincaré points after each of 1000 periods

    Errors of FMI calls raise :class:`FMUError` whose text includes the messages the FMU logged
    through the fmi2 logger callback (e.g. "fmi2SetReal: xi = -0.1 is below its minimum 0")."""

    def __init__(self, fmu_path: str | None = None, instance_name: str = "gearpair",
                 unzipdir: str | None = None):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.fmu_path = os.path.abspath(fmu_path or default_fmu_path())
        if not os.path.isfile(self.fmu_path):
            raise FileNotFoundError(self.fmu_path)
        md = read_model_description(self.fmu_path)
        self.model_description = md
        self._own_dir = unzipdir is None
        self.unzipdir = unzipdir or extract(self.fmu_path,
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
        self.log: list = []
        self._callbacks = _logging_callbacks(self.log)
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=instance_name)
        self.fmu.instantiate(callbacks=self._callbacks)
        self._fresh = True
        c_uint, c_double = ctypes.c_uint, ctypes.c_double
        self._c = self.fmu.component
        self._do_step = self.fmu._functions["fmi2DoStep"]
        self._get_real = self.fmu._functions["fmi2GetReal"]
        self._get_int = self.fmu._functions["fmi2GetInteger"]
        self._set_real = self.fmu._functions["fmi2SetReal"]
        # poincaré read: x, v, lyapunov
        self._pvr = (c_uint * 3)(self.vr["x"], self.vr["v"], self.vr["lyapunov"])
        self._pval = (c_double * 3)()
        # dense read: x, v, a, meshForce
        self._dvr = (c_uint * 4)(self.vr["x"], self.vr["v"], self.vr["a"], self.vr["meshForce"])
        self._dval = (c_double * 4)()
        self._cvr = (c_uint * 1)(self.vr["contact"])
        self._cval = (ctypes.c_int * 1)()
        self._one_vr = (c_uint * 1)()
        self._one_val = (c_double * 1)()
        self.params: dict = {}
        self.t0 = 0.0
        self.k = 0          # whole periods done since t0 (plus _frac samples of a period)
        self.T = 2 * math.pi

    # -- errors ----------------------------------------------------------------------------
    def _error(self, what: str, mark: int, detail: str = "") -> FMUError:
        """FMUError for a failed call, with the messages the FMU logged since ``mark``."""
        msgs = [m for _, _, m in self.log[mark:]] if mark <= len(self.log) else []
        text = what + (": " + "; ".join(msgs) if msgs else (": " + detail if detail else ""))
        return FMUError(text)

    def check_parameters(self, params: dict) -> dict:
        """Names and types checked against the model description; returns the typed values.

        Raises :class:`ParameterError` for an unknown name or a value of the wrong type. Range
        checks are the FMU's (its message reaches the caller through :class:`FMUError`)."""
        out = {}
        for name, value in params.items():
            var = self.parameters.get(name)
            if var is None:
                known = ", ".join(sorted(self.parameters))
                raise ParameterError(f"unknown parameter {name!r} (the model's parameters: "
                                     f"{known})")
            out[name] = _typed(var, value)
        return out

    # -- life cycle ---------------------------------------------------------------------------
    def start(self, params: dict | None = None, x0: float = 0.0, v0: float = 0.0,
              t0: float = 0.0) -> None:
        """Reset (after the first use), set parameters and the initial state, initialise.

        ``params`` may contain any parameter of the model (xi, eps, b, Fm, Fh, omega, phi,
        stepsPerPeriod, locateContacts, ...); missing ones take the model's start values.
        lyapunovStart is set to t0."""
        p = dict(self.defaults)
        p.update(self.check_parameters(params or {}))
        fmu = self.fmu
        mark = len(self.log)
        what = "initialisation"
        try:
            if not self._fresh:
                what = "fmi2Reset"
                fmu.reset()
            self._fresh = False
            reals = {n: float(v) for n, v in p.items() if self.vars[n].type == "Real"}
            reals["lyapunovStart"] = float(t0)
            reals["x"] = float(x0)
            reals["v"] = float(v0)
            for n, v in reals.items():       # one call per value: the message names the value
                what = f"setting {n} = {v!r}"
                fmu.setReal([self.vr[n]], [v])
            for n, v in p.items():
                what = f"setting {n} = {v!r}"
                if self.vars[n].type == "Integer":
                    fmu.setInteger([self.vr[n]], [int(v)])
                elif self.vars[n].type == "Boolean":
                    fmu.setBoolean([self.vr[n]], [bool(v)])
            what = f"fmi2SetupExperiment(startTime={t0!r})"
            fmu.setupExperiment(startTime=t0)
            what = "fmi2EnterInitializationMode"
            fmu.enterInitializationMode()
            what = "fmi2ExitInitializationMode"
            fmu.exitInitializationMode()
        except FMUError:
            raise
        except Exception as e:
            raise self._error(f"the FMU refused {what}", mark, str(e)) from None
        self.params = p
        self.t0 = float(t0)
        self.k = 0
        self._sub = 0
        self.T = 2 * math.pi / float(p["omega"])
        self._S_last = 0.0

    def set(self, name: str, value: float) -> None:
        """Change a tunable Real parameter between steps (continuation)."""
        var = self.parameters.get(name)
        if var is None or var.variability != "tunable" or var.type != "Real":
            raise ParameterError(f"{name} is not a tunable Real parameter of the model (fixed "
                                 "parameters such as omega need a new start(); lyapunovStart is "
                                 "kept at the start time by this driver)")
        self._one_vr[0] = self.vr[name]
        self._one_val[0] = float(value)
        mark = len(self.log)
        st = self._set_real(self._c, self._one_vr, 1, self._one_val)
        if st > 1:
            raise self._error(f"fmi2SetReal({name}={value}) returned status {st}", mark)
        self.params[name] = float(value)

    def close(self) -> None:
        try:
            self.fmu.terminate()
        except Exception:
            pass
        try:
            self.fmu.freeInstance()
        except Exception:
            pass
        if self._own_dir:
            shutil.rmtree(self.unzipdir, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- stepping -----------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.t0 + self.k * self.T

    def _step(self, t: float, dt: float) -> None:
        mark = len(self.log)
        st = self._do_step(self._c, ctypes.c_double(t), ctypes.c_double(dt), 1)
        if st > 1:
            raise self._error(f"fmi2DoStep(t={t!r}, h={dt!r}) returned status {st} with "
                              f"parameters {self.params}", mark)

    def periods(self, n: int) -> Run:
        """Advance n mesh periods, one doStep each; return the Poincaré record."""
        if self._sub:
            raise FMUError("instance is between grid periods; call periods() only on t0 + kT")
        t = np.empty(n)
        xv = np.empty((n, 2))
        S = np.empty(n)
        T, t0 = self.T, self.t0
        ls = t0
        k0 = self.k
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
                raise self._error(f"fmi2DoStep(t={tk!r}, h={T!r}) returned status {st} with "
                                  f"parameters {self.params}", mark)
            get_real(c, pvr, 3, pval)
            te = t0 + (k0 + i + 1) * T
            t[i] = te
            xv[i, 0] = pval[0]
            xv[i, 1] = pval[1]
            S[i] = pval[2] * (te - ls)
        self.k = k0 + n
        run = Run(t, xv, S, self._S_last, t0 + k0 * T)
        if n:
            self._S_last = S[-1]
        return run

    def dense(self, n_periods: int, samples_per_period: int = 64) -> dict:
        """Advance n_periods sampling (t, x, v, a, meshForce, contact) m times per period, where
        m is the largest divisor of stepsPerPeriod not above samples_per_period. The Poincaré
        record of the same periods is returned under "run" (a :class:`Run`)."""
        m = dense_samples(int(self.params["stepsPerPeriod"]), samples_per_period)
        N = n_periods * m
        out = {k: np.empty(N) for k in ("t", "x", "v", "a", "meshForce")}
        out["contact"] = np.empty(N, dtype=np.int32)
        T, t0, k0 = self.T, self.t0, self.k
        ls = t0
        dt = T / m
        pt = np.empty(n_periods)
        pxv = np.empty((n_periods, 2))
        pS = np.empty(n_periods)
        lvr = (ctypes.c_uint * 1)(self.vr["lyapunov"])
        lval = (ctypes.c_double * 1)()
        for i in range(N):
            kk, j = divmod(i, m)
            tk = t0 + (k0 + kk) * T + j * dt
            self._step(tk, dt)
            self._get_real(self._c, self._dvr, 4, self._dval)
            self._get_int(self._c, self._cvr, 1, self._cval)
            te = t0 + (k0 + kk + 1) * T if j == m - 1 else tk + dt
            out["t"][i] = te
            out["x"][i], out["v"][i], out["a"][i], out["meshForce"][i] = self._dval
            out["contact"][i] = self._cval[0]
            if j == m - 1:
                self._get_real(self._c, lvr, 1, lval)
                pt[kk] = te
                pxv[kk] = self._dval[0], self._dval[1]
                pS[kk] = lval[0] * (te - ls)
        run = Run(pt, pxv, pS, self._S_last, t0 + k0 * T)
        self.k = k0 + n_periods
        if n_periods:
            self._S_last = pS[-1]
        out["samples_per_period"] = m
        out["run"] = run
        return out

    def state(self) -> tuple[float, float]:
        """The current (x, v)."""
        x, v = self.fmu.getReal([self.vr["x"], self.vr["v"]])
        return x, v


def _typed(var, value):
    """``value`` converted to the type of model variable ``var`` (Real, Integer, Boolean)."""
    name = var.name
    if var.type == "Real":
        try:
            return float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"{name} must be a number, not {value!r}") from None
    if var.type == "Integer":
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
