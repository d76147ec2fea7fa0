"""Figures as base64 PNG strings (matplotlib's object API, no pyplot state, Agg canvas)."""

from __future__ import annotations

import base64
import io
import threading

import numpy as np

FLOOR = 1e-17  # log plots: exact zeros shown at the floor
STYLES = [{"color": "#1f5fa8", "lw": 2.2}, {"color": "#d2552b", "lw": 1.2, "ls": "--"},
          {"color": "#3a8d3a", "lw": 1.2, "ls": "-."}, {"color": "#7d3c98", "lw": 1.0, "ls": ":"},
          {"color": "#b8860b", "lw": 1.2, "ls": (0, (5, 1, 1, 1))}, {"color": "#555555", "lw": 1.0, "ls": (0, (1, 2))}]


# One figure per layout and thread, cleared and drawn again for the next plot of that layout:
# a report draws several plots of each layout, and creating an axes' ticks is a third of drawing
# it (their transforms and texts are made once, then only moved and relabelled).
_reused = threading.local()


def _figure(width=9.5, height=3.0, ncols=1, kind=""):
    """A figure of this size and columns, with empty axes; one of the plots here (``kind``, which
    draw nothing but lines) gets the one of its layout again (see ``_reused``)."""
    key = (width, height, ncols, kind)
    figures = _reused.__dict__.setdefault("figures", {})
    if kind and key in figures:
        fig, axes = figures[key]
        for ax in axes:
            _empty(ax)
        return fig, axes
    from matplotlib.figure import Figure

    # fixed margins: constrained layout measures every tick label and costs seconds
    fig = Figure(figsize=(width, height), dpi=90)
    axes = fig.subplots(1, ncols, squeeze=False)[0]
    fig.subplots_adjust(left=0.08 if ncols > 1 else 0.09, right=0.98, bottom=0.16, top=0.9, wspace=0.3)
    if kind:
        figures[key] = fig, axes
    return fig, axes


def _empty(ax) -> None:
    """The axes as a new one would be for the plots here: no lines, legend, labels or limits."""
    for line in list(ax.lines):
        line.remove()
    if ax.get_legend() is not None:
        ax.get_legend().remove()
    ax.set_title("")
    ax.set_xlabel("")
    ax.set_ylabel("")
    ax.set_prop_cycle(None)
    ax.relim()
    ax.autoscale(True)


def _png(fig) -> str:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    # zlib level 1: a third of the encoding time, a few percent larger files
    fig.savefig(buf, format="png", pil_kwargs={"compress_level": 1})
    return base64.b64encode(buf.getvalue()).decode("ascii")


def shape(curves: list[tuple[str, np.ndarray]]) -> str:
    """The centre line in three projections (x-z, y-z, x-y), equal axes."""
    fig, axes = _figure(ncols=3, height=3.3, kind="shape")
    for ax, (i, j), title in zip(axes, [(0, 2), (1, 2), (0, 1)], ["x-z", "y-z", "x-y"]):
        for k, (label, r) in enumerate(curves):
            ax.plot(r[:, i], r[:, j], label=label, **STYLES[k % len(STYLES)])
            ax.plot(r[[0, -1], i], r[[0, -1], j], "o", ms=3, color=STYLES[k % len(STYLES)]["color"])
        ax.set_xlabel("xyz"[i])
        ax.set_ylabel("xyz"[j])
        ax.set_title(title, fontsize=9, y=1.0)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    return _png(fig)


def components(curves: list[tuple[str, np.ndarray, np.ndarray]], symbol: str, unit: str = "") -> str:
    """Three components of a vector field along s, one panel each, all curves overlaid."""
    fig, axes = _figure(ncols=3, kind="components")
    for i, ax in enumerate(axes):
        for k, (label, s, v) in enumerate(curves):
            ax.plot(s, v[:, i], label=label, **STYLES[k % len(STYLES)])
        ax.set_xlabel("s")
        ax.set_title(f"{symbol}{i + 1}(s){unit}", fontsize=9, y=1.0)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    return _png(fig)


def log_lines(series: list[tuple[str, np.ndarray, np.ndarray]], title: str, ylabel: str = "") -> str:
    """Non-negative quantities along s on a log scale (zeros drawn at the floor)."""
    fig, axes = _figure(height=3.0, kind="log")
    ax = axes[0]
    from matplotlib.ticker import FuncFormatter, LogLocator, NullLocator

    values = [np.maximum(np.abs(v), FLOOR) for _, _, v in series]
    for k, ((label, s, _), v) in enumerate(zip(series, values)):
        style = dict(STYLES[k % len(STYLES)])
        style["lw"] = 1.3
        ax.semilogy(s, v, label=label, **style)
    # finite values only: a failed solve's NaN or overflow must not set the axis limits
    positive = [v[np.isfinite(v) & (v > FLOOR)] for v in values if np.any(np.isfinite(v) & (v > FLOOR))]
    if positive:
        # the bulk of each curve decides the range: an exact zero at a clamped end would
        # otherwise stretch the axis down to the floor
        lo = max(FLOOR, min(float(np.percentile(v, 2)) for v in positive) / 10)
        hi = max(float(np.max(v)) for v in positive)
        ax.set_ylim(10 ** np.floor(np.log10(lo)), 10 ** np.ceil(np.log10(max(hi, lo * 10))))
    ax.yaxis.set_major_locator(LogLocator(numticks=8))
    ax.yaxis.set_minor_locator(NullLocator())
    # plain "1e-08" labels: the default 10^k labels go through mathtext's parser (a tenth of the report)
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"1e{int(round(np.log10(v))):+03d}" if v > 0 else ""))
    ax.set_xlabel("s")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9, y=1.0)
    ax.grid(alpha=0.3)
    if series:
        ax.legend(fontsize=7, ncol=2)
    return _png(fig)
