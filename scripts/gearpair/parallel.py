"""Work units and where they run: this process, local worker processes or a Dask cluster.

Every study cuts its work into :class:`Unit` s — "call ``module:function(fmu, items,
**kwargs)`` in a worker and return its list of results, one per item" — and hands them to
:func:`execute`, which runs them here (one worker), on a kept pool of spawned local processes,
or on a Dask scheduler, with one tqdm bar counted in items. The FMU travels as a path to local
processes and as its bytes to Dask workers (scattered once), so that they need no shared file
system; :func:`get_driver` gives each thread of each process one driver per FMU, extracted once
(and :func:`get_ensemble` one ensemble driver, for the ensemble FMU).
"""

from __future__ import annotations

import atexit
import hashlib
import importlib
import math
import multiprocessing as mp
import os
import shutil
import tempfile
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field, replace
from typing import Any, TypeVar

from .driver import Driver, open_driver
from .ensemble import EnsembleDriver, is_ensemble, open_ensemble

T = TypeVar("T")
#: a callback that counts finished items (tqdm's ``update``)
Progress = Callable[[int], Any]
#: an FMU as a path, or as its bytes (what Dask workers receive)
FMU = str | bytes


@dataclass(frozen=True)
class Unit:
    """One piece of work: ``target`` ("module:function") called as
    ``function(fmu, items, **kwargs)`` in a worker, returning one result per item.

    ``live`` units (long sequential ones such as continuation branches) are also given a
    ``progress`` callback that counts each finished item, so that the bar moves within them
    (locally; on Dask the bar moves per finished unit)."""

    target: str
    fmu: FMU
    items: list[Any]
    kwargs: dict[str, Any] = field(default_factory=dict)
    live: bool = False

    def __len__(self) -> int:
        return len(self.items)


def unit(fmu: str | bytes, target: str, items: Sequence[Any], live: bool = False,
         **kwargs: Any) -> Unit:
    """A :class:`Unit` for ``fmu`` (a path is made absolute: workers may run elsewhere)."""
    where = fmu if isinstance(fmu, bytes) else os.path.abspath(fmu)
    return Unit(target, where, list(items), kwargs, live)


def run_unit(work: Unit, fmu: FMU | None = None, progress: Progress | None = None) -> list[Any]:
    """Run one unit (in a worker); ``fmu`` replaces the unit's own (the shipped bytes)."""
    module, _, name = work.target.partition(":")
    function = getattr(importlib.import_module(module), name)
    kwargs = dict(work.kwargs)
    if work.live and progress is not None:
        kwargs["progress"] = progress
    result: list[Any] = function(work.fmu if fmu is None else fmu, work.items, **kwargs)
    return result


def chunks(items: Sequence[T], n_chunks: int) -> list[list[T]]:
    """``items`` in at most ``n_chunks`` consecutive chunks of equal size (the last shorter)."""
    n_chunks = max(1, min(n_chunks, len(items)))
    size = math.ceil(len(items) / n_chunks)
    return [list(items[i:i + size]) for i in range(0, len(items), size)]


def n_workers(workers: int | None) -> int:
    """The local worker processes used for ``workers`` (None: every core)."""
    return workers or os.cpu_count() or 1


# ------------------------------------------------------------------------------------------
# one driver per thread and FMU; FMU bytes extracted once per process
_local = threading.local()
_construct_lock = threading.Lock()   # fmpy changes the working directory while loading
_extracted: dict[str, tuple[str, str]] = {}     # FMU digest -> (fmu file, unzip directory)


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def _cleanup_extracted() -> None:
    for path, unzipdir in _extracted.values():
        shutil.rmtree(unzipdir, ignore_errors=True)
        if path.startswith(tempfile.gettempdir()) and os.path.basename(
                os.path.dirname(path)).startswith("gearpair-shipped-"):
            shutil.rmtree(os.path.dirname(path), ignore_errors=True)
    _extracted.clear()


