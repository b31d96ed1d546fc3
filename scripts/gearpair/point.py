"""One parameter point in detail: Poincaré section, exponent, dense time history and spectrum."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .driver import DENSE_CHANNELS, Run
from .output import Record
from .parallel import FMU, get_driver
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
    kept = d.pop("run")
    run = Run(np.r_[tr.t, kept.t], np.r_[tr.xv, kept.xv], np.r_[tr.S, kept.S], tr.S0,
              tr.t_start)
    rec = analyse(run, transient, poincare)
    f, amp = spectrum(d["x"], d["t"][1] - d["t"][0], float(gp.params["omega"]))
    rec.update({"params": dict(gp.params), "initial_condition": [x0, v0],
                "transient": transient, "keep": poincare,
                "dense": {k: (v.tolist() if isinstance(v, np.ndarray) else v)
                          for k, v in d.items()},
                "spectrum": {"f_over_omega": f.tolist(), "amplitude": amp.tolist()},
                "T": gp.T})
    return rec


def analyse_points(fmu: FMU, items: Sequence[Mapping[str, Any]]) -> list[Record]:
    """:func:`analyse_point` for each item (a dict of its keyword arguments but ``fmu``): the
    body of a work unit (``parallel.unit(fmu, "gearpair.point:analyse_points", items)``)."""
    return [analyse_point(fmu, **item) for item in items]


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
