"""Figures like the paper's: bifurcation diagram over the Lyapunov curve (Figs. 3, 8) and the four
panels time history / phase portrait / spectrum / Poincaré section (Figs. 4-7, 9-12). PNG."""

from __future__ import annotations

import os
import threading
from collections.abc import Mapping, Sequence
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

from .classify import class_order
from .output import Record, Result

if TYPE_CHECKING:
    from matplotlib.artist import Artist

#: where a figure is written
FilePath = str | os.PathLike[str]


def _mpl() -> ModuleType:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


_FIXED_COLOURS = {"P1": "#1f77b4", "P2": "#2ca02c", "P3": "#ff7f0e", "P4": "#9467bd",
                  "P5": "#8c564b", "P6": "#e377c2", "P8": "#bcbd22",
                  "quasi-periodic": "#17becf", "chaos": "#d62728", "unresolved": "#000000",
                  "diverged": "#7f7f7f"}


def class_colour(cls: str) -> str:
    if cls in _FIXED_COLOURS:
        return _FIXED_COLOURS[cls]
    return "#7f7f7f"   # other periods


def bifurcation(records: Sequence[Record], path: FilePath, title: str = "", coord: int = 0,
                param: str | None = None, lyap: bool = True, dpi: int = 130, note: str = "",
                xlim: Sequence[float] | None = None) -> FilePath:
    """Poincaré coordinate (0: x, 1: v) of every kept point against the swept parameter, coloured
    by the record's class; the largest Lyapunov exponent below it. ``xlim`` = (lo, hi) draws only
    the records in that range (a zoom); ``note`` is a caption line."""
    plt = _mpl()
    if xlim is not None:
        records = [r for r in records if xlim[0] - 1e-12 <= r["value"] <= xlim[1] + 1e-12]
    if not records:
        raise ValueError("no records")
    param = param or records[0]["param"]
    fig, axes = plt.subplots(2 if lyap else 1, 1, sharex=True, figsize=(8, 6.4 if lyap else 4),
                             gridspec_kw={"height_ratios": [3, 2]} if lyap else None)
    ax = axes[0] if lyap else axes
    by_class: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for r in records:
        pts = np.asarray(r["poincare"], float).reshape(-1, 2)
        by_class.setdefault(r["class"], []).append((np.full(len(pts), r["value"]), pts[:, coord]))
    for cls in sorted(by_class, key=class_order):
        xs = np.concatenate([a for a, _ in by_class[cls]])
        ys = np.concatenate([b for _, b in by_class[cls]])
        periodic = cls.startswith("P") and cls[1:].isdigit()
        ax.scatter(xs, ys, s=2.5 if periodic else 0.6, color=class_colour(cls), marker=".",
                   linewidths=0, label=f"{cls} ({len(by_class[cls])})", rasterized=True)
    ax.set_ylabel("x (t = kT)" if coord == 0 else "v (t = kT)")
    leg = ax.legend(fontsize=7, loc="best", ncol=2, framealpha=0.8)
    for h in getattr(leg, "legend_handles", []):
        h.set_sizes([20])
    ax.set_title(title, fontsize=10)
    if lyap:
        ax2 = axes[1]
        vals = np.array([r["value"] for r in records])
        lam = np.array([r["lyapunov"] for r in records])
        order = np.argsort(vals, kind="stable")
        if len(np.unique(vals)) == len(vals):        # one record per value: draw the curve
            ax2.plot(vals[order], lam[order], "-", lw=0.7, c="0.3")
        ax2.scatter(vals, lam, s=3, c=[class_colour(r["class"]) for r in records], zorder=3,
                    linewidths=0)
        ax2.axhline(0.0, c="k", lw=0.6, ls="--")
        ax2.set_ylabel("largest Lyapunov exponent")
        ax2.set_xlabel(param)
    else:
        ax.set_xlabel(param)
    if xlim is not None:
        ax.set_xlim(*xlim)
    caption(fig, note)
    fixed_layout(fig, note, left=0.1, top=0.95)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def bifurcation_compare(sweeps: Mapping[str, Sequence[Record]], path: FilePath, title: str = "",
                        coord: int = 0, dpi: int = 130, note: str = "") -> FilePath:
    """Several sweeps (label -> records) on top of each other, one colour per sweep, to compare
    continuation up / down, initial conditions or phases."""
    plt = _mpl()
    sweeps = {k: v for k, v in sweeps.items() if v}
    labels = list(sweeps)
    if not labels:
        raise ValueError("no records")
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6.4),
                             gridspec_kw={"height_ratios": [3, 2]})
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j, lab in enumerate(labels):
        recs = sweeps[lab]
        c = colours[j % len(colours)]
        xs = np.concatenate([np.full(len(r["poincare"]), r["value"]) for r in recs])
        ys = np.concatenate([np.asarray(r["poincare"], float).reshape(-1, 2)[:, coord]
                             for r in recs])
        axes[0].scatter(xs, ys, s=0.5, color=c, marker=".", linewidths=0, alpha=0.6,
                        label=lab, rasterized=True)
        vals = np.array([r["value"] for r in recs])
        lam = np.array([r["lyapunov"] for r in recs])
        o = np.argsort(vals, kind="stable")
        axes[1].plot(vals[o], lam[o], ".", ms=2, color=c, label=lab)
    leg = axes[0].legend(fontsize=7)
    for h in getattr(leg, "legend_handles", []):
        h.set_sizes([20])
        h.set_alpha(1)
    axes[0].set_ylabel("x (t = kT)" if coord == 0 else "v (t = kT)")
    axes[0].set_title(title, fontsize=10)
    axes[1].axhline(0.0, c="k", lw=0.6, ls="--")
    axes[1].set_ylabel("largest Lyapunov exponent")
    axes[1].set_xlabel(next(r for v in sweeps.values() for r in v)["param"])
    caption(fig, note)
    fixed_layout(fig, note, left=0.1, top=0.95)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def four_panels(point: Record, path: FilePath, **options: Any) -> FilePath:
    """(A) time history, (B) phase portrait, (C) amplitude spectrum, (D) Poincaré section of
    ``point`` (an ``analyse_point`` record) into ``path``, drawn by this thread's
    :class:`FourPanels` (``options``: those of :meth:`FourPanels.draw`)."""
    drawer = getattr(_drawers, "four_panels", None)
    if drawer is None:
        drawer = _drawers.four_panels = FourPanels()
    return drawer.draw(point, path, **options)


