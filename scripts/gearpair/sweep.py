"""Parameter sweeps of the GearPair FMU: fixed initial condition, continuation, several ICs.

Modes (``mode`` in every record):

- ``fixed``: every parameter value starts from the same initial condition (default (0, 0)) after
  an ``fmi2Reset``; ``transient`` periods are dropped, ``keep`` periods are kept.
- ``up`` / ``down`` (continuation): one instance walks the values in increasing / decreasing order;
  the parameter is changed through the tunable parameter between two ``doStep`` calls and the state
  (x, v, the tangent vector and time) is carried over. The first value gets ``transient`` periods,
  each following one ``transient_cont`` periods.
- ``ics``: like ``fixed`` but for each of several initial conditions, to expose coexisting
  attractors (one record per value and initial condition).

Work is cut into units (chunks of points, or whole continuation branches) and run over local
processes (``workers``, default all cores) or a Dask distributed scheduler (``scheduler`` =
"tcp://host:port" or a ``distributed.Client``); the FMU's bytes are shipped to Dask workers, so
they need no shared file system. Progress is shown with tqdm.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import parallel
from .classify import MAX_PERIOD, MIN_RETURNS, attractor_size, classify, lyapunov_stderr
from .driver import Driver, Run
from .lockstep import (
    Program,
    Start,
    drive,
    drive_lanes,
    floquet_on_lanes,
    lane_groups,
    put_floquet,
    run_programs,
)
from .output import Record, Result, envelope, study_meta
from .parallel import FMU, Progress, get_driver

DEFAULT_TRANSIENT = 2000      # periods dropped (see REPRODUCTION.md: measured settling)
DEFAULT_KEEP = 256            # periods kept (period-n tested up to 64 with >= 192 returns)
DEFAULT_TRANSIENT_CONT = 500  # periods dropped after each continuation step
LYAP_BLOCKS = 8
EARLY_BLOCK = 100             # periods per block of the finite-time exponents kept for the record
EARLY_BLOCKS = 10             # the first 1000 periods, transient included
# Stop when settled: the transient ends early once the orbit repeats, for some n <= 64, to
# SETTLE_RTOL of its size over the last SETTLE_WINDOW periods with a negative exponent there.
# Such an orbit has converged far inside the classifier's return tolerance (1e-3 of the size),
# so more transient periods would not change its class (scripts/bench/settle_check.py compares
# every xi of both sweeps and the evidence studies with and without this rule).
SETTLE_WINDOW = 128
SETTLE_RTOL = 1e-6
SETTLE_CHECK = 128            # periods between two checks

#: the columns of a sweep's CSV file (:func:`csv_rows`), one row per record
CSV_COLUMNS = ("mode", "param", "value", "phi", "class", "period", "curves", "clusters",
               "lyapunov", "lyapunov_stderr", "settle_periods", "transient", "keep",
               "initial_condition")


def validate(fmu: FMU, params: Mapping[str, Any], name: str | None = None,
             values: Iterable[float] = (),
             ics: Iterable[Sequence[float]] = ((0.0, 0.0),)) -> None:
    """Start the model here, in the calling process, with ``params`` and each of the extreme
    ``values`` of ``name`` (and the extreme initial conditions) before any work is sent out, so
    that a bad input is one clear error (the FMU's own message in :class:`FMUError`, or
    :class:`ParameterError`) rather than a failure inside a worker process."""
    gp = get_driver(fmu)
    vals = [float(v) for v in values]
    cases = [None] if not vals else sorted({min(vals), max(vals)})
    ics = list(ics) or [(0.0, 0.0)]
    xs = [float(x) for x, _ in ics]
    vs = [float(v) for _, v in ics]
    corners = {(min(xs), min(vs)), (max(xs), max(vs))}
    for val in cases:
        p = dict(params)
        if val is not None and name is not None:
            p[name] = val
        for x0, v0 in sorted(corners):
            gp.start(p, x0, v0)


# ------------------------------------------------------------------------------------------
# analysis of one Poincaré record
def settle_periods(xv: np.ndarray, n: int, tol: float) -> int:
    """Periods until the orbit stays on its period-n cycle: the smallest k such that every later
    n-return closes within tol (measured over the whole record, transient included)."""
    d = np.abs(xv[n:] - xv[:-n]).max(axis=1)
    bad = np.nonzero(d > tol)[0]
    return int(bad[-1] + 1 + n) if bad.size else 0


_RETURN_INDEX: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _returns(window: int) -> tuple[np.ndarray, np.ndarray]:
    """Index arrays of the n-returns k -> k + n, n = 1..64, k < window - 64 (the same number of
    returns for every n), made once per window length."""
    if window not in _RETURN_INDEX:
        n = np.arange(1, MAX_PERIOD + 1)[:, None]
        k = np.arange(window - MAX_PERIOD)[None, :]
        _RETURN_INDEX[window] = (k + 0 * n, k + n)
    return _RETURN_INDEX[window]


def has_settled(xv: np.ndarray, lyapunov: float) -> bool:
    """Has this window of Poincaré points converged onto a period-n orbit (n <= 64): every
    n-return within SETTLE_RTOL of the attractor size, and a negative exponent over it?"""
    if not lyapunov < 0.0 or len(xv) < MAX_PERIOD + MIN_RETURNS:
        return False
    tol = SETTLE_RTOL * attractor_size(xv)
    # quick necessary condition: the last point returns for some n (rejects chaos cheaply)
    last = np.abs(xv[-MAX_PERIOD - 1:-1] - xv[-1]).max(axis=1)
    if last.min() > tol:
        return False
    start, end = _returns(len(xv))
    residual = np.abs(xv[end] - xv[start]).max(axis=(1, 2))    # one per n
    return bool(residual.min() <= tol)


def settled(transient: int, keep: int, settle: bool = True) -> Program:
    """Lane program: up to ``transient`` periods, stopped early once the orbit has settled (see
    SETTLE_*), then ``keep`` kept periods. Returns the whole record and the transient periods
    used."""
    parts = []
    done = 0
    while done < transient:
        step = min(SETTLE_CHECK, transient - done) if settle else transient - done
        parts.append((yield step))
        done += step
        if settle and done >= SETTLE_WINDOW and done < transient:
            run = Run.concat(_last_parts(parts, SETTLE_WINDOW + 1))
            first = len(run.t) - SETTLE_WINDOW
            if has_settled(run.xv[first:], run.lyapunov(first)):
                break
    parts.append((yield keep))
    return Run.concat(parts), done


def _last_parts(parts: list[Run], periods: int) -> list[Run]:
    """The fewest last ``parts`` that hold ``periods`` periods (all if they hold fewer): the
    settle test reads the last window and the sums just before it, which these hold as the
    whole record does (concatenating every part at each test made the test quadratic)."""
    held = 0
    for i in range(len(parts) - 1, -1, -1):
        held += len(parts[i].t)
        if held >= periods:
            return parts[i:]
    return parts


def run_settled(gp: Driver, transient: int, keep: int, settle: bool = True
                ) -> tuple[Run, int]:
    """:func:`settled` on a started single-point driver."""
    result: tuple[Run, int] = drive(gp, settled(transient, keep, settle))
    return result


def analyse(run: Run, transient: int, keep: int) -> Record:
    kept = run.xv[transient:transient + keep]
    lam = run.lyapunov(transient, transient + keep)
    se = lyapunov_stderr(run.block_exponents(transient, LYAP_BLOCKS))
    c = classify(kept, lam, se)
    rec = c.to_dict()
    rec["settle_periods"] = (settle_periods(run.xv[:transient + keep], c.period, c.tol)
                             if c.period else None)
    rec["poincare"] = np.round(kept, 12).tolist()
    # finite-time exponents over consecutive 100-period blocks from the start of the run
    # (transient included): shows chaotic transients before a periodic attractor is reached
    nb = min(EARLY_BLOCKS, len(run.t) // EARLY_BLOCK)
    rec["early_lyapunov"] = [round(run.lyapunov(i * EARLY_BLOCK, (i + 1) * EARLY_BLOCK), 6)
                             for i in range(nb)]
    return rec


def with_floquet(gp: Driver, rec: Record) -> Record:
    """For a period-n record (the instance at the end of its kept periods): the exponent from
    the Floquet multipliers of the orbit (``Driver.floquet``) instead of the finite-window
    estimate, which is kept as ``lyapunov_window``. The window estimate of a periodic orbit
    scatters by its block standard error (about 1e-3 per unit time for 256 kept periods when
    the multipliers are complex), so two windows of the same orbit differ by that much; the
    multipliers do not depend on the window."""
    n = rec.get("period")
    if not n:
        return rec
    return put_floquet(rec, *gp.floquet(n))


def truncate_points(rec: Record, n: int) -> Record:
    if len(rec["poincare"]) > n:
        rec["poincare"] = rec["poincare"][-n:]
        rec["poincare_stored"] = n
    return rec


def _base_record(params: Mapping[str, Any], name: str, value: float, mode: str, x0: float,
                 v0: float, transient: int, keep: int, transient_max: int | None = None
                 ) -> Record:
    params = {k: v for k, v in params.items() if k != "lyapunovStart"}
    return {"param": name, name: float(value), "value": float(value), "mode": mode,
            "initial_condition": [float(x0), float(v0)], "transient": int(transient),
            "transient_max": int(transient if transient_max is None else transient_max),
            "keep": int(keep),
            "params": {k: (float(v) if isinstance(v, float) else v) for k, v in params.items()}}


def point_program(params: Mapping[str, Any], name: str, value: float, x0: float, v0: float,
                  transient: int, keep: int, mode: str, settle: bool) -> Program:
    """Lane program of one point started with ``params`` (all its values) from (x0, v0):
    :func:`settled`, then the record analysed (the Floquet exponent is the caller's)."""
    run, used = yield from settled(transient, keep, settle)
    rec = _base_record(params, name, value, mode, x0, v0, used, keep, transient)
    rec.update(analyse(run, used, keep))
    return rec


def run_point(fmu: FMU, params: Mapping[str, Any], name: str, value: float, x0: float = 0.0,
              v0: float = 0.0,
              transient: int = DEFAULT_TRANSIENT, keep: int = DEFAULT_KEEP,
              mode: str = "fixed", settle: bool = True) -> Record:
    """One parameter point from (x0, v0) on the single-point driver: up to ``transient``
    periods (fewer once settled, unless ``settle`` is false), then ``keep`` kept periods,
    analysed."""
    gp = get_driver(fmu)
    p = dict(params)
    p[name] = value
    gp.start(p, x0, v0)
    rec = drive(gp, point_program(gp.params, name, value, x0, v0, transient, keep, mode, settle))
    return with_floquet(gp, rec)


@dataclass(frozen=True)
class Point:
    """One point of :func:`run_points`: its parameters (``name`` = ``value`` among them), its
    initial condition and how it runs (see :func:`run_point`)."""
    params: Mapping[str, Any]
    name: str
    value: float
    x0: float = 0.0
    v0: float = 0.0
    transient: int = DEFAULT_TRANSIENT
    keep: int = DEFAULT_KEEP
    mode: str = "fixed"
    settle: bool = True


def run_points(fmu: FMU, points: Sequence[Point], progress: Progress | None = None
               ) -> list[Record]:
    """:func:`run_point` for each point, in order: on the lanes of the ensemble FMU or one
    after the other on a single GearPair FMU (``lockstep.run_programs``), the same records
    either way."""
    starts = [Start(dict(p.params, **{p.name: p.value}), p.x0, p.v0) for p in points]

    def program(i: int, params: dict[str, Any]) -> Program:
        p = points[i]
        return point_program(params, p.name, p.value, p.x0, p.v0, p.transient, p.keep, p.mode,
                             p.settle)

    records: list[Record] = run_programs(fmu, starts, program, progress, floquet=True)
    return records


def run_branch(fmu: FMU, params: Mapping[str, Any], name: str, values: Sequence[float],
               x0: float = 0.0, v0: float = 0.0, transient: int = DEFAULT_TRANSIENT,
               keep: int = DEFAULT_KEEP, transient_cont: int = DEFAULT_TRANSIENT_CONT,
               mode: str = "up", progress: Progress | None = None) -> list[Record]:
    """Continuation along ``values`` (in the given order), state carried over, on the
    single-point driver. Every transient runs in full: one stopped when settled would hand the
    next value another iterate of the orbit as its initial condition (a period-n orbit has n of
    them), and a point near a bifurcation can then end on another attractor (measured: 4 of 802
    classes changed in the light-load up/down continuation, scripts/bench/settle_check.py
    --evidence). Several branches in lockstep: :func:`run_branches`."""
    gp = get_driver(fmu)
    p = dict(params)
    p[name] = values[0]
    gp.start(p, x0, v0)
    out: list[Record] = []
    for i, value in enumerate(values):
        tr = transient if i == 0 else transient_cont
        if i:
            gp.set(name, value)
        rec = drive(gp, branch_program(gp.params, name, value, mode, gp.state(), tr, keep, i))
        out.append(with_floquet(gp, rec))
        if progress is not None:
            progress(1)
    return out


# ------------------------------------------------------------------------------------------
# the bodies of the work units (gearpair.parallel.Unit targets)
def points_unit(fmu: FMU, items: Sequence[tuple[float, float, float]],
                params: Mapping[str, Any], name: str, transient: int, keep: int, mode: str,
                settle: bool, store_points: int | None = None,
                progress: Progress | None = None) -> list[Record]:
    """:func:`run_points` for each item (value, x0, v0); ``store_points``: see
    :func:`stored`."""
    return stored(run_points(fmu, [Point(params, name, value, x0, v0, transient, keep, mode,
                                         settle) for value, x0, v0 in items], progress),
                  store_points)


def stored(records: list[Record], store_points: int | None) -> list[Record]:
    """``records`` with only their last ``store_points`` Poincaré points (all if None): cut in
    the worker, the points a study does not store are not sent back (in the reproduction they
    were half of its results' bytes)."""
    if store_points is not None:
        for r in records:
            truncate_points(r, store_points)
    return records


def tasks_unit(fmu: FMU, tasks: Sequence[Mapping[str, Any]],
               progress: Progress | None = None) -> list[Record]:
    """:func:`run_points` for each task, a dict of its own parameters, name, x0, v0,
    transient, keep, mode and settle (heterogeneous points: the reproduction's evidence
    runs)."""
    points = []
    for t in tasks:
        name = t.get("name", "xi")
        points.append(Point(dict(t["params"]), name, t["params"][name], t["x0"], t["v0"],
                            t["transient"], t["keep"], t.get("mode", "fixed"),
                            t.get("settle", True)))
    return run_points(fmu, points, progress)


@dataclass(frozen=True)
class Branch:
    """One continuation branch of :func:`run_branches`: along ``values`` of the swept
    parameter, in this order, from (x0, v0), its records marked ``mode``."""
    params: Mapping[str, Any]
    values: Sequence[float]
    x0: float = 0.0
    v0: float = 0.0
    mode: str = "up"


def run_branches(fmu: FMU, branches: Sequence[Branch], name: str,
                 transient: int = DEFAULT_TRANSIENT, keep: int = DEFAULT_KEEP,
                 transient_cont: int = DEFAULT_TRANSIENT_CONT,
                 progress: Progress | None = None) -> list[list[Record]]:
    """:func:`run_branch` for each branch: on the ensemble FMU the branches are lanes of one
    instance in lockstep (a continuation cannot be split across parameter values, but branches
    are independent); on a single GearPair FMU one after the other. The same records either
    way."""
    if not parallel.has_ensemble(fmu):
        return [run_branch(fmu, b.params, name, b.values, b.x0, b.v0, transient, keep,
                           transient_cont, b.mode, progress) for b in branches]
    ens = parallel.get_ensemble(fmu)
    out: list[list[Record]] = [[] for _ in branches]
    firsts = [dict(b.params, **{name: b.values[0]}) for b in branches]
    for lanes in lane_groups(ens, firsts):
        group = [branches[i] for i in lanes]
        ens.start([firsts[i] for i in lanes], [b.x0 for b in group], [b.v0 for b in group])
        for step in range(max(len(b.values) for b in group)):
            live = [step < len(b.values) for b in group]
            if step:
                ens.set(name, [b.values[step] if on else ens.params[k][name]
                               for k, (b, on) in enumerate(zip(group, live))])
            states = ens.states()
            tr = transient if step == 0 else transient_cont
            programs: list[Program | None] = [
                branch_program(ens.params[k], name, b.values[step], b.mode, states[k], tr,
                               keep, step) if on else None
                for k, (b, on) in enumerate(zip(group, live))]
            records = drive_lanes(ens, programs, progress)
            floquet_on_lanes(ens, records)
            for k, rec in zip(lanes, records):
                if rec is not None:
                    out[k].append(rec)
    return out


def branch_program(params: Mapping[str, Any], name: str, value: float, mode: str,
                   state: Sequence[float], transient: int, keep: int, step: int) -> Program:
    """Lane program of one value of a continuation branch from the carried ``state``: every
    transient in full (see :func:`run_branch`), then the record analysed."""
    run, used = yield from settled(transient, keep, settle=False)
    rec = _base_record(params, name, value, mode, state[0], state[1], used, keep, transient)
    rec["initial_condition_note"] = ("initial condition of the branch" if step == 0 else
                                     "state carried from the previous value")
    rec.update(analyse(run, used, keep))
    return rec


def branches_unit(fmu: FMU, branches: Sequence[Branch], name: str, transient: int, keep: int,
                  transient_cont: int, store_points: int | None = None,
                  progress: Progress | None = None) -> list[list[Record]]:
    """:func:`run_branches`: the records of each branch (``store_points``: :func:`stored`)."""
    return [stored(branch, store_points) for branch in
            run_branches(fmu, branches, name, transient, keep, transient_cont, progress)]


def sweep_units(fmu: str, params: Mapping[str, Any], name: str, values: Sequence[float],
                mode: str = "fixed", ics: Sequence[Sequence[float]] = ((0.0, 0.0),),
                transient: int = DEFAULT_TRANSIENT, keep: int = DEFAULT_KEEP,
                transient_cont: int = DEFAULT_TRANSIENT_CONT, settle: bool = True,
                n_chunks: int = 16, branches_per_unit: int = 1,
                skip: Collection[tuple[float, float, float]] = (),
                store_points: int | None = None) -> list[parallel.Unit]:
    """The work units of :func:`sweep` (see there): chunks of independent points ("fixed",
    "ics"; at most ``n_chunks``), or continuation branches ("up", "down", "updown"), up to
    ``branches_per_unit`` per unit (lanes in lockstep on the ensemble). ``skip``: points
    (value, x0, v0) of "fixed" or "ics" not to run (the caller has their records).
    ``store_points``: the Poincaré points each record keeps (:func:`stored`)."""
    fmu = os.path.abspath(fmu)
    if mode in ("fixed", "ics"):
        use = ics[:1] if mode == "fixed" else ics
        items = [(v, float(x0), float(v0)) for v in values for (x0, v0) in use
                 if (v, float(x0), float(v0)) not in skip]
        return [parallel.unit(fmu, "gearpair.sweep:points_unit", chunk, params=dict(params),
                              name=name, transient=transient, keep=keep, mode=mode,
                              settle=settle, store_points=store_points)
                for chunk in parallel.chunks(items, n_chunks)]
    if mode not in ("up", "down", "updown"):
        raise ValueError(f"unknown mode {mode!r}")
    x0, v0 = ics[0]
    srt = sorted(values)
    branches = [Branch(dict(params), srt if d == "up" else srt[::-1], float(x0), float(v0), d)
                for d in (["up", "down"] if mode == "updown" else [mode])]
    return branch_units(fmu, branches, name, transient, keep, transient_cont,
                        branches_per_unit, store_points)


def branch_units(fmu: str, branches: Sequence[Branch], name: str, transient: int, keep: int,
                 transient_cont: int, per_unit: int = 1,
                 store_points: int | None = None) -> list[parallel.Unit]:
    """Continuation branches in units of ``per_unit`` (consecutive) branches
    (``store_points``: :func:`stored`)."""
    return [parallel.unit(fmu, "gearpair.sweep:branches_unit", group,
                          size=sum(len(b.values) for b in group), name=name,
                          transient=transient, keep=keep, transient_cont=transient_cont,
                          store_points=store_points)
            for group in parallel.chunks(branches, math.ceil(len(branches) / per_unit))]


def unit_records(units: Sequence[parallel.Unit], results: Sequence[list[Any]]) -> list[Record]:
    """The records of a study's units in order (a branch unit's branch after branch)."""
    records: list[Record] = []
    for u, res in zip(units, results):
        if u.target == "gearpair.sweep:branches_unit":
            records += [r for branch in res for r in branch]
        else:
            records += res
    return records


def sweep(fmu: str, params: Mapping[str, Any], name: str = "xi",
          values: Iterable[float] | None = None, mode: str = "fixed",
          ics: Sequence[Sequence[float]] = ((0.0, 0.0),), transient: int = DEFAULT_TRANSIENT,
          keep: int = DEFAULT_KEEP, transient_cont: int = DEFAULT_TRANSIENT_CONT,
          workers: int | None = None, scheduler: Any = None, progress: bool = True,
          chunks_per_worker: int = 8, store_points: int | None = None,
          settle: bool = True) -> Result:
    """Sweep parameter ``name`` over ``values``.

    store_points: keep only the last that many Poincaré points in each record (all by default;
    the classification always uses all ``keep`` points).

    settle: end each transient early once the orbit has settled onto a periodic orbit (see
    SETTLE_*); chaotic and unsettled points keep the full ``transient``. Modes "fixed" and "ics"
    only: continuation branches carry their state and run every transient in full
    (:func:`run_branch`).

    mode: "fixed" (first of ``ics``), "ics" (all of ``ics``), "up", "down" or "updown"
    (continuation from the first of ``ics``). Returns {"meta": ..., "records": [...]}.

    On the ensemble FMU the points of a chunk are lanes of one instance (:func:`run_points`);
    continuation branches are lanes of one instance when there are more branches than
    workers."""
    if values is None:
        values = np.linspace(0.01, 0.2, 401)
    values = [float(v) for v in values]
    fmu = os.path.abspath(fmu)
    t_start = time.time()
    # branches share a unit (lockstep lanes) only where there are fewer local workers
    lockstep = 2 if scheduler is None and parallel.n_workers(workers) == 1 else 1
    units = sweep_units(fmu, params, name, values, mode, ics, transient, keep, transient_cont,
                        settle, parallel.n_workers(workers) * chunks_per_worker,
                        branches_per_unit=lockstep, store_points=store_points)
    results = parallel.execute(units, workers, scheduler, progress, desc=f"{mode} {name}")
    return sweep_result(unit_records(units, results), fmu, params, name, mode, ics, transient,
                        keep, transient_cont, settle, len(values), time.time() - t_start,
                        workers, scheduler, store_points)


def sweep_result(records: list[Record], fmu: str, params: Mapping[str, Any], name: str,
                 mode: str, ics: Sequence[Sequence[float]], transient: int, keep: int,
                 transient_cont: int, settle: bool, n_values: int, seconds: float,
                 workers: int | None, scheduler: Any, store_points: int | None) -> Result:
    """The result envelope of a sweep from its records (in order; ``store_points``: cut
    here too, for records the units did not make)."""
    stored(records, store_points)
    meta = study_meta("sweep", fmu, params, param=name, mode=mode,
                      ics=[list(map(float, ic)) for ic in ics], transient=transient, keep=keep,
                      settle=settle and mode in ("fixed", "ics"),
                      transient_cont=transient_cont if mode in ("up", "down", "updown")
                      else None, n_values=n_values,
                      seconds=round(seconds, 2),
                      scheduler=str(scheduler) if scheduler is not None else None,
                      workers=workers or os.cpu_count())
    return envelope(meta, records)


def csv_rows(result: Result) -> list[Record]:
    """The CSV rows of a sweep result (:data:`CSV_COLUMNS`): its records, with ``phi``."""
    return [dict(r, phi=r.get("phi", r.get("params", {}).get("phi")))
            for r in result["records"]]
