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

import hashlib
import math
import os
import tempfile
import threading
import time

import numpy as np

from .classify import MAX_PERIOD, MIN_RETURNS, attractor_size, classify, lyapunov_stderr
from .driver import Driver, Run, open_driver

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


# ------------------------------------------------------------------------------------------
# per process / thread FMU cache
_local = threading.local()
_construct_lock = threading.Lock()   # fmpy changes the working directory while loading
_extracted: dict = {}                # FMU digest -> (fmu file, unzip directory), per process


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def _cleanup_extracted() -> None:
    import shutil

    for path, unzipdir in _extracted.values():
        shutil.rmtree(unzipdir, ignore_errors=True)
        if path.startswith(tempfile.gettempdir()) and os.path.basename(path).startswith(
                "gearpair-shipped-"):
            try:
                os.remove(path)
            except OSError:
                pass
    _extracted.clear()


def _fmu_file(fmu) -> str:
    """A path for ``fmu`` given as a path or as the FMU's bytes (written once per process)."""
    return _fmu_location(fmu)[0]


def _fmu_location(fmu) -> tuple[str, str | None]:
    """(FMU file, unzip directory or None) for ``fmu`` given as a path or as the FMU's bytes.

    Bytes (what Dask workers receive) are written and extracted once per process into a
    temporary directory named by their digest, removed when the process exits; every driver of
    the process (one per thread) shares that directory."""
    if not isinstance(fmu, (bytes, bytearray)):
        return os.path.abspath(fmu), None
    digest = _digest(fmu)
    with _construct_lock:
        got = _extracted.get(digest)
        if got is None:
            from fmpy import extract

            if not _extracted:
                import atexit

                atexit.register(_cleanup_extracted)
            base = tempfile.mkdtemp(prefix=f"gearpair-shipped-{digest}-")
            path = os.path.join(base, "GearPair.fmu")
            with open(path, "wb") as f:
                f.write(fmu)
            unzipdir = extract(path, unzipdir=os.path.join(base, "unzipped"))
            got = _extracted[digest] = (path, unzipdir)
    return got


def get_driver(fmu) -> Driver:
    """The calling thread's driver for ``fmu`` (a path or the FMU's bytes), made once."""
    path, unzipdir = _fmu_location(fmu)
    cache = getattr(_local, "drivers", None)
    if cache is None:
        cache = _local.drivers = {}
    gp = cache.get(path)
    if gp is None:
        with _construct_lock:
            gp = open_driver(path, instance_name=f"gearpair-{os.getpid()}-{threading.get_ident()}",
                          unzipdir=unzipdir)
        cache[path] = gp
    return gp


def validate(fmu, params: dict, name: str | None = None, values=(), ics=((0.0, 0.0),)):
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
        if val is not None:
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


_RETURN_INDEX: dict = {}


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


def run_settled(gp, transient: int, keep: int, settle: bool = True) -> tuple:
    """Up to ``transient`` periods, stopped early once the orbit has settled (see SETTLE_*),
    then ``keep`` kept periods. Returns the whole record and the transient periods used."""
    parts = []
    done = 0
    while done < transient:
        step = min(SETTLE_CHECK, transient - done) if settle else transient - done
        parts.append(gp.periods(step))
        done += step
        if settle and done >= SETTLE_WINDOW and done < transient:
            run = Run.concat(parts)
            first = done - SETTLE_WINDOW
            if has_settled(run.xv[first:], run.lyapunov(first)):
                break
    parts.append(gp.periods(keep))
    return Run.concat(parts), done


def analyse(run, transient: int, keep: int) -> dict:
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


