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
import collections
import functools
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
    #: the points the progress bar counts for this unit (0: one per item)
    size: int = 0

    def __len__(self) -> int:
        """The points this unit counts on the progress bar."""
        return self.size or len(self.items)


def unit(fmu: str | bytes, target: str, items: Sequence[Any], live: bool = False,
         size: int = 0, **kwargs: Any) -> Unit:
    """A :class:`Unit` for ``fmu`` (a path is made absolute: workers may run elsewhere);
    ``size``: the points it counts on the progress bar, if not one per item."""
    where = fmu if isinstance(fmu, bytes) else os.path.abspath(fmu)
    return Unit(target, where, list(items), kwargs, live, size)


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
#: called with (unit index, its result) as each unit finishes, in the thread that executes; it
#: may return more units to run (they get the next indices)
Done = Callable[[int, list[Any]], "Sequence[Unit] | None"]


def execute(units: Sequence[Unit], workers: int | None = None, scheduler: Any = None,
            progress: bool = True, desc: str = "sweep", done: Done | None = None
            ) -> list[list[Any]]:
    """Run ``units`` here (one worker or one unit), on ``workers`` local processes, or on Dask
    (``scheduler``: an address "tcp://host:port" or a ``distributed.Client``); results in unit
    order, each the list its function returned.

    Units are sent out in their order (locally: only as many as keep every worker busy, so the
    order holds). ``done(i, result)`` is called here as each unit finishes (in the order they
    finish), so that the caller can use a result while the other units run; the units it
    returns are run too, before the units not yet sent out (work that depends on a result),
    their results appended in the order added."""
    from tqdm import tqdm

    bar = tqdm(total=sum(len(u) for u in units), desc=desc, unit="pt", disable=not progress,
               smoothing=0.1)
    work = _Work(list(units), bar, done)
    try:
        if scheduler is not None:
            _execute_dask(work, scheduler)
        elif n_workers(workers) <= 1 or (len(units) == 1 and done is None):
            while work.waiting:
                i = work.take()
                work.finished(i, run_unit(work.units[i], progress=work.progress(i)))
        else:
            _execute_pool(work, n_workers(workers))
        return work.results
    finally:
        bar.close()


class _Work:
    """The units of one :func:`execute` call, their results and the progress bar; units the
    ``done`` callback returns are appended."""

    def __init__(self, units: list[Unit], bar: Any, done: Done | None) -> None:
        self.units = units
        self.results: list[list[Any]] = [[] for _ in units]
        self.reported = [0] * len(units)
        self.waiting = collections.deque(range(len(units)))     # not yet sent out, in order
        self.bar, self.done = bar, done

    def take(self) -> int:
        """The index of the next unit to send out."""
        return self.waiting.popleft()

    def report(self, i: int, k: int) -> None:
        """Unit i has finished k more points (capped at its size)."""
        k = min(k, len(self.units[i]) - self.reported[i])
        if k > 0:
            self.reported[i] += k
            self.bar.update(k)

    def progress(self, i: int) -> Progress:
        return functools.partial(self.report, i)

    def finished(self, i: int, result: list[Any]) -> None:
        self.results[i] = result
        self.report(i, len(self.units[i]))
        added = self.done(i, result) if self.done is not None else None
        if added:
            first = len(self.units)
            self.units += added
            self.results += [[] for _ in added]
            self.reported += [0] * len(added)
            self.waiting.extendleft(reversed(range(first, len(self.units))))
            self.bar.total += sum(len(u) for u in added)
            self.bar.refresh()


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


def _execute_pool(work: _Work, workers: int) -> None:
    pool = local_pool(workers)
    queue: Any = None
    futures: dict[Future[list[Any]], int] = {}

    def submit_new() -> None:
        """Keep one unit more than workers in flight (a worker never waits for this thread)."""
        nonlocal queue
        while work.waiting and len(pending) <= workers:
            i = work.take()
            u = work.units[i]
            if u.live and queue is None:
                queue = _progress_queue()
            callback = _QueueProgress(queue, i) if u.live else None
            future = pool.submit(run_unit, u, None, callback)
            futures[future] = i
            pending.add(future)

    pending: set[Future[list[Any]]] = set()
    submit_new()
    try:
        while pending:
            done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            while queue is not None and not queue.empty():
                work.report(*queue.get())
            for f in done:
                work.finished(futures[f], f.result())
            submit_new()
    except BaseException:
        for f in pending:
            f.cancel()
        raise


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


def _execute_dask(work: _Work, scheduler: Any) -> None:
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
        index: dict[Any, int] = {}

        priority = [0]

        def submit_new() -> list[Any]:
            """Every waiting unit; later additions first (Dask's priorities)."""
            new = []
            priority[0] += 1
            while work.waiting:
                i = work.take()
                u = work.units[i]
                fmu: Any = u.fmu
                if isinstance(fmu, str):
                    if fmu not in shipped:
                        with open(fmu, "rb") as f:
                            shipped[fmu] = client.scatter(f.read(), broadcast=True)
                    fmu = shipped[fmu]
                future = client.submit(run_unit, replace(u, live=False), fmu, pure=False,
                                       priority=priority[0])
                index[future.key] = i
                new.append(future)
            return new

        running = as_completed(submit_new())
        for f in running:
            work.finished(index[f.key], f.result())
            for future in submit_new():
                running.add(future)
    finally:
        if own:
            client.close()