#: each thread's reused figures (a figure is not safe to draw from two threads)
_drawers = threading.local()


class FourPanels:
    """One four-panel figure (:func:`four_panels`) drawn again for each point: its axes, ticks
    and fonts are made once, and each point only replaces the data, limits and texts. A new
    figure costs about twice the drawing (the axes' tick objects, made at the first draw, are
    most of it), and the reproduction draws one for each spot point and more. A point's PNG
    is the one a new figure draws (``test_analysis_figures``)."""

    def __init__(self) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.fig = Figure(figsize=(9, 7))
        # its own canvas keeps one renderer, whose mathtext cache (the log axis's 10^k labels)
        # then outlives a draw
        FigureCanvasAgg(self.fig)
        ax = self.fig.subplots(2, 2)
        self.ax = ax
        self.history, = ax[0, 0].plot([], [], lw=0.8)
        ax[0, 0].set_xlabel("t")
        ax[0, 0].set_ylabel("x")
        ax[0, 0].set_title("(A) time history")
        self.phase, = ax[0, 1].plot([], [], lw=0.5)
        ax[0, 1].set_xlabel("x")
        ax[0, 1].set_ylabel("v")
        ax[0, 1].set_title("(B) phase portrait")
        self.spectrum, = ax[1, 0].semilogy([], [], lw=0.8)
        ax[1, 0].set_xlabel("frequency / omega")
        ax[1, 0].set_ylabel("amplitude of x (log)")
        ax[1, 0].set_title("(C) spectrum")
        ax[1, 1].set_xlabel("x (t = kT)")
        ax[1, 1].set_ylabel("v (t = kT)")
        self.section: Any = None
        self.title = self.fig.suptitle("", fontsize=10)
        self.caption = caption(self.fig, "")

    def draw(self, point: Record, path: FilePath, title: str = "", history_periods: int = 30,
             phase_periods: int = 100, fmax: float = 4.0, dpi: int = 130,
             note: str = "") -> FilePath:
        """:func:`four_panels` of ``point`` into ``path``: the last ``history_periods`` and
        ``phase_periods`` of its samples in (A) and (B), its spectrum up to ``fmax`` times
        omega in (C), ``title`` above and ``note`` below."""
        d = point["dense"]
        t = np.asarray(d["t"])
        x = np.asarray(d["x"])
        v = np.asarray(d["v"])
        m = int(d["samples_per_period"])
        n = min(len(t), history_periods * m)
        self.history.set_data(t[-n:], x[-n:])
        n = min(len(t), phase_periods * m)
        self.phase.set_data(x[-n:], v[-n:])
        f = np.asarray(point["spectrum"]["f_over_omega"])
        a = np.asarray(point["spectrum"]["amplitude"])
        keep = f <= fmax
        self.spectrum.set_data(f[keep], np.maximum(a[keep], a.max() * 1e-6))
        for ax in (self.ax[0, 0], self.ax[0, 1], self.ax[1, 0]):
            _limits_as_new(ax)
            ax.autoscale_view()
        self.ax[1, 0].set_ylim(a.max() * 1e-6, a.max() * 2)
        # relim does not see a scatter: a new one takes the place of the last
        if self.section is not None:
            self.section.remove()
        _limits_as_new(self.ax[1, 1])
        p = np.asarray(point["poincare"], float).reshape(-1, 2)
        self.section = self.ax[1, 1].scatter(p[:, 0], p[:, 1], s=4 if len(p) < 2000 else 1,
                                             c=class_colour(point["class"]))
        nc = point["clusters"]
        what = point["class"] + (f" ({point['curves']} closed curves)"
                                 if point.get("curves") else "")
        self.ax[1, 1].set_title(f"(D) Poincaré: {what}, {nc} cluster{'s' if nc != 1 else ''}",
                                fontsize=9)
        self.title.set_text(title + f"\nlargest Lyapunov exponent {point['lyapunov']:+.4f} "
                            f"(± {point['lyapunov_stderr']:.4f})")
        self.caption.set_text(note)
        fixed_layout(self.fig, note, left=0.08, top=0.88, hspace=0.38, wspace=0.25)
        self.fig.savefig(path, dpi=dpi)
        return path