def fmu_location(fmu: FMU) -> tuple[str, str | None]:
    """(FMU file, unzip directory or None) for ``fmu`` given as a path or as the FMU's bytes.

    Bytes (what Dask workers receive) are written and extracted once per process into a
    temporary directory named by their digest, removed when the process exits; every driver of
    the process (one per thread) shares that directory."""
    if not isinstance(fmu, bytes):
        return os.path.abspath(fmu), None
    digest = _digest(fmu)
    with _construct_lock:
        got = _extracted.get(digest)
        if got is None:
            from fmpy import extract

            if not _extracted:
                atexit.register(_cleanup_extracted)
            base = tempfile.mkdtemp(prefix=f"gearpair-shipped-{digest}-")
            path = os.path.join(base, "GearPair.fmu")
            with open(path, "wb") as f:
                f.write(fmu)
            unzipdir = str(extract(path, unzipdir=os.path.join(base, "unzipped")))
            got = _extracted[digest] = (path, unzipdir)
    return got


def get_driver(fmu: FMU) -> Driver:
    """The calling thread's single-point driver for ``fmu`` (a path or the FMU's bytes), made
    once (for the ensemble FMU: one lane of it)."""
    path, unzipdir = fmu_location(fmu)
    cache: dict[str, Driver] | None = getattr(_local, "drivers", None)
    if cache is None:
        cache = _local.drivers = {}
    gp = cache.get(path)
    if gp is None:
        with _construct_lock:
            gp = open_driver(path, instance_name=f"gearpair-{os.getpid()}-{threading.get_ident()}",
                             unzipdir=unzipdir)
        cache[path] = gp
    return gp


_ENSEMBLE_FILES: dict[str, bool] = {}


def has_ensemble(fmu: FMU) -> bool:
    """Is ``fmu`` (a path or the FMU's bytes) the ensemble FMU? (Read once per file.)"""
    path, _ = fmu_location(fmu)
    got = _ENSEMBLE_FILES.get(path)
    if got is None:
        with _construct_lock:
            got = _ENSEMBLE_FILES[path] = is_ensemble(path)
    return got


def get_ensemble(fmu: FMU) -> EnsembleDriver:
    """The calling thread's :class:`~gearpair.ensemble.EnsembleDriver` for the ensemble FMU
    ``fmu`` (a path or its bytes), made once."""
    path, unzipdir = fmu_location(fmu)
    cache: dict[str, EnsembleDriver] | None = getattr(_local, "ensembles", None)
    if cache is None:
        cache = _local.ensembles = {}
    ens = cache.get(path)
    if ens is None:
        with _construct_lock:
            ens = open_ensemble(path, instance_name=f"gearpair-ensemble-{os.getpid()}-"
                                                    f"{threading.get_ident()}", unzipdir=unzipdir)
        cache[path] = ens
    return ens


# ------------------------------------------------------------------------------------------
# execution
def execute(units: Sequence[Unit], workers: int | None = None, scheduler: Any = None,
            progress: bool = True, desc: str = "sweep") -> list[list[Any]]:
    """Run ``units`` here (one worker or one unit), on ``workers`` local processes, or on Dask
    (``scheduler``: an address "tcp://host:port" or a ``distributed.Client``); results in unit
    order, each the list its function returned."""
    from tqdm import tqdm

    bar = tqdm(total=sum(len(u) for u in units), desc=desc, unit="pt", disable=not progress,
               smoothing=0.1)
    try:
        if scheduler is not None:
            return _execute_dask(units, scheduler, bar.update)
        if n_workers(workers) <= 1 or len(units) == 1:
            results = []
            for u in units:
                results.append(run_unit(u, progress=bar.update))
                if not u.live:
                    bar.update(len(u))
            return results
        return _execute_pool(units, n_workers(workers), bar.update)
    finally:
        bar.close()


_POOLS: dict[int, ProcessPoolExecutor] = {}


def local_pool(workers: int) -> ProcessPoolExecutor:
    """One spawn process pool per worker count, kept for the life of the process: starting a
    pool costs ~0.6 s, which per sweep cut the 2-worker efficiency to 77 % (docs/PERFORMANCE.md)."""
    pool = _POOLS.get(workers)
    if pool is None:
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"))
        atexit.register(pool.shutdown)
        _POOLS[workers] = pool
    return pool


def shutdown_pools() -> None:
    """Stop the kept process pools (a later sweep starts new ones); their workers are reaped, so
    their CPU time shows in ``os.times()`` of this process (benchmarks count it as their own)."""
    while _POOLS:
        _POOLS.popitem()[1].shutdown(wait=True)