def with_floquet(gp, rec: dict) -> dict:
    """For a period-n record (the instance at the end of its kept periods): the exponent from
    the Floquet multipliers of the orbit (``Driver.floquet``) instead of the finite-window
    estimate, which is kept as ``lyapunov_window``. The window estimate of a periodic orbit
    scatters by its block standard error (about 1e-3 per unit time for 256 kept periods when
    the multipliers are complex), so two windows of the same orbit differ by that much; the
    multipliers do not depend on the window."""
    n = rec.get("period")
    if not n:
        return rec
    lam, log_moduli = gp.floquet(n)
    rec["lyapunov_window"] = rec["lyapunov"]
    rec["lyapunov"] = round(lam, 12)
    rec["floquet_log_moduli"] = [round(float(m), 12) for m in log_moduli]
    rec["lyapunov_method"] = "floquet"
    return rec


def truncate_points(rec: dict, n: int) -> dict:
    if len(rec["poincare"]) > n:
        rec["poincare"] = rec["poincare"][-n:]
        rec["poincare_stored"] = n
    return rec


def _base_record(params, name, value, mode, x0, v0, transient, keep, transient_max=None):
    params = {k: v for k, v in params.items() if k != "lyapunovStart"}
    return {"param": name, name: float(value), "value": float(value), "mode": mode,
            "initial_condition": [float(x0), float(v0)], "transient": int(transient),
            "transient_max": int(transient if transient_max is None else transient_max),
            "keep": int(keep),
            "params": {k: (float(v) if isinstance(v, float) else v) for k, v in params.items()}}


def run_point(fmu, params: dict, name: str, value: float, x0: float = 0.0, v0: float = 0.0,
              transient: int = DEFAULT_TRANSIENT, keep: int = DEFAULT_KEEP,
              mode: str = "fixed", settle: bool = True) -> dict:
    """One parameter point from (x0, v0): up to ``transient`` periods (fewer once settled,
    unless ``settle`` is false), then ``keep`` kept periods, analysed."""
    gp = get_driver(fmu)
    p = dict(params)
    p[name] = value
    gp.start(p, x0, v0)
    run, used = run_settled(gp, transient, keep, settle)
    rec = _base_record(gp.params, name, value, mode, x0, v0, used, keep, transient)
    rec.update(analyse(run, used, keep))
    return with_floquet(gp, rec)


def run_branch(fmu, params: dict, name: str, values, x0: float = 0.0, v0: float = 0.0,
               transient: int = DEFAULT_TRANSIENT, keep: int = DEFAULT_KEEP,
               transient_cont: int = DEFAULT_TRANSIENT_CONT, mode: str = "up",
               progress=None) -> list[dict]:
    """Continuation along ``values`` (in the given order), state carried over. Every transient
    runs in full: one stopped when settled would hand the next value another iterate of the
    orbit as its initial condition (a period-n orbit has n of them), and a point near a
    bifurcation can then end on another attractor (measured: 4 of 802 classes changed in the
    light-load up/down continuation, scripts/bench/settle_check.py --evidence)."""
    gp = get_driver(fmu)
    p = dict(params)
    p[name] = values[0]
    gp.start(p, x0, v0)
    out = []
    for i, value in enumerate(values):
        tr = transient if i == 0 else transient_cont
        if i:
            gp.set(name, value)
        state = gp.state()
        run, used = run_settled(gp, tr, keep, settle=False)
        rec = _base_record(gp.params, name, value, mode, state[0], state[1], used, keep, tr)
        rec["initial_condition_note"] = ("initial condition of the branch" if i == 0 else
                                         "state carried from the previous value")
        rec.update(analyse(run, used, keep))
        out.append(with_floquet(gp, rec))
        if progress is not None:
            progress(1)
    return out