def _limits_as_new(ax: Any) -> None:
    """The data limits of ``ax``'s lines and the view limits of a new axes: data with no finite
    value (an empty Poincaré section) then show what a new figure shows, not the last point's
    limits."""
    from matplotlib.transforms import Bbox

    ax.relim()
    ax.viewLim.set_points(Bbox.unit().get_points())


# ------------------------------------------------------------------------------------------
# captions and the three studies
def fixed_layout(fig: Any, note: str, left: float, top: float, hspace: float = 0.12,
                 wspace: float = 0.2) -> None:
    """Margins fixed in advance instead of ``tight_layout``, for the figures that a run makes
    many of (the reproduction's): ``tight_layout`` measures every tick label in a draw of its
    own, which took about 40 % of such a figure's time. ``note``: room for the caption line."""
    fig.subplots_adjust(left=left, right=0.98, top=top, bottom=0.1 if note else 0.07,
                        hspace=hspace, wspace=wspace)


def caption(fig: Any, text: str, fontsize: float = 7.5) -> Any:
    """A small caption line (or lines) at the bottom of the figure, saying what it shows (the
    text artist; an empty one draws nothing)."""
    return fig.text(0.01, 0.005, text, ha="left", va="bottom", fontsize=fontsize, color="0.25",
                    wrap=True)


def params_text(params: Mapping[str, Any], skip: Sequence[str] = ()) -> str:
    """'xi = 0.05, Fh = 0.3, ...' of the model parameters (solver settings last)."""
    order = ["xi", "Fh", "Fm", "eps", "b", "omega", "phi", "stepsPerPeriod", "locateContacts"]
    keys = [k for k in order if k in params and k not in skip] + \
        [k for k in params if k not in order and k not in skip]
    return ", ".join(f"{k} = {params[k]:g}" if isinstance(params[k], float) else
                     f"{k} = {params[k]}" for k in keys)


BRANCH_COLOURS = {"up": "#d62728", "down": "#1f77b4"}
IMPACT_MARKERS = {"no impact": "o", "single-sided": "^", "double-sided": "s", "no contact": "x"}


