"""Figures like the paper's: bifurcation diagram over the Lyapunov curve (Figs. 3, 8) and the four
panels time history / phase portrait / spectrum / Poincaré section (Figs. 4-7, 9-12). PNG."""

from __future__ import annotations

import numpy as np

from .classify import class_order


def _mpl():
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


def bifurcation(records, path, title="", coord=0, param=None, lyap=True, dpi=130):
    """Poincaré coordinate (0: x, 1: v) of every kept point against the swept parameter, coloured
    by the record's class; the largest Lyapunov exponent below it."""
    plt = _mpl()
    if not records:
        raise ValueError("no records")
    param = param or records[0]["param"]
    fig, axes = plt.subplots(2 if lyap else 1, 1, sharex=True, figsize=(8, 6.4 if lyap else 4),
                             gridspec_kw={"height_ratios": [3, 2]} if lyap else None)
    ax = axes[0] if lyap else axes
    by_class: dict[str, list] = {}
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
    ax.set_title(title)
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
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def bifurcation_compare(sweeps: dict, path, title="", coord=0, dpi=130):
    """Several sweeps (label -> records) on top of each other, one colour per sweep, to compare
    continuation up / down, initial conditions or phases."""
    plt = _mpl()
    labels = list(sweeps)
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
    axes[0].set_title(title)
    axes[1].axhline(0.0, c="k", lw=0.6, ls="--")
    axes[1].set_ylabel("largest Lyapunov exponent")
    axes[1].set_xlabel(sweeps[labels[0]][0]["param"])
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def four_panels(point: dict, path, title="", history_periods=30, phase_periods=100,
                fmax=4.0, dpi=130):
    """(A) time history, (B) phase portrait, (C) amplitude spectrum, (D) Poincaré section."""
    plt = _mpl()
    d = point["dense"]
    t = np.asarray(d["t"])
    x = np.asarray(d["x"])
    v = np.asarray(d["v"])
    m = int(d["samples_per_period"])
    fig, ax = plt.subplots(2, 2, figsize=(9, 7))
    n = min(len(t), history_periods * m)
    ax[0, 0].plot(t[-n:], x[-n:], lw=0.8)
    ax[0, 0].set_xlabel("t")
    ax[0, 0].set_ylabel("x")
    ax[0, 0].set_title("(A) time history")
    n = min(len(t), phase_periods * m)
    ax[0, 1].plot(x[-n:], v[-n:], lw=0.5)
    ax[0, 1].set_xlabel("x")
    ax[0, 1].set_ylabel("v")
    ax[0, 1].set_title("(B) phase portrait")
    f = np.asarray(point["spectrum"]["f_over_omega"])
    a = np.asarray(point["spectrum"]["amplitude"])
    keep = f <= fmax
    ax[1, 0].semilogy(f[keep], np.maximum(a[keep], a.max() * 1e-6), lw=0.8)
    ax[1, 0].set_ylim(a.max() * 1e-6, a.max() * 2)
    ax[1, 0].set_xlabel("frequency / omega")
    ax[1, 0].set_ylabel("amplitude of x (log)")
    ax[1, 0].set_title("(C) spectrum")
    p = np.asarray(point["poincare"], float).reshape(-1, 2)
    ax[1, 1].scatter(p[:, 0], p[:, 1], s=4 if len(p) < 2000 else 1, c=class_colour(point["class"]))
    ax[1, 1].set_xlabel("x (t = kT)")
    ax[1, 1].set_ylabel("v (t = kT)")
    nc = point["clusters"]
    ax[1, 1].set_title(f"(D) Poincaré: {point['class']}, {nc} cluster{'s' if nc != 1 else ''}")
    fig.suptitle(title + f"\nlargest Lyapunov exponent {point['lyapunov']:+.4f} "
                 f"(± {point['lyapunov_stderr']:.4f})", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