# ------------------------------------------------------------------------------------------
# work units (picklable tuples) and their execution
def _run_unit(unit):
    kind = unit[0]
    if kind == "points":
        _, fmu, params, name, items, transient, keep, mode, settle = unit
        return [run_point(fmu, params, name, value, x0, v0, transient, keep, mode, settle)
                for value, x0, v0 in items]
    if kind == "tasks":
        _, fmu, _, _, tasks = unit
        out = []
        for t in tasks:
            p = dict(t["params"])
            name = t.get("name", "xi")
            out.append(run_point(fmu, p, name, p[name], t["x0"], t["v0"], t["transient"],
                                 t["keep"], t.get("mode", "fixed"), t.get("settle", True)))
        return out
    if kind == "branch":
        _, fmu, params, name, values, x0, v0, transient, keep, transient_cont, mode = unit
        return run_branch(fmu, params, name, values, x0, v0, transient, keep, transient_cont,
                          mode)
    if kind == "call":
        # ("call", fmu, "module:function", None, items, kwargs): function(fmu, items, **kwargs)
        _, fmu, target, _, items, kwargs = unit
        import importlib

        mod, func = target.split(":")
        return getattr(importlib.import_module(mod), func)(fmu, items, **kwargs)
    raise ValueError(kind)


def call_unit(fmu, target: str, items: list, **kwargs) -> tuple:
    """A work unit that runs ``target`` ("module:function") as function(fmu, items, **kwargs)
    in a worker and returns its list of results (one per item)."""
    return ("call", os.path.abspath(fmu) if not isinstance(fmu, (bytes, bytearray)) else fmu,
            target, None, list(items), kwargs)


def _unit_size(unit) -> int:
    return len(unit[4])


_POOLS: dict = {}


def _local_pool(workers: int):
    """One spawn process pool per worker count, kept for the life of the process: starting a
    pool costs ~0.6 s, which per sweep cut the 2-worker efficiency to 77 % (docs/PERFORMANCE.md)."""
    pool = _POOLS.get(workers)
    if pool is None:
        import atexit
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"))
        atexit.register(pool.shutdown)
        _POOLS[workers] = pool
    return pool


def shutdown_pools() -> None:
    """Stop the kept process pools (a later sweep starts new ones); their workers are reaped, so
    their CPU time shows in ``os.times()`` of this process (benchmarks count it as their own)."""
    while _POOLS:
        _POOLS.popitem()[1].shutdown(wait=True)


def _execute(units, workers=None, scheduler=None, progress=True, desc="sweep"):
    """Run work units locally (processes) or on Dask; return results in unit order.

    "call" units whose kwargs have ``_live=True`` (long sequential units such as continuation
    branches) report each finished item while running, through a callback in this process or a
    manager queue from the local worker processes, so that the bar moves within a unit; on Dask
    the bar moves per finished unit."""
    from tqdm import tqdm

    total = sum(_unit_size(u) for u in units)
    results = [None] * len(units)
    bar = tqdm(total=total, desc=desc, unit="pt", disable=not progress, smoothing=0.1)
    live = [u[0] == "call" and u[5].get("_live") for u in units]
    try:
        if scheduler is not None:
            units = [_strip_live(u) for u in units]
            results = _execute_dask(units, scheduler, bar)
        else:
            workers = workers or os.cpu_count() or 1
            if workers <= 1 or len(units) == 1:
                for i, u in enumerate(units):
                    if live[i]:
                        u = _with_progress(u, bar.update)
                        results[i] = _run_unit(u)
                    else:
                        results[i] = _run_unit(u)
                        bar.update(_unit_size(u))
            else:
                results = _execute_pool(units, workers, bar, live)
    finally:
        bar.close()
    return results


def _strip_live(u):
    if u[0] != "call" or "_live" not in u[5]:
        return u
    kw = {k: v for k, v in u[5].items() if k != "_live"}
    return u[:5] + (kw,)


def _with_progress(u, callback):
    kw = {k: v for k, v in u[5].items() if k != "_live"}
    kw["progress"] = callback
    return u[:5] + (kw,)


class _QueueProgress:
    """Picklable progress callback of a worker process: puts (unit index, count) on a queue."""

    def __init__(self, queue, index):
        self.queue, self.index = queue, index

    def __call__(self, k=1):
        self.queue.put((self.index, k))


_MANAGER = None