def frequency_response(result: Result, path: FilePath, title: str = "",
                       dpi: int = 130) -> FilePath:
    """DTE peak-to-peak and RMS, dynamic factor, Poincaré x(kT), class and impact type against
    omega; the up branch red, the down branch blue, so jumps and hysteresis show."""
    plt = _mpl()
    recs = result["records"]
    meta = result["meta"]
    fig, ax = plt.subplots(4, 1, sharex=True, figsize=(8.5, 9.6),
                           gridspec_kw={"height_ratios": [3, 2, 3, 1.3]})
    for mode in ("up", "down"):
        br = sorted((r for r in recs if r["mode"] == mode), key=lambda r: r["omega"])
        if not br:
            continue
        c = BRANCH_COLOURS[mode]
        w = np.array([r["omega"] for r in br])
        arrow = "→" if mode == "up" else "←"
        ax[0].plot(w, [r["x_pp"] for r in br], "-", color=c, lw=1.1, marker=".", ms=3,
                   label=f"sweep {mode} {arrow}: peak-to-peak")
        ax[0].plot(w, [r["x_rms_ac"] for r in br], "--", color=c, lw=0.8,
                   label=f"sweep {mode}: RMS of x − mean")
        ax[1].plot(w, [r["dynamic_factor"] for r in br], "-", color=c, lw=1.0, marker=".",
                   ms=3, label=f"{mode}: max / Fm")
        for r in br:
            pts = np.asarray(r["poincare"], float).reshape(-1, 2)
            ax[2].scatter(np.full(len(pts), r["omega"]), pts[:, 0], s=1.2, color=c,
                          linewidths=0, alpha=0.55, rasterized=True)
        y = 1.0 if mode == "up" else 0.0
        for imp, mk in IMPACT_MARKERS.items():
            sel = [r for r in br if r["impact"] == imp]
            if sel:
                ax[3].scatter([r["omega"] for r in sel], [y] * len(sel), marker=mk, s=14,
                              c=[class_colour(r["class"]) for r in sel], linewidths=0.3,
                              edgecolors="k")
    ax[0].set_ylabel("DTE x")
    ax[0].legend(fontsize=7, ncol=2)
    ax[1].set_ylabel("dynamic factor\nmax meshForce / Fm")
    ax[1].legend(fontsize=7)
    ax[2].set_ylabel("x (t = kT)")
    ax[2].scatter([], [], s=8, color=BRANCH_COLOURS["up"], label="sweep up")
    ax[2].scatter([], [], s=8, color=BRANCH_COLOURS["down"], label="sweep down")
    ax[2].legend(fontsize=7, markerscale=2)
    ax[3].set_yticks([0, 1], ["down", "up"])
    ax[3].set_ylim(-0.6, 1.6)
    ax[3].set_xlabel("mesh frequency ratio omega")
    classes = sorted({r["class"] for r in recs}, key=class_order)
    handles = [plt.Line2D([], [], ls="", marker="o", color=class_colour(c), label=c)
               for c in classes]
    handles += [plt.Line2D([], [], ls="", marker=m, color="0.4", label=k)
                for k, m in IMPACT_MARKERS.items() if any(r["impact"] == k for r in recs)]
    ax[3].legend(handles=handles, fontsize=6.5, ncol=min(8, len(handles)), loc="upper center",
                 bbox_to_anchor=(0.5, -0.55), frameon=False)
    ax[0].set_title(title, fontsize=10)
    p = meta["params"]
    caption(fig, f"Fixed: {params_text(p, skip=('omega',))}. Continuation in omega: each point "
                 f"re-initialised at t = 0 from the state of the previous omega at a Poincaré "
                 f"section (forcing phase 0); {meta['transient']} transient periods at the first "
                 f"omega, {meta['transient_cont']} after each step, {meta['keep']} kept periods "
                 f"({meta['samples_per_period']} samples per period) for the statistics, the "
                 f"class (colour) and the impact type (marker).")
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def _attractor_colours(n: int) -> list[str]:
    base = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
            "#bcbd22", "#17becf", "#7f7f7f"]
    return [base[i % len(base)] for i in range(n)]


def basins(result: Result, path: FilePath, title: str = "", dpi: int = 130) -> FilePath:
    """Grid of initial conditions coloured by the attractor reached; attractors' Poincaré points
    marked with their number."""
    plt = _mpl()
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    from .basins import grid

    meta = result["meta"]
    atts = result["attractors"]
    g = grid(result)
    cols = _attractor_colours(len(atts))
    fig, ax = plt.subplots(figsize=(7.6, 6.8))
    x0, x1 = meta["x_range"]
    v0, v1 = meta["v_range"]
    dx = (x1 - x0) / max(1, meta["nx"] - 1) / 2
    dv = (v1 - v0) / max(1, meta["nv"] - 1) / 2
    ax.imshow(g, origin="lower", extent=(x0 - dx, x1 + dx, v0 - dv, v1 + dv), aspect="auto",
              cmap=ListedColormap(cols or ["#cccccc"]), vmin=-0.5,
              vmax=max(len(atts), 1) - 0.5, interpolation="nearest")
    markers = ["*", "D", "^", "s", "v", "P", "X", "o"]
    handles = []
    for a, c in zip(atts, cols):
        pts = np.asarray(a["points"], float).reshape(-1, 2)
        mk = markers[a["id"] % len(markers)]
        if a["period"]:
            ax.scatter(pts[:, 0], pts[:, 1], marker=mk, s=110 if mk == "*" else 55,
                       facecolor="white", edgecolors="k", linewidths=1.2, zorder=5)
        else:
            ax.scatter(pts[:, 0], pts[:, 1], s=2, color="k", zorder=5)
        handles.append(Patch(facecolor=c, edgecolor="k",
                             label=f"A{a['id'] + 1}: {a['class']}"
                                   + (f" ({a['curves']} curves)" if a.get("curves") else "")
                                   + f", {a['share'] * 100:.1f} % of the grid"
                                   + ("" if a["converged"] == a["count"] else
                                      f" ({a['count'] - a['converged']} not converged)")))
        handles.append(plt.Line2D([], [], ls="", marker=mk, ms=9 if mk == "*" else 6,
                                  markerfacecolor="white", markeredgecolor="k",
                                  label=f"A{a['id'] + 1}: its {len(pts)} Poincaré point"
                                        f"{'s' if len(pts) != 1 else ''}"))
    ax.legend(handles=handles, fontsize=7.5, loc="upper right", framealpha=0.9)
    ax.set_xlabel("x0 (initial x at t = 0)")
    ax.set_ylabel("v0 (initial v at t = 0)")
    ax.set_title(title, fontsize=10)
    caption(fig, f"{params_text(meta['params'])}; {meta['nx']} × {meta['nv']} initial conditions;"
                 f" each run until its Poincaré points repeat with a period n ≤ 64 and every "
                 f"n-return closes to {meta['conv_atol']:g} (at most {meta['max_periods']} "
                 f"periods; median {meta['median_periods']:g}); {meta['converged']} of "
                 f"{len(result['records'])} converged. Attractors matched by their Poincaré "
                 f"points to {meta['match_tol']:g}.")
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


