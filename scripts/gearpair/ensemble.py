"""A driver of many parameter points in one instance: the ensemble FMU ``GearPairEnsemble``.

The ensemble (FMI 3.0 Co-Simulation) integrates ``lanes`` GearPair trajectories in lockstep:
every GearPair variable is an array over the lanes, except the grid parameters omega and
stepsPerPeriod, which all lanes share (one sub-step grid, one start time). Each lane equals the
single GearPair FMU started with the same values bit for bit. :class:`EnsembleDriver` starts a
set of points (each its own parameters and initial condition), steps batches of mesh periods and
reads every lane's Poincaré points and Lyapunov sums from the FMU's arrays (one call each), sets
lanes inactive (a lane that is done stops costing work; its state waits) and reads the Floquet
data of periodic lanes from the state-transition matrix locals.

What each lane does is a *lane program* (:mod:`gearpair.lockstep`): the studies write one
program per point, and run it on one lane here or on a single-point driver
(:class:`gearpair.driver.Driver`) with the same results.
"""

from __future__ import annotations

import ctypes
import math
import os
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .driver import (
    ENSEMBLE,
    FMUError,
    InputError,
    LogRecord,
    Run,
    _typed,
    dense_samples,
    floquet_exponent,
    fmi3_logger,
    model_identifier,
    release_instance,
    sample_times,
    set_fmi3_value,
    typed_parameters,
)

#: the parameters all lanes of one instance share (scalars of the ensemble: one sub-step grid)
GRID = ("omega", "stepsPerPeriod")
#: the most lanes one start of an instance integrates
MAX_LANES = 64
#: the Poincaré arrays, in the order they are read
RECORDS = ("poincareTime", "poincareX", "poincareV", "poincareLyapunovSum")
TRANSITION = ("stmXX", "stmXV", "stmVX", "stmVV")


def is_ensemble(fmu_path: str) -> bool:
    """Is ``fmu_path`` the ensemble FMU (model identifier ``GearPairEnsemble``)?"""
    from fmpy import read_model_description

    return model_identifier(read_model_description(fmu_path)) == ENSEMBLE


def open_ensemble(fmu_path: str, instance_name: str = "gearpair-ensemble",
                  unzipdir: str | None = None) -> EnsembleDriver:
    """The :class:`EnsembleDriver` of the ensemble FMU at ``fmu_path``."""
    from fmpy import read_model_description

    path = os.path.abspath(fmu_path)
    md = read_model_description(path)
    if model_identifier(md) != ENSEMBLE:
        raise FMUError(f"{path} is not the {ENSEMBLE} FMU (its model identifier is "
                       f"{model_identifier(md)!r})")
    return EnsembleDriver(path, md, instance_name, unzipdir)