def _execute_pool(units, workers, bar, live):
    global _MANAGER
    from concurrent.futures import FIRST_COMPLETED, wait

    ex = _local_pool(workers)
    queue = None
    if any(live):
        if _MANAGER is None:
            import multiprocessing as mp

            _MANAGER = mp.get_context("spawn").Manager()
        queue = _MANAGER.Queue()
    futs = {}
    for i, u in enumerate(units):
        if live[i]:
            u = _with_progress(u, _QueueProgress(queue, i))
        futs[ex.submit(_run_unit, u)] = i
    reported = [0] * len(units)
    results = [None] * len(units)
    pending = set(futs)
    try:
        while pending:
            done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            while queue is not None and not queue.empty():
                i, k = queue.get()
                k = min(k, _unit_size(units[i]) - reported[i])
                reported[i] += k
                bar.update(k)
            for f in done:
                i = futs[f]
                results[i] = f.result()
                rest = _unit_size(units[i]) - reported[i]
                reported[i] += rest
                if rest > 0:
                    bar.update(rest)
    except BaseException:
        for f in pending:
            f.cancel()
        raise
    return results


def worker_info() -> dict:
    """What a (Dask) worker process has: gearpair version, where it was imported from, the
    process id, and the FMUs it extracted (digest -> unzip directory). Run on the workers with
    ``client.run(gearpair.sweep.worker_info)``; unpickling this function imports gearpair
    there, so a worker without the package answers with ModuleNotFoundError."""
    from . import __version__

    return {"version": __version__, "module": os.path.dirname(os.path.abspath(__file__)),
            "pid": os.getpid(), "fmus": {d: u for d, (_, u) in _extracted.items()}}


class WorkerSetupError(RuntimeError):
    """Dask workers that cannot run the package's tasks (gearpair missing or another version)."""


def check_workers(client, timeout: float = 60.0) -> dict:
    """Check that the scheduler and every worker import this gearpair version (waiting for at
    least one worker).

    The scheduler and the workers need the package installed (``pip install ./scripts`` or a
    wheel of it): Dask's scheduler unpickles the task graph, which names gearpair's functions.
    They do not need the FMU: it travels with the tasks."""
    from . import __version__

    try:
        sched = client.run_on_scheduler(worker_info)
    except Exception as e:
        raise WorkerSetupError(f"the Dask scheduler cannot run gearpair tasks ({type(e).__name__}:"
                               f" {e}); install the same package where the scheduler runs: "
                               "pip install ./scripts (see README, Analysis)") from None
    if sched["version"] != __version__:
        raise WorkerSetupError(f"the Dask scheduler has gearpair {sched['version']} (this client "
                               f"has {__version__}); install the same package everywhere")
    try:
        client.wait_for_workers(1, timeout=timeout)
    except Exception as e:
        raise WorkerSetupError(f"no Dask worker joined the scheduler within {timeout:g} s "
                               f"({type(e).__name__})") from None
    got = client.run(worker_info, on_error="return")
    bad = []
    for addr, v in sorted(got.items()):
        if isinstance(v, BaseException):
            bad.append(f"{addr}: {type(v).__name__}: {v}")
        elif v["version"] != __version__:
            bad.append(f"{addr}: gearpair {v['version']} (this client has {__version__})")
    if bad:
        raise WorkerSetupError("Dask workers cannot run gearpair tasks (" + "; ".join(bad) +
                               "); install the same package on every worker: "
                               "pip install ./scripts (see README, Analysis)")
    return got