class _QueueProgress:
    """Picklable progress callback of a worker process: puts (unit index, count) on a queue."""

    def __init__(self, queue: Any, index: int) -> None:
        self.queue, self.index = queue, index

    def __call__(self, k: int = 1) -> None:
        self.queue.put((self.index, k))


_MANAGER: Any = None


def _progress_queue() -> Any:
    global _MANAGER
    if _MANAGER is None:
        _MANAGER = mp.get_context("spawn").Manager()
    return _MANAGER.Queue()


def _execute_pool(units: Sequence[Unit], workers: int, update: Progress) -> list[list[Any]]:
    pool = local_pool(workers)
    queue = _progress_queue() if any(u.live for u in units) else None
    futures: dict[Future[list[Any]], int] = {}
    for i, u in enumerate(units):
        callback = _QueueProgress(queue, i) if u.live else None
        futures[pool.submit(run_unit, u, None, callback)] = i
    reported = [0] * len(units)
    results: list[list[Any]] = [[] for _ in units]

    def report(i: int, k: int) -> None:
        k = min(k, len(units[i]) - reported[i])
        if k > 0:
            reported[i] += k
            update(k)

    pending = set(futures)
    try:
        while pending:
            done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            while queue is not None and not queue.empty():
                report(*queue.get())
            for f in done:
                i = futures[f]
                results[i] = f.result()
                report(i, len(units[i]))
    except BaseException:
        for f in pending:
            f.cancel()
        raise
    return results


# ------------------------------------------------------------------------------------------
# Dask
class WorkerSetupError(RuntimeError):
    """Dask workers that cannot run the package's tasks (gearpair missing or another version)."""


def worker_info() -> dict[str, Any]:
    """What a (Dask) worker process has: gearpair version, where it was imported from, the
    process id, and the FMUs it extracted (digest -> unzip directory). Run on the workers with
    ``client.run(gearpair.parallel.worker_info)``; unpickling this function imports gearpair
    there, so a worker without the package answers with ModuleNotFoundError."""
    from . import __version__

    return {"version": __version__, "module": os.path.dirname(os.path.abspath(__file__)),
            "pid": os.getpid(), "fmus": {d: u for d, (_, u) in _extracted.items()}}


def check_workers(client: Any, timeout: float = 60.0) -> dict[str, Any]:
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
                               "pip install ./scripts (see docs/COMMANDS.md, Dask)") from None
    if sched["version"] != __version__:
        raise WorkerSetupError(f"the Dask scheduler has gearpair {sched['version']} (this client "
                               f"has {__version__}); install the same package everywhere")
    try:
        client.wait_for_workers(1, timeout=timeout)
    except Exception as e:
        raise WorkerSetupError(f"no Dask worker joined the scheduler within {timeout:g} s "
                               f"({type(e).__name__})") from None
    got: dict[str, Any] = client.run(worker_info, on_error="return")
    bad = []
    for addr, v in sorted(got.items()):
        if isinstance(v, BaseException):
            bad.append(f"{addr}: {type(v).__name__}: {v}")
        elif v["version"] != __version__:
            bad.append(f"{addr}: gearpair {v['version']} (this client has {__version__})")
    if bad:
        raise WorkerSetupError("Dask workers cannot run gearpair tasks (" + "; ".join(bad) +
                               "); install the same package on every worker: "
                               "pip install ./scripts (see docs/COMMANDS.md, Dask)")
    return got


def _execute_dask(units: Sequence[Unit], scheduler: Any, update: Progress) -> list[list[Any]]:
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
        # each FMU's bytes go once to every worker (see fmu_location); Dask resolves the
        # scattered future passed as run_unit's ``fmu`` argument
        shipped: dict[str, Any] = {}
        futures = []
        for u in units:
            fmu: Any = u.fmu
            if isinstance(fmu, str):
                if fmu not in shipped:
                    with open(fmu, "rb") as f:
                        shipped[fmu] = client.scatter(f.read(), broadcast=True)
                fmu = shipped[fmu]
            futures.append(client.submit(run_unit, replace(u, live=False), fmu, pure=False))
        index = {f.key: i for i, f in enumerate(futures)}
        results: list[list[Any]] = [[] for _ in units]
        for f in as_completed(futures):
            i = index[f.key]
            results[i] = f.result()
            update(len(units[i]))
        return results
    finally:
        if own:
            client.close()