MAP_CATEGORIES = ["P1", "P2", "P3", "P4", "P5–P8", "P9–P64", "quasi-periodic", "chaos",
                  "unresolved", "diverged"]
MAP_COLOURS = ["#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
               "#d62728", "#000000", "#7f7f7f"]


def map_category(cls: str) -> int:
    if cls.startswith("P") and cls[1:].isdigit():
        n = int(cls[1:])
        return n - 1 if n <= 4 else (4 if n <= 8 else 5)
    return {"quasi-periodic": 6, "chaos": 7, "unresolved": 8}.get(cls, 9)


def parameter_map(result: Result, path: FilePath, title: str = "", dpi: int = 130,
                  paper_lines: Sequence[tuple[str, float, str]] | None = None) -> FilePath:
    """Class map and largest-Lyapunov-exponent map side by side."""
    plt = _mpl()
    from matplotlib.colors import ListedColormap, TwoSlopeNorm
    from matplotlib.patches import Patch

    from .maps import class_grid

    meta = result["meta"]
    cls, lam = class_grid(result)
    cat = np.vectorize(lambda c: map_category(c) if c is not None else 9)(cls).astype(float)
    xs, ys = np.asarray(meta["x_values"]), np.asarray(meta["y_values"])

    def edges(v: np.ndarray) -> tuple[float, float]:
        if len(v) == 1:
            return v[0] - 0.5, v[0] + 0.5
        d = (v[-1] - v[0]) / (len(v) - 1) / 2
        return v[0] - d, v[-1] + d

    ext = (*edges(xs), *edges(ys))
    fig, ax = plt.subplots(1, 2, figsize=(12, 5.4), sharey=True)
    ax[0].imshow(cat, origin="lower", extent=ext, aspect="auto", interpolation="nearest",
                 cmap=ListedColormap(MAP_COLOURS), vmin=-0.5, vmax=len(MAP_COLOURS) - 0.5)
    present = sorted({int(c) for c in np.unique(cat)})
    total = cat.size
    ax[0].legend(handles=[Patch(color=MAP_COLOURS[k], label=f"{MAP_CATEGORIES[k]} "
                                f"({np.count_nonzero(cat == k) / total * 100:.0f} %)")
                          for k in present], fontsize=7, loc="upper right", framealpha=0.85)
    ax[0].set_title("motion class", fontsize=9)
    finite = lam[np.isfinite(lam)]
    # each side of zero saturates at its own extreme, so weak chaos is not washed out by the
    # strongly negative exponents (-xi) of periodic orbits
    lo = float(min(np.percentile(finite, 1), -1e-3)) if finite.size else -1.0
    hi = float(max(np.percentile(finite, 99.5), 1e-3)) if finite.size else 1.0
    im = ax[1].imshow(lam, origin="lower", extent=ext, aspect="auto", interpolation="nearest",
                      cmap="RdBu_r", norm=TwoSlopeNorm(vcenter=0.0, vmin=lo, vmax=hi))
    fig.colorbar(im, ax=ax[1], label="largest Lyapunov exponent (per unit time)")
    ax[1].set_title("largest Lyapunov exponent (red: chaos, > 0)", fontsize=9)
    for a in ax:
        a.set_xlabel(meta["x"])
        for name, value, label in (paper_lines or []):
            if name == meta["y"]:
                a.axhline(value, color="k", lw=0.8, ls="--")
                a.text(ext[0], value, f" {label}", va="bottom", fontsize=7)
            if name == meta["x"]:
                a.axvline(value, color="k", lw=0.8, ls="--")
    ax[0].set_ylabel(meta["y"])
    fig.suptitle(title, fontsize=10)
    caption(fig, f"Fixed: {params_text(meta['params'], skip=(meta['x'], meta['y']))}. "
                 f"{len(xs)} × {len(ys)} points, each from IC ({meta['ic'][0]:g}, "
                 f"{meta['ic'][1]:g}) at t = 0, {meta['transient']} transient + {meta['keep']} "
                 f"kept periods (class of the kept Poincaré points, exponent over them).")
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


