"""Two-parameter maps: motion class and largest Lyapunov exponent over a grid of two parameters
(e.g. xi × omega, xi × Fh).

Every grid point starts from the same initial condition (default (0, 0)) after an ``fmi2Reset``,
drops up to ``transient`` periods and classifies the next ``keep`` Poincaré points with the
exponent over the same periods (``classify.classify``). As in a sweep, a transient ends early
once the orbit has settled onto a periodic orbit (``sweep.settled``: every n-return over the
last 128 periods within 1e-6 of the orbit's size, a negative exponent there), unless ``settle``
is false; chaotic and unsettled points run the whole transient. Each record says how many
transient periods it used. Any model parameter can be an axis, fixed ones
(omega, phi) included, because every point re-initialises the instance.

Work is cut into chunks of grid points and runs over local processes or a Dask cluster
(``scheduler="tcp://host:port"``). On Dask, the workers need the package installed
(``pip install ./scripts``) but not the FMU: its bytes travel with the tasks (scattered once to
every worker) and each worker extracts it once into a temporary directory.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from . import parallel
from .classify import classify, lyapunov_stderr
from .driver import InputError
from .lockstep import Program, Start, run_programs
from .output import Record, Result, envelope, study_meta
from .parallel import FMU, Progress
from .sweep import LYAP_BLOCKS, settled, validate

DEFAULT_N = 200
DEFAULT_TRANSIENT = 1000
DEFAULT_KEEP = 128
DEFAULT_RANGES = {"xi": (0.01, 0.2), "omega": (0.3, 2.0), "Fh": (0.05, 0.4), "Fm": (0.0, 0.3),
                  "eps": (0.0, 0.5), "b": (0.1, 1.0), "phi": (0.0, 6.283185307179586)}

CSV_COLUMNS = ("i", "j", "x_value", "y_value", "class", "period", "curves", "lyapunov",
               "lyapunov_stderr", "transient")


def map_program(i: int, j: int, x_value: float, y_value: float, transient: int, keep: int,
                settle: bool = True) -> Program:
    """Lane program of grid point (i, j): up to ``transient`` periods (fewer once settled,
    unless ``settle`` is false), then ``keep`` periods, classified with the exponent over
    them."""
    run, used = yield from settled(transient, keep, settle)
    lam = run.lyapunov(used, used + keep)
    se = lyapunov_stderr(run.block_exponents(used, LYAP_BLOCKS))
    c = classify(run.xv[used:], lam, se)
    return {"i": int(i), "j": int(j), "x_value": float(x_value), "y_value": float(y_value),
            "class": c.cls, "period": c.period, "curves": c.curves, "lyapunov": c.lyapunov,
            "lyapunov_stderr": c.lyapunov_stderr, "transient": int(used),
            "last_point": [float(u) for u in run.xv[-1]]}


def run_map_points(fmu: FMU, items: Sequence[tuple[int, int, float, float]],
                   params: Mapping[str, Any], xname: str, yname: str, x0: float = 0.0,
                   v0: float = 0.0, transient: int = DEFAULT_TRANSIENT, keep: int = DEFAULT_KEEP,
                   settle: bool = True, progress: Progress | None = None) -> list[Record]:
    """Work unit: items are (i, j, x value, y value); on the ensemble's lanes (the points of
    one grid, e.g. one omega, together) or one after the other on a single FMU."""
    starts = [Start(dict(params, **{xname: xv, yname: yv}), x0, v0) for _, _, xv, yv in items]

    def program(k: int, _params: dict[str, Any]) -> Program:
        i, j, xv, yv = items[k]
        return map_program(i, j, xv, yv, transient, keep, settle)

    records: list[Record] = run_programs(fmu, starts, program, progress)
    return records


def two_parameter_map(fmu: str, params: Mapping[str, Any], xname: str = "xi",
                      xvalues: Iterable[float] | None = None, yname: str = "omega",
                      yvalues: Iterable[float] | None = None, ic: Sequence[float] = (0.0, 0.0),
                      transient: int = DEFAULT_TRANSIENT, keep: int = DEFAULT_KEEP,
                      workers: int | None = None, scheduler: Any = None, progress: bool = True,
                      chunks_per_worker: int = 16, settle: bool = True) -> Result:
    """Class and exponent over xvalues × yvalues. Returns {"meta", "records"} (records in grid
    order, x fastest). ``settle``: end each transient early once the orbit has settled (see
    the module docstring)."""
    if xname == yname:
        raise InputError("the two axes must be different parameters")
    if xvalues is None:
        xvalues = np.linspace(*DEFAULT_RANGES[xname], DEFAULT_N)
    if yvalues is None:
        yvalues = np.linspace(*DEFAULT_RANGES[yname], DEFAULT_N)
    xs = [float(v) for v in xvalues]
    ys = [float(v) for v in yvalues]
    fmu = os.path.abspath(fmu)
    for yv in sorted({min(ys), max(ys)}):                 # every corner of the box
        validate(fmu, dict(params, **{yname: yv}), xname, xs, [ic])
    items = [(i, j, xs[i], ys[j]) for j in range(len(ys)) for i in range(len(xs))]
    t0 = time.time()
    n_chunks = parallel.n_workers(workers) * chunks_per_worker
    if scheduler is not None:
        n_chunks = max(n_chunks, 64)
    units = [parallel.unit(fmu, "gearpair.maps:run_map_points", ch, params=dict(params),
                           xname=xname, yname=yname, x0=float(ic[0]), v0=float(ic[1]),
                           transient=transient, keep=keep, settle=settle)
             for ch in parallel.chunks(items, n_chunks)]
    res = parallel.execute(units, workers, scheduler, progress, desc=f"map {xname} x {yname}")
    records = [r for part in res for r in part]
    records.sort(key=lambda r: (r["j"], r["i"]))
    meta = study_meta("map", fmu, params, x=xname, y=yname, x_values=xs, y_values=ys,
                      ic=[float(ic[0]), float(ic[1])], transient=transient, keep=keep,
                      settle=settle,
                      seconds=round(time.time() - t0, 2),
                      scheduler=str(scheduler) if scheduler is not None else None,
                      workers=workers or os.cpu_count())
    return envelope(meta, records)


def csv_rows(result: Result) -> list[Record]:
    """The CSV rows (:data:`CSV_COLUMNS`; the two axes' parameters are ``meta["x"]`` and
    ``meta["y"]``): one per grid point."""
    return list(result["records"])


def class_grid(result: Result) -> tuple[np.ndarray, np.ndarray]:
    """(ny, nx) arrays: class labels (object) and exponents."""
    m = result["meta"]
    ny, nx = len(m["y_values"]), len(m["x_values"])
    cls = np.empty((ny, nx), object)
    lam = np.full((ny, nx), np.nan)
    for r in result["records"]:
        cls[r["j"], r["i"]] = r["class"]
        lam[r["j"], r["i"]] = r["lyapunov"]
    return cls, lam


def shares(result: Result) -> dict[str, float]:
    """Share of the grid per class."""
    from collections import Counter

    c = Counter(r["class"] for r in result["records"])
    n = max(1, len(result["records"]))
    return {k: v / n for k, v in c.items()}