class EnsembleDriver:
    """One instance of the ensemble FMU, reused (``fmi3Reset``) for every set of points.

    >>> ens = open_ensemble("target/fmu/fmi3/GearPairEnsemble.fmu")
    >>> ens.start([dict(xi=0.05), dict(xi=0.16, Fh=0.1)], x0=[0.0, 0.1], v0=[0.0, 0.0])
    >>> runs = ens.periods(1000)    # one Poincaré record (gearpair.driver.Run) per lane
    >>> ens.set_active([False, True])   # lane 0 waits from here on
    >>> ens.floquet({1: 1})         # lane 1's Floquet exponent over one period

    Errors of FMI calls raise :class:`FMUError` with the FMU's own messages (which name the
    lane)."""

    #: periods per fmi3DoStep at most: the poincareCapacity set at every start
    BATCH = 256

    def __init__(self, fmu_path: str, md: Any, instance_name: str,
                 unzipdir: str | None) -> None:
        from fmpy import extract
        from fmpy.fmi3 import FMU3Slave

        self.fmu_path = fmu_path
        self.model_description = md
        self._own_dir = unzipdir is None
        self.unzipdir: str = unzipdir or extract(fmu_path,
                                                 unzipdir=tempfile.mkdtemp(prefix="gearpair-"))
        self.vars = {v.name: v for v in md.modelVariables}
        self.vr = {n: v.valueReference for n, v in self.vars.items()}
        for name in ("x", "v", "lanes", "active", "poincareCount", "poincareCapacity",
                     *RECORDS, *TRANSITION, "stmExponent", *GRID):
            if name not in self.vr:
                raise FMUError(f"variable {name!r} missing from the ensemble's model description")
        #: settable model parameters (name -> variable), lyapunovStart excluded: the driver
        #: keeps it at the start time
        self.parameters = {n: v for n, v in self.vars.items()
                           if v.causality == "parameter" and n != "lyapunovStart"}
        self.defaults = {n: _typed(v, v.start) for n, v in self.parameters.items()}
        self.log: list[LogRecord] = []
        self.fmu = FMU3Slave(guid=md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=ENSEMBLE, instanceName=instance_name)
        self.fmu.instantiate(logMessage=fmi3_logger(self.log))
        self._c = self.fmu.component
        self._do_step = self.fmu._functions["fmi3DoStep"]
        self._get_float64 = self.fmu._functions["fmi3GetFloat64"]
        self._get_int32 = self.fmu._functions["fmi3GetInt32"]
        self._flag_refs = [ctypes.byref(ctypes.c_bool()) for _ in range(3)]
        self._flag_refs.append(ctypes.byref(ctypes.c_double()))
        self._record_refs = (ctypes.c_uint * 4)(*(self.vr[n] for n in RECORDS))
        self._fresh = True
        self.lanes = 0
        self.params: list[dict[str, Any]] = []
        self.active = np.zeros(0, bool)
        self.t0 = 0.0
        self.k = 0              # whole periods since t0 (of the grid: every active lane)
        self.T = 2 * math.pi
        self._S_last = np.zeros(0)
        self.samples = 1            # records per period (samplesPerPeriod) of this start
        self._periods_per_step = self.BATCH

    # -- errors ---------------------------------------------------------------------------
    def _error(self, what: str, mark: int, detail: str = "") -> FMUError:
        msgs = [m for _, _, m in self.log[mark:]] if mark <= len(self.log) else []
        return FMUError(what + (": " + "; ".join(msgs) if msgs else
                                (": " + detail if detail else "")))

    def _check(self, status: int, what: str, mark: int) -> None:
        if status > 1:
            raise self._error(f"{what} returned status {status}", mark)

    def check_parameters(self, params: Mapping[str, Any]) -> dict[str, Any]:
        """Names and types of one point's parameters checked; returns the typed values."""
        return typed_parameters(self.parameters, params)

    def grid_of(self, params: Mapping[str, Any]) -> tuple[Any, ...]:
        """The grid values (omega, stepsPerPeriod) of a point: points with equal grids can be
        lanes of one start."""
        p = dict(self.defaults)
        p.update(self.check_parameters(params))
        return tuple(p[name] for name in GRID)

    # -- life cycle -----------------------------------------------------------------------
    def start(self, points: Sequence[Mapping[str, Any]], x0: Sequence[float],
              v0: Sequence[float], t0: float = 0.0, samples_per_period: int = 1) -> None:
        """Reset (after the first use), one lane per point: its parameters (missing ones take
        the model's start values) and initial condition (x0, v0); initialise at t0 with every
        lane active. All points must have the same grid (:data:`GRID`).
        ``samples_per_period`` > 1 (a divisor of stepsPerPeriod): the FMU records every
        T/samples_per_period (its samplesPerPeriod), for :meth:`dense`."""
        n = len(points)
        if not 1 <= n <= int(self.vars["lanes"].max or MAX_LANES):
            raise InputError(f"an ensemble start needs 1 to {self.vars['lanes'].max} points, "
                             f"got {n}")
        if len(x0) != n or len(v0) != n:
            raise InputError(f"{n} points need {n} initial conditions, got {len(x0)} and "
                             f"{len(v0)}")
        typed = []
        for p in points:
            q = dict(self.defaults)
            q.update(self.check_parameters(p))
            typed.append(q)
        for name in GRID:
            values = {q[name] for q in typed}
            if len(values) > 1:
                raise InputError(f"the lanes of one ensemble share {name}; these points have "
                                 f"{sorted(values)}")
        m = samples_per_period
        steps = int(typed[0]["stepsPerPeriod"])
        if not isinstance(m, (int, np.integer)) or m < 1 or steps % m:
            raise InputError(f"samples_per_period must be a divisor of stepsPerPeriod = {steps}, "
                             f"not {m!r}")
        if m > 1 and "samplesPerPeriod" not in self.vars:
            raise FMUError(f"{self.fmu_path} records no samples inside a period (it has no "
                           "samplesPerPeriod): rebuild it, or sample with Driver.dense")
        # as many periods per step as fit about 10^6 records of all lanes, at most BATCH
        per_step = max(1, min(self.BATCH, 1_000_000 // (n * m)))
        mark = len(self.log)
        what = "initialisation"
        try:
            if not self._fresh:
                what = "fmi3Reset"
                self.fmu.reset()
            self._fresh = False
            what = f"setting lanes = {n}"
            set_fmi3_value(self.fmu, self.vars["lanes"], n)
            what = f"setting poincareCapacity = {per_step * m}"
            set_fmi3_value(self.fmu, self.vars["poincareCapacity"], per_step * m)
            if m != 1:
                what = f"setting samplesPerPeriod = {m}"
                set_fmi3_value(self.fmu, self.vars["samplesPerPeriod"], m)
            columns: dict[str, Any] = {name: [q[name] for q in typed] for name in typed[0]}
            columns.update(lyapunovStart=[float(t0)] * n, x=[float(u) for u in x0],
                           v=[float(u) for u in v0])
            for name, values in columns.items():
                var = self.vars[name]
                what = f"setting {name} = {values if len(values) <= 8 else '[...]'}"
                set_fmi3_value(self.fmu, var, values if var.dimensions else values[0])
            what = f"initialisation at t0 = {t0!r}"
            self.fmu.enterInitializationMode(startTime=float(t0))
            self.fmu.exitInitializationMode()
        except FMUError:
            raise
        except Exception as e:
            raise self._error(f"the FMU refused {what}", mark, str(e)) from None
        self.lanes = n
        self.params = typed
        self.active = np.ones(n, bool)
        self.t0 = float(t0)
        self.k = 0
        self.T = 2 * math.pi / float(typed[0]["omega"])
        self._S_last = np.zeros(n)
        self.samples = m
        self._periods_per_step = per_step
        self._records = np.empty((4, n, per_step * m))
        self._records_ptr = self._records.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        self._count_refs = (ctypes.c_uint * 1)(self.vr["poincareCount"])
        self._counts = (ctypes.c_int32 * n)()

    def close(self) -> None:
        release_instance(self.fmu, self._fresh)
        if self._own_dir:
            shutil.rmtree(self.unzipdir, ignore_errors=True)

    def __enter__(self) -> EnsembleDriver:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- lanes ----------------------------------------------------------------------------
    def set_active(self, active: Sequence[bool] | np.ndarray) -> None:
        """Which lanes the next steps integrate; an inactive lane's state waits (it costs
        nothing) and goes on from there when it is active again."""
        mask = np.asarray(active, bool)
        if mask.shape != (self.lanes,):
            raise InputError(f"active needs {self.lanes} values, got {mask.shape}")
        if np.array_equal(mask, self.active):
            return
        mark = len(self.log)
        try:
            set_fmi3_value(self.fmu, self.vars["active"], mask.tolist())
        except Exception as e:
            raise self._error("setting active", mark, str(e)) from None
        self.active = mask.copy()

    def set(self, name: str, values: Sequence[float]) -> None:
        """Change a tunable Real parameter of every lane between steps (continuation)."""
        var = self.parameters.get(name)
        if var is None or var.variability != "tunable" or var.type != "Float64":
            raise InputError(f"{name} is not a tunable Real parameter of the model")
        values = [float(u) for u in values]
        mark = len(self.log)
        try:
            set_fmi3_value(self.fmu, var, values)
        except Exception as e:
            raise self._error(f"setting {name}", mark, str(e)) from None
        for q, u in zip(self.params, values):
            q[name] = u

    @property
    def time(self) -> float:
        return self.t0 + self.k * self.T

    def states(self) -> np.ndarray:
        """Every lane's (x, v) now, an (lanes, 2) array."""
        x = self.fmu.getFloat64([self.vr["x"]], self.lanes)
        v = self.fmu.getFloat64([self.vr["v"]], self.lanes)
        return np.column_stack([x, v])

    def empty_run(self, lane: int) -> Run:
        """The record of no periods of lane ``lane`` (as ``Driver.periods(0)``)."""
        return Run(np.empty(0), np.empty((0, 2)), np.empty(0), float(self._S_last[lane]),
                   self.time)

    # -- stepping -------------------------------------------------------------------------
    def _step(self, t: float, dt: float) -> None:
        mark = len(self.log)
        st = self._do_step(self._c, ctypes.c_double(t), ctypes.c_double(dt), True,
                           *self._flag_refs)
        if st > 1:  # the message only on failure: two float reprs cost more than the step
            self._check(st, f"fmi3DoStep(t={t!r}, h={dt!r})", mark)

    def periods(self, n: int) -> list[Run | None]:
        """Advance n mesh periods; the Poincaré record of their ends for each active lane (None
        for a waiting lane)."""
        return self._advance(n, False)[0]

    def _advance(self, n: int, sampled: bool) -> tuple[list[Run | None], np.ndarray | None]:
        """n mesh periods: each active lane's Poincaré record (None for a waiting lane), and if
        ``sampled`` the x and v of every record (``samples`` per period) in an (active lanes,
        n·samples, 2) array."""
        lanes = np.flatnonzero(self.active)
        m = self.samples
        t = np.empty((len(lanes), n))
        xv = np.empty((len(lanes), n, 2))
        S = np.empty((len(lanes), n))
        samples = np.empty((len(lanes), n * m, 2)) if sampled else None
        t_start = self.time
        done = 0
        while done < n:
            k = min(n - done, self._periods_per_step)
            tk = self.t0 + self.k * self.T
            self._step(tk, self.t0 + (self.k + k) * self.T - tk)
            self.k += k
            mark = len(self.log)
            st = self._get_float64(self._c, self._record_refs, 4, self._records_ptr,
                                   self._records.size)
            self._check(st, "fmi3GetFloat64(poincare arrays)", mark)
            self._get_int32(self._c, self._count_refs, 1, self._counts, self.lanes)
            counts = np.ctypeslib.as_array(self._counts)[lanes]
            if np.any(counts != k * m):
                raise FMUError(f"fmi3DoStep over {k} periods recorded {counts.tolist()} "
                               f"points in the active lanes, not {k * m}")
            r = self._records[:, lanes, :k * m]
            ends = r[:, :, m - 1::m]        # the period ends: every m-th record
            t[:, done:done + k] = ends[0]
            xv[:, done:done + k, 0] = ends[1]
            xv[:, done:done + k, 1] = ends[2]
            S[:, done:done + k] = ends[3]
            if samples is not None:
                samples[:, done * m:(done + k) * m, 0] = r[1]
                samples[:, done * m:(done + k) * m, 1] = r[2]
            done += k
        out: list[Run | None] = [None] * self.lanes
        for i, lane in enumerate(lanes):
            out[lane] = Run(t[i], xv[i], S[i], float(self._S_last[lane]), t_start)
        if n:
            self._S_last[lanes] = S[:, -1]
        return out, samples

    def dense(self, n_periods: int, samples_per_period: int = 64,
              channels: Sequence[str] = ("x", "v")) -> list[dict[str, Any] | None]:
        """``Driver.dense`` of x and v for every active lane at once (None for a waiting lane),
        from the FMU's records: n_periods sampled m times per period, m the largest divisor of
        stepsPerPeriod not above samples_per_period, which the instance must have been started
        with (``start(..., samples_per_period=m)``). Each lane's samples are those of the
        single-point driver's ``dense`` bit for bit (the same states at the same times); its
        Poincaré record takes the Lyapunov sums from the FMU's records, as :meth:`periods`
        does. Only x and v are recorded: other channels need ``Driver.dense``."""
        unknown = set(channels) - {"x", "v"}
        if unknown:
            raise InputError(f"the ensemble samples x and v only, not {sorted(unknown)}; "
                             "Driver.dense samples the others")
        m = dense_samples(int(self.params[0]["stepsPerPeriod"]), samples_per_period)
        if m != self.samples:
            raise InputError(f"{m} samples per period need a start with samples_per_period={m} "
                             f"(this one records {self.samples})")
        ts = np.array(sample_times(self.t0, self.T, self.k, m, n_periods)[1])
        runs, samples = self._advance(n_periods, True)
        assert samples is not None
        out: list[dict[str, Any] | None] = [None] * self.lanes
        for i, lane in enumerate(np.flatnonzero(self.active)):
            d: dict[str, Any] = {"t": ts.copy()}
            for c, name in enumerate(("x", "v")):
                if name in channels:
                    d[name] = samples[i, :, c].copy()
            d["samples_per_period"] = m
            d["run"] = runs[lane]
            out[lane] = d
        return out

    # -- Floquet data ---------------------------------------------------------------------
    def floquet(self, wanted: Mapping[int, int]) -> dict[int, tuple[float, np.ndarray]]:
        """For lanes on period-n orbits at a period end (``wanted``: lane -> n): the largest
        Floquet exponent and the log-moduli of the two multipliers, from each lane's
        state-transition matrix over its next n periods (``Driver.floquet``'s numbers bit for
        bit). Lanes of one n take one step together, the others wait; the instance is then
        restored to where it was (every lane, the active ones included)."""
        if not wanted:
            return {}
        mark = len(self.log)
        saved = self.fmu.getFMUState()
        out: dict[int, tuple[float, np.ndarray]] = {}
        active = self.active
        try:
            for n in sorted(set(wanted.values())):
                group = [lane for lane, m in wanted.items() if m == n]
                # restoring first clears every lane's last step: the matrices of the lanes
                # that wait are then the identity (not a re-integration of an older step)
                self.fmu.setFMUState(saved)
                mask = np.zeros(self.lanes, bool)
                mask[group] = True
                set_fmi3_value(self.fmu, self.vars["active"], mask.tolist())
                self._step(self.time, n * self.T)
                entries = [np.asarray(self.fmu.getFloat64([self.vr[name]], self.lanes))
                           for name in TRANSITION]
                exponents = self.fmu.getInt32([self.vr["stmExponent"]], self.lanes)
                for lane in group:
                    xx, xv, vx, vv = (float(e[lane]) for e in entries)
                    try:
                        out[lane] = floquet_exponent(xx, xv, vx, vv, int(exponents[lane]), n,
                                                     self.T)
                    except ValueError as e:
                        raise self._error(f"lane {lane}: {e}", mark) from None
        finally:
            self.fmu.setFMUState(saved)
            self.fmu.freeFMUState(saved)
            self.active = active
        return out