# ------------------------------------------------------------------------------------------
# periodic orbits: continued branches over the brute-force diagram
PERIOD_COLOURS = {1: "#1f77b4", 2: "#2ca02c", 3: "#ff7f0e", 4: "#9467bd", 5: "#8c564b",
                  6: "#e377c2", 8: "#bcbd22", 12: "#17becf", 16: "#d62728", 24: "#000000"}
EVENT_MARKERS = {"period doubling": "o", "fold": "s", "branch point": "D", "corner": "x",
                 "grazing": "^"}


def period_colour(n: int) -> str:
    return PERIOD_COLOURS.get(int(n), "#555555")


def _runs(flags: Sequence[Any]) -> list[tuple[int, int, Any]]:
    """(start, end, flag) index ranges (end inclusive) of equal consecutive flags; neighbouring
    runs share their boundary index so that the drawn pieces join."""
    out: list[tuple[int, int, Any]] = []
    i = 0
    while i < len(flags):
        j = i
        while j + 1 < len(flags) and flags[j + 1] == flags[i]:
            j += 1
        out.append((max(i - 1, 0), j, flags[i]))
        i = j + 1
    return out


def _signed_multiplier(mu: Sequence[Sequence[float]]) -> tuple[float, bool]:
    """The multiplier of largest modulus: its value if real, else its modulus (complex)."""
    (a, b), (c, d) = mu
    m1 = complex(a, b)
    if abs(b) > 0:
        return abs(m1), True
    return a if abs(a) >= abs(c) else c, False


