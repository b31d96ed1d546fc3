"""One parameter point in detail: Poincaré section, exponent, dense time history and spectrum."""

from __future__ import annotations

import inspect
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .driver import DENSE_CHANNELS, Run, dense_samples
from .ensemble import GRID
from .lockstep import lane_groups
from .output import Record
from .parallel import FMU, get_driver, get_ensemble, has_ensemble
from .sweep import DEFAULT_TRANSIENT, analyse


def spectrum(x: np.ndarray, dt: float, omega: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum of x (mean removed, Hann window, amplitude-corrected).

    Returns (frequency / omega, amplitude)."""
    x = np.asarray(x, float) - np.mean(x)
    w = np.hanning(len(x))
    X = np.fft.rfft(x * w)
    amp = 2.0 * np.abs(X) / w.sum()
    f = np.fft.rfftfreq(len(x), dt) * 2 * np.pi / omega
    return f, amp


def analyse_point(fmu: FMU, params: Mapping[str, Any], x0: float = 0.0, v0: float = 0.0,
                  transient: int = DEFAULT_TRANSIENT, poincare: int = 1024,
                  samples_per_period: int = 64,
                  channels: Sequence[str] = DENSE_CHANNELS) -> Record:
    """Run ``transient`` periods, then ``poincare`` periods sampled densely; the Poincaré section,
    the exponent, the time history and the spectrum all come from these same kept periods.
    ``channels``: the outputs sampled (``Driver.dense``; x for the spectrum)."""
    gp = get_driver(fmu)
    gp.start(params, x0, v0)
    tr = gp.periods(transient)
    d = gp.dense(poincare, samples_per_period, tuple(channels))
    return _point_record(gp.params, x0, v0, transient, poincare, tr, d, gp.T)


def _point_record(params: Mapping[str, Any], x0: float, v0: float, transient: int,
                  poincare: int, tr: Run, d: dict[str, Any], T: float) -> Record:
    """The record of :func:`analyse_point` from its transient's Poincaré record ``tr`` and the
    dense run ``d`` (``Driver.dense``) of its kept periods."""
    kept = d.pop("run")
    run = Run(np.r_[tr.t, kept.t], np.r_[tr.xv, kept.xv], np.r_[tr.S, kept.S], tr.S0,
              tr.t_start)
    rec = analyse(run, transient, poincare)
    f, amp = spectrum(d["x"], d["t"][1] - d["t"][0], float(params["omega"]))
    rec.update({"params": dict(params), "initial_condition": [x0, v0],
                "transient": transient, "keep": poincare,
                "dense": {k: (v.tolist() if isinstance(v, np.ndarray) else v)
                          for k, v in d.items()},
                "spectrum": {"f_over_omega": f.tolist(), "amplitude": amp.tolist()},
                "T": T})
    return rec


def analyse_points(fmu: FMU, items: Sequence[Mapping[str, Any]]) -> list[Record]:
    """:func:`analyse_point` for each item (a dict of its keyword arguments but ``fmu``): the
    body of a work unit (``parallel.unit(fmu, "gearpair.point:analyse_points", items)``). On
    the ensemble FMU, items that sample only x and v and run alike (the same grid, transient,
    kept periods, samples and channels) are the lanes of one start whose FMU records every
    sample (samplesPerPeriod): a few calls for all of them instead of two per sample and point.
    The records are :func:`analyse_point`'s but for the Lyapunov sums of the kept periods,
    taken from the FMU's records (as the transient's) instead of the running exponent times
    the time: the same to about 1e-12."""
    if not has_ensemble(fmu):
        return [analyse_point(fmu, **item) for item in items]
    ens = get_ensemble(fmu)
    out: list[Record | None] = [None] * len(items)
    calls = [dict(_DEFAULTS, **item) for item in items]
    alike: dict[tuple[Any, ...], list[int]] = {}
    for i, call in enumerate(calls):
        call["channels"] = tuple(call["channels"])
        if set(call["channels"]) - {"x", "v"}:
            # the ensemble records x and v only: the others on its single-point driver
            out[i] = analyse_point(fmu, **items[i])
            continue
        grid = ens.grid_of(call["params"])
        call["samples"] = dense_samples(int(grid[GRID.index("stepsPerPeriod")]),
                                        call["samples_per_period"])
        key = (grid, call["transient"], call["poincare"], call["samples"], call["channels"])
        alike.setdefault(key, []).append(i)
    for ids in alike.values():
        for lanes in lane_groups(ens, [calls[i]["params"] for i in ids]):
            group = [calls[ids[k]] for k in lanes]
            ens.start([c["params"] for c in group], [c["x0"] for c in group],
                      [c["v0"] for c in group], samples_per_period=group[0]["samples"])
            first = group[0]
            transients = ens.periods(first["transient"])
            dense = ens.dense(first["poincare"], first["samples_per_period"],
                              first["channels"])
            for lane, (c, tr, d) in enumerate(zip(group, transients, dense)):
                assert tr is not None and d is not None, "every lane is active"
                out[ids[lanes[lane]]] = _point_record(
                    ens.params[lane], c["x0"], c["v0"], c["transient"],
                    c["poincare"], tr, d, ens.T)
    done = [r for r in out if r is not None]
    assert len(done) == len(items), "every item has its record"
    return done


#: the keyword arguments of :func:`analyse_point` that an item may leave out, with their defaults
_DEFAULTS: dict[str, Any] = {name: p.default for name, p in
                             inspect.signature(analyse_point).parameters.items()
                             if p.default is not inspect.Parameter.empty}


def spectral_peaks(f: Sequence[float] | np.ndarray, amp: Sequence[float] | np.ndarray,
                   rel: float = 0.05, fmax: float = 3.0) -> list[float]:
    """Frequencies (in units of omega) of local maxima above rel * max amplitude, f <= fmax."""
    f = np.asarray(f)
    a = np.asarray(amp)
    m = (f > 0) & (f <= fmax)
    f, a = f[m], a[m]
    if a.size < 3:
        return []
    thr = rel * a.max()
    i = np.nonzero((a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:]) & (a[1:-1] > thr))[0] + 1
    return [round(float(x), 4) for x in f[i]]
