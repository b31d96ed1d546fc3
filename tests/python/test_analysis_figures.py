"""Figures and the report on synthetic data (no FMU needed)."""
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))

from gearpair import figures  # noqa: E402
from gearpair.classify import classify  # noqa: E402
from gearpair.point import spectral_peaks, spectrum  # noqa: E402
from gearpair.report import by_value, collapse, runs  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"


def synthetic_records():
    """A logistic-map 'bifurcation diagram' over r, in the package's record format."""
    recs = []
    for r in np.linspace(2.8, 4.0, 60):
        x, lam, pts = 0.3, 0.0, []
        for i in range(1500):
            if i >= 1000:
                lam += math.log(abs(r * (1 - 2 * x)) + 1e-300)
                pts.append([x, r * x * (1 - x)])
            x = r * x * (1 - x)
        c = classify(np.array(pts[-256:]), lam / 500)
        recs.append({"param": "r", "value": float(r), "class": c.cls, "lyapunov": lam / 500,
                     "poincare": pts[-256:], "clusters": c.clusters})
    return recs


def test_bifurcation_png(tmp_path):
    recs = synthetic_records()
    assert {"P1", "P2", "P4", "chaos"} <= {r["class"] for r in recs}
    out = figures.bifurcation(recs, tmp_path / "b.png", title="logistic map")
    assert open(out, "rb").read(8) == PNG
    out = figures.bifurcation_compare({"a": recs, "b": recs[::2]}, tmp_path / "c.png")
    assert open(out, "rb").read(8) == PNG


def test_four_panels_png(tmp_path):
    m, n = 50, 100
    t = np.arange(1, n * m + 1) * 2 * math.pi / m
    x = 0.5 * np.sin(t) + 0.2 * np.sin(t / 2)
    v = np.gradient(x, t)
    f, a = spectrum(x, t[1] - t[0])
    peaks = spectral_peaks(f, a)
    assert min(abs(p - 0.5) for p in peaks) < 0.02 and min(abs(p - 1.0) for p in peaks) < 0.02
    point = {"dense": {"t": t, "x": x, "v": v, "samples_per_period": m},
             "spectrum": {"f_over_omega": f, "amplitude": a},
             "poincare": np.c_[x[m - 1::m], v[m - 1::m]].tolist(), "class": "P2",
             "clusters": 2, "lyapunov": -0.01, "lyapunov_stderr": 0.0}
    out = figures.four_panels(point, tmp_path / "p.png", title="synthetic P2")
    assert open(out, "rb").read(8) == PNG


def test_spectrum_amplitude_is_calibrated():
    dt = 2 * math.pi / 50                 # 64 whole periods of omega = 1: lines fall on bins
    t = np.arange(50 * 64) * dt
    f, a = spectrum(0.7 * np.cos(t) + 0.2 * np.sin(2.5 * t), dt)
    assert abs(a.max() - 0.7) < 1e-3
    assert abs(f[np.argmax(a)] - 1.0) < 1e-9
    assert abs(a[np.argmin(abs(f - 2.5))] - 0.2) < 1e-3


def test_runs_merge_initial_conditions():
    recs = [{"value": 0.1, "class": "P1"}, {"value": 0.1, "class": "P3"},
            {"value": 0.2, "class": "P1"}, {"value": 0.3, "class": "P1"}]
    assert by_value(recs) == [(0.1, "P1/P3"), (0.2, "P1"), (0.3, "P1")]
    assert runs(recs) == [("P1/P3", 0.1, 0.1, 1), ("P1", 0.2, 0.3, 2)]
    assert collapse(list("aabaa"), 2) == [("a", 4)]