def orbit_branches(result: Result, path: FilePath, title: str = "", coord: int = 0,
                   dpi: int = 130, note: str = "",
                   xlim: Sequence[float] | None = None) -> FilePath:
    """Continued branches of periodic orbits (one line per Poincaré point of the orbit, solid
    where stable, dashed where unstable, coloured by period) over the brute-force sweep's
    Poincaré points (small grey dots), period doublings and folds marked; below, the largest Floquet
    multiplier along each branch (real and signed; the modulus of a complex pair dotted) on a
    symmetric log scale beyond ±1. ``xlim`` = (lo, hi) zooms in."""
    plt = _mpl()
    from matplotlib.lines import Line2D

    meta = result["meta"]
    name = meta["param"]
    fig, ax = plt.subplots(2, 1, sharex=True, figsize=(8.6, 7.4),
                           gridspec_kw={"height_ratios": [3, 2]})
    lo, hi = xlim if xlim is not None else meta["range"]
    sweep_recs = [r for r in result.get("sweep", {}).get("records", [])
                  if lo - 1e-12 <= r["value"] <= hi + 1e-12]
    if sweep_recs:
        xs = np.concatenate([np.full(len(r["poincare"]), r["value"]) for r in sweep_recs])
        ys = np.concatenate([np.asarray(r["poincare"], float).reshape(-1, 2)[:, coord]
                             for r in sweep_recs])
        # on top of the branches, small and translucent: where the sweep settles on an orbit
        # its points sit on a solid line; chaos shows as a grey cloud
        ax[0].scatter(xs, ys, s=2.0 if xlim is None else 5.0, color="0.3", alpha=0.45,
                      marker=".", linewidths=0, rasterized=True, zorder=4)
    periods = sorted({b["n"] for b in result["branches"]})
    for b in result["branches"]:
        vals = np.asarray(b["values"])
        if len(vals) < 2:
            continue
        pts = np.asarray(b["points"], float)            # (points, n, 2)
        col = period_colour(b["n"])
        stable = list(b["stable"])
        for i, j, st in _runs(stable):
            sl = slice(i, j + 1)
            for k in range(b["n"]):
                ax[0].plot(vals[sl], pts[sl, k, coord], "-" if st else "--", color=col,
                           lw=1.3 if st else 0.8, zorder=3 if st else 2)
        sm = [_signed_multiplier(mu) for mu in b["multipliers"]]
        mu = np.array([s for s, _ in sm])
        cplx = [c for _, c in sm]
        for i, j, st in _runs(list(zip(stable, cplx))):
            sl = slice(i, j + 1)
            ls = ":" if st[1] else ("-" if st[0] else "--")
            ax[1].plot(vals[sl], mu[sl], ls, color=col, lw=1.2 if st[0] else 0.8)
    for e in result["events"]:
        if not lo - 1e-12 <= e["value"] <= hi + 1e-12:
            continue
        mk = EVENT_MARKERS.get(e["kind"], "x")
        pts = np.asarray(e["points"], float).reshape(-1, 2)
        if e["kind"] == "corner":          # a grazing contact: small, on the branch only
            ax[0].scatter(np.full(len(pts), e["value"]), pts[:, coord], marker=mk, s=14,
                          color="0.25", linewidths=0.7, zorder=4)
            continue
        if e["kind"] == "grazing":         # an extremum of x touches ±b: small, filled
            ax[0].scatter(np.full(len(pts), e["value"]), pts[:, coord], marker=mk, s=16,
                          color="0.15", linewidths=0, zorder=5)
            continue
        ax[0].scatter(np.full(len(pts), e["value"]), pts[:, coord], marker=mk, s=30,
                      facecolor="white", edgecolor="k", linewidths=0.9, zorder=5)
        ax[1].scatter([e["value"]], [-1.0 if e["kind"] == "period doubling" else 1.0],
                      marker=mk, s=30, facecolor="white", edgecolor="k", linewidths=0.9,
                      zorder=5)
    handles = [Line2D([], [], color=period_colour(n), lw=1.3, label=f"P{n}") for n in periods]
    handles += [Line2D([], [], color="0.3", lw=1.3, label="stable"),
                Line2D([], [], color="0.3", lw=0.8, ls="--", label="unstable")]
    kinds = sorted({e["kind"] for e in result["events"]})
    labels = {"corner": "corner (the tangent turns sharply)",
              "grazing": "grazing (an extremum of x touches ±b)"}
    handles += [Line2D([], [], ls="", marker=EVENT_MARKERS.get(k, "x"),
                       markerfacecolor="0.15" if k == "grazing" else "white",
                       markeredgecolor="k" if k != "corner" else "0.25",
                       label=labels.get(k, k)) for k in kinds]
    if sweep_recs:
        handles.append(Line2D([], [], ls="", marker=".", color="0.45",
                              label="brute-force sweep"))
    ax[0].legend(handles=handles, fontsize=7, ncol=3, loc="best", framealpha=0.85)
    if xlim is not None:                      # the vertical extent of what is in the window
        seen = [np.asarray(b["points"], float)[:, :, coord][
            (np.asarray(b["values"]) >= lo) & (np.asarray(b["values"]) <= hi)].ravel()
            for b in result["branches"] if len(b["values"])]
        seen += [np.asarray(r["poincare"], float).reshape(-1, 2)[:, coord] for r in sweep_recs]
        ys = np.concatenate(seen) if seen else np.array([])
        if ys.size:
            pad = 0.05 * max(float(np.ptp(ys)), 1e-6)
            ax[0].set_ylim(float(ys.min()) - pad, float(ys.max()) + pad)
    ax[0].set_ylabel("x (t = kT)" if coord == 0 else "v (t = kT)")
    ax[0].set_title(title, fontsize=10)
    ax[1].axhline(1.0, color="k", lw=0.6, ls="--")
    ax[1].axhline(-1.0, color="k", lw=0.6, ls="--")
    ax[1].set_yscale("symlog", linthresh=1.0, linscale=1.5)
    ax[1].set_ylabel("largest Floquet multiplier μ\n(dotted: |μ| of a complex pair)")
    ax[1].set_xlabel(name)
    ax[1].set_xlim(lo, hi)
    caption(fig, note)
    fig.tight_layout(rect=(0, 0.05 if note else 0, 1, 1))
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


# ------------------------------------------------------------------------------------------
# bifurcation curves in two parameters, over a map of motion classes
CURVE_STYLES = {"period doubling": ("#d62728", "-"), "fold": ("#1f3fb4", "-"),
                "grazing": ("0.15", "--")}
SPECIAL_MARKERS = {"cusp": "*", "generalized period doubling": "D",
                   "double grazing": "v"}


def _special_marker(kind: str) -> str:
    return SPECIAL_MARKERS.get(kind, "^" if "grazing" in kind else "P")


