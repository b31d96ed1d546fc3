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


def synthetic_point(m: int, periods: int, scale: float, wobble: float, cls: str,
                    **extra):
    """A four-panel record of a signal of period 2T (``wobble`` adds an incommensurate tone)."""
    t = np.arange(1, periods * m + 1) * 2 * math.pi / m
    x = scale * (0.5 * np.sin(t) + 0.2 * np.sin(t / 2) + wobble * np.sin(math.sqrt(2) * t))
    v = np.gradient(x, t)
    f, a = spectrum(x, t[1] - t[0])
    return dict({"dense": {"t": t, "x": x, "v": v, "samples_per_period": m},
                 "spectrum": {"f_over_omega": f, "amplitude": a},
                 "poincare": np.c_[x[m - 1::m], v[m - 1::m]].tolist(), "class": cls,
                 "clusters": 2, "lyapunov": -0.01, "lyapunov_stderr": 0.0}, **extra)


def test_four_panels_png(tmp_path):
    point = synthetic_point(50, 100, 1.0, 0.0, "P2")
    peaks = spectral_peaks(point["spectrum"]["f_over_omega"], point["spectrum"]["amplitude"])
    assert min(abs(p - 0.5) for p in peaks) < 0.02 and min(abs(p - 1.0) for p in peaks) < 0.02
    out = figures.four_panels(point, tmp_path / "p.png", title="synthetic P2")
    assert open(out, "rb").read(8) == PNG


def test_a_reused_four_panel_figure_draws_what_a_new_one_draws(tmp_path):
    """Each thread draws its four-panel figures into one reused figure (figures.FourPanels):
    nothing of a point drawn before may show in the next one. Points of other scales, lengths,
    classes, section sizes (s = 1 beyond 2,000 points, and none at all) and captions, drawn in
    turn into one figure, give the PNG that a new figure gives each of them."""
    empty = dict(synthetic_point(50, 100, 0.2, 0.0, "diverged"), poincare=[], clusters=0)
    points = [(synthetic_point(50, 100, 1.0, 0.0, "P2"), "", "small, no caption"),
              (synthetic_point(64, 2500, 30.0, 0.3, "quasi-periodic", curves=1),
               "a caption, long enough to be wrapped " * 6, "large, 2,500 section points"),
              (empty, "no section", "an empty section"),
              (synthetic_point(20, 40, 1e-3, 0.05, "chaos"), "short", "tiny and short")]
    reused = figures.FourPanels()
    for k, (point, note, title) in enumerate(points + points[::-1]):
        new = figures.FourPanels().draw(point, tmp_path / f"new{k}.png", title=title, note=note)
        again = reused.draw(point, tmp_path / f"reused{k}.png", title=title, note=note)
        assert new.read_bytes() == again.read_bytes(), (k, title)
        m, kept = point["dense"]["samples_per_period"], point["dense"]["t"]
        x, v = point["dense"]["x"], point["dense"]["v"]
        panels = [(kept[-30 * m:], x[-30 * m:]), (x[-100 * m:], v[-100 * m:])]
        if point["poincare"]:
            panels.append(np.asarray(point["poincare"]).T)
        for ax, (xs, ys) in zip(reused.ax.flat[[0, 1, 3]], panels):
            for (lo, hi), data in ((ax.get_xlim(), xs), (ax.get_ylim(), ys)):
                span = data.max() - data.min()   # the data fill the view but for its margins
                assert lo <= data.min() and data.max() <= hi and hi - lo <= 1.2 * span, title
    # every input shows: another point, title or caption is another figure (so the
    # comparisons above can fail)
    point, note, title = points[3]
    drawn = {reused.draw(point, tmp_path / "a.png", title=title, note=note).read_bytes(),
             reused.draw(point, tmp_path / "b.png", title="another", note=note).read_bytes(),
             reused.draw(point, tmp_path / "c.png", title=title, note="another").read_bytes(),
             reused.draw(points[0][0], tmp_path / "d.png", title=title, note=note).read_bytes()}
    assert len(drawn) == 4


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