def _execute_dask(units, scheduler, bar):
    from distributed import Client, as_completed

    own = not hasattr(scheduler, "submit")
    if own:
        try:
            client = Client(scheduler, timeout="30s")
        except (OSError, TimeoutError) as e:
            raise WorkerSetupError(f"cannot connect to the Dask scheduler {scheduler}: "
                                   f"{e}") from None
    else:
        client = scheduler
    try:
        check_workers(client)
        # ship each FMU once as bytes so that workers need no shared file system; every worker
        # extracts it once (see _fmu_location)
        shipped_fmus = {}
        shipped = []
        for u in units:
            fmu_path = u[1]
            if isinstance(fmu_path, str):
                if fmu_path not in shipped_fmus:
                    with open(fmu_path, "rb") as f:
                        shipped_fmus[fmu_path] = client.scatter(f.read(), broadcast=True)
                u = (u[0], shipped_fmus[fmu_path]) + tuple(u[2:])
            shipped.append(u)
        futs = [client.submit(_run_unit, u, pure=False) for u in shipped]
        index = {f.key: i for i, f in enumerate(futs)}
        results = [None] * len(units)
        for f in as_completed(futs):
            i = index[f.key]
            results[i] = f.result()
            bar.update(_unit_size(units[i]))
        return results
    finally:
        if own:
            client.close()


def _chunks(items, n_chunks):
    n_chunks = max(1, min(n_chunks, len(items)))
    size = math.ceil(len(items) / n_chunks)
    return [items[i:i + size] for i in range(0, len(items), size)]


def sweep(fmu, params: dict, name: str = "xi", values=None, mode: str = "fixed",
          ics=((0.0, 0.0),), transient: int = DEFAULT_TRANSIENT, keep: int = DEFAULT_KEEP,
          transient_cont: int = DEFAULT_TRANSIENT_CONT, workers: int | None = None,
          scheduler=None, progress: bool = True, chunks_per_worker: int = 8,
          store_points: int | None = None, settle: bool = True) -> dict:
    """Sweep parameter ``name`` over ``values``.

    store_points: keep only the last that many Poincaré points in each record (all by default;
    the classification always uses all ``keep`` points).

    settle: end each transient early once the orbit has settled onto a periodic orbit (see
    SETTLE_*); chaotic and unsettled points keep the full ``transient``. Modes "fixed" and "ics"
    only: continuation branches carry their state and run every transient in full
    (:func:`run_branch`).

    mode: "fixed" (first of ``ics``), "ics" (all of ``ics``), "up", "down" or "updown"
    (continuation from the first of ``ics``). Returns {"meta": ..., "records": [...]}."""
    if values is None:
        values = np.linspace(0.01, 0.2, 401)
    values = [float(v) for v in values]
    fmu = os.path.abspath(fmu)
    t_start = time.time()
    units = []
    if mode in ("fixed", "ics"):
        use = ics[:1] if mode == "fixed" else ics
        items = [(v, float(x0), float(v0)) for v in values for (x0, v0) in use]
        n_workers = 1 if scheduler is None and (workers or os.cpu_count() or 1) <= 1 else \
            (workers or os.cpu_count() or 1)
        for chunk in _chunks(items, n_workers * chunks_per_worker):
            units.append(("points", fmu, dict(params), name, chunk, transient, keep, mode,
                          settle))
    elif mode in ("up", "down", "updown"):
        x0, v0 = ics[0]
        srt = sorted(values)
        dirs = ["up", "down"] if mode == "updown" else [mode]
        for d in dirs:
            vals = srt if d == "up" else srt[::-1]
            units.append(("branch", fmu, dict(params), name, vals, float(x0), float(v0),
                          transient, keep, transient_cont, d))
    else:
        raise ValueError(f"unknown mode {mode!r}")
    results = _execute(units, workers, scheduler, progress, desc=f"{mode} {name}")
    records = [r for res in results for r in res]
    if store_points is not None:
        for r in records:
            truncate_points(r, store_points)
    meta = {"param": name, "mode": mode, "params": params, "ics": [list(map(float, ic))
                                                                    for ic in ics],
            "transient": transient, "keep": keep,
            "settle": settle and mode in ("fixed", "ics"),
            "transient_cont": transient_cont if mode in ("up", "down", "updown") else None,
            "n_values": len(values), "seconds": round(time.time() - t_start, 2),
            "fmu": fmu, "scheduler": str(scheduler) if scheduler is not None else None,
            "workers": workers or os.cpu_count()}
    return {"meta": meta, "records": records}