def _map_under_curves(ax: Any, map_result: Result, pname: str, qname: str) -> list[Artist]:
    """The map's class image with P horizontal (transposed if the map has P vertical);
    legend patches of the classes present."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    from .maps import class_grid

    meta = map_result["meta"]
    cls, _ = class_grid(map_result)
    cat = np.vectorize(lambda c: map_category(c) if c is not None else 9)(cls).astype(float)
    xs, ys = np.asarray(meta["x_values"]), np.asarray(meta["y_values"])
    if meta["x"] != pname:
        cat, xs, ys = cat.T, ys, xs

    def edges(v: np.ndarray) -> tuple[float, float]:
        if len(v) == 1:
            return v[0] - 0.5, v[0] + 0.5
        d = (v[-1] - v[0]) / (len(v) - 1) / 2
        return v[0] - d, v[-1] + d

    ax.imshow(cat, origin="lower", extent=(*edges(xs), *edges(ys)), aspect="auto",
              interpolation="nearest", cmap=ListedColormap(MAP_COLOURS), vmin=-0.5,
              vmax=len(MAP_COLOURS) - 0.5, alpha=0.55)
    present = sorted({int(c) for c in np.unique(cat)})
    return [Patch(color=MAP_COLOURS[k], alpha=0.55, label=f"map: {MAP_CATEGORIES[k]}")
            for k in present]


def bifurcation_curves(result: Result, path: FilePath, map_result: Result | None = None,
                       title: str = "", note: str = "", dpi: int = 130,
                       xlim: Sequence[float] | None = None,
                       ylim: Sequence[float] | None = None) -> FilePath:
    """The curves of a ``gearpair curves`` result in the (P, Q) plane: period doublings red,
    folds blue, grazings dashed, each labelled with its period; codimension-2 points marked
    (★ cusp, ◆ generalized period doubling, ▲ a curve meets a grazing), the seeds of the
    one-parameter study (×) and the curves' end points (•); over the map's classes if given.
    ``xlim``, ``ylim``: a zoom (default: the box)."""
    plt = _mpl()
    from matplotlib.lines import Line2D

    meta = result["meta"]
    pname, qname = meta["param"], meta["param2"]
    fig, ax = plt.subplots(figsize=(8.6, 6.8))
    handles: list[Artist] = []
    if map_result is not None:
        handles += _map_under_curves(ax, map_result, pname, qname)
    by_curve: dict[int, list[Record]] = {}
    specials: list[Record] = []
    for r in result["records"]:
        if r["point"] is None:
            # a crossing is drawn as the "meets grazing" point there; points whose test
            # function did not converge are in the records, not on the figure
            if r["kind"] != "crosses grazing" and r.get("located", True):
                specials.append(r)
        else:
            by_curve.setdefault(r["curve"], []).append(r)
    drawn: set[tuple[str, str]] = set()
    for _cid, recs in by_curve.items():
        recs.sort(key=lambda r: r["point"])
        kind, n = recs[0]["kind"], recs[0]["n"]
        colour, ls = CURVE_STYLES.get(kind, ("0.5", ":"))
        p = [r[pname] for r in recs]
        q = [r[qname] for r in recs]
        ax.plot(p, q, ls, color=colour, lw=1.6 if kind != "grazing" else 1.0, zorder=3)
        ax.scatter([p[0], p[-1]], [q[0], q[-1]], s=12, color=colour, zorder=4)
        mid = len(p) // 2
        ax.annotate(f"P{n}", (p[mid], q[mid]), fontsize=7, color=colour,
                    xytext=(3, 3), textcoords="offset points")
        if (kind, ls) not in drawn:
            drawn.add((kind, ls))
            handles.append(Line2D([], [], color=colour, ls=ls, lw=1.4, label=kind))
    for s in specials:
        mk = _special_marker(s["kind"])
        ax.scatter([s[pname]], [s[qname]], marker=mk, s=110 if mk == "*" else 45,
                   facecolor="gold" if mk == "*" else "white", edgecolor="k",
                   linewidths=0.9, zorder=6)
    labels: dict[str, str] = {}
    for kind in sorted({s["kind"] for s in specials}):
        mk = _special_marker(kind)
        label = "a curve meets a grazing" if mk == "^" else kind
        labels.setdefault(label, mk)
    for label, mk in labels.items():
        handles.append(Line2D([], [], ls="", marker=mk, ms=10 if mk == "*" else 6,
                              markerfacecolor="gold" if mk == "*" else "white",
                              markeredgecolor="k", label=label))
    seeds = [s for s in meta["seeds"] if s.get(pname) is not None]
    if seeds:
        ax.scatter([s[pname] for s in seeds], [s[qname] for s in seeds], marker="x", s=30,
                   color="k", linewidths=1.0, zorder=5)
        at = [meta["base"][qname]] + list(meta.get("at") or [])
        handles.append(Line2D([], [], ls="", marker="x", color="k",
                              label=f"seeds at {qname} = " + ", ".join(f"{v:g}" for v in at)))
        for v in at:
            ax.axhline(v, color="k", lw=0.5, ls=":", zorder=1)
    ax.set_xlim(*(xlim or meta["range"]))
    ax.set_ylim(*(ylim or meta["range2"]))
    ax.set_xlabel(pname)
    ax.set_ylabel(qname)
    ax.set_title(title, fontsize=10)
    ax.legend(handles=handles, fontsize=7, loc="best", framealpha=0.85)
    caption(fig, note)
    fig.tight_layout(rect=(0, 0.05 if note else 0, 1, 1))
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
