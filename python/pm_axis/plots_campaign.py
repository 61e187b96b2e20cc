"""Figures of campaign tables (matplotlib, the ``plot`` extra): a heatmap of a metric over two grid keys
(the worst case over the other keys) and a metric against a key, one series per value of a third."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from .simulation import METRICS

_LABEL = {m.name: f"{m.label} [{m.unit}]" if m.unit else m.label for m in METRICS}


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _fmt(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def heatmap(
    worst: Any,
    x: str,
    y: str,
    metric: str,
    path: str | Path | None = None,
    ax: Any = None,
    title: str = "",
    limits: tuple[float, float] | None = None,
) -> Any:
    """Draw ``worst`` (a DataFrame: rows = values of ``y``, columns = values of ``x``); a cell that is
    infinite (a run diverged or failed) is drawn dark and labelled ``div``. With ``limits`` (lo, hi > 0)
    the colours are on that logarithmic scale (to compare several heatmaps), else linear from 0."""
    import numpy as np
    from matplotlib.colors import LogNorm, Normalize

    plt = _pyplot()
    fig = None
    if ax is None:
        fig, ax = plt.subplots(figsize=(5.2, 4.0), constrained_layout=True)
    v = worst.to_numpy(dtype=float)
    finite = np.isfinite(v)
    top = float(v[finite].max()) if finite.any() else 1.0
    shown = np.where(finite, v, np.nan)
    cmap = plt.get_cmap("viridis").with_extremes(bad="#400000")
    norm = LogNorm(*limits) if limits else Normalize(0.0, top)
    im = ax.imshow(shown, origin="lower", aspect="auto", cmap=cmap, norm=norm)
    ax.set_xticks(range(v.shape[1]), [_fmt(c) for c in worst.columns])
    ax.set_yticks(range(v.shape[0]), [_fmt(r) for r in worst.index])
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    for i in range(v.shape[0]):
        for j in range(v.shape[1]):
            text = f"{v[i, j]:.2f}" if math.isfinite(v[i, j]) else "div"
            dark = not finite[i, j] or float(norm(v[i, j])) < 0.6
            ax.text(j, i, text, ha="center", va="center", color="w" if dark else "k")
    (fig or ax.figure).colorbar(im, ax=ax, label=f"worst {_LABEL.get(metric, metric)}")
    ax.set_title(title or f"worst {_LABEL.get(metric, metric)} per ({x}, {y}), over every other key", fontsize=10)
    if path is not None and fig is not None:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig or ax.figure


def scatter(table: Any, x: str, y: str, hue: str | None, path: str | Path | None = None, ax: Any = None) -> Any:
    """``y`` against ``x`` (runs that did not finish are left out), one marker series per value of ``hue``."""
    plt = _pyplot()
    fig = None
    if ax is None:
        fig, ax = plt.subplots(figsize=(5.5, 3.8), constrained_layout=True)
    t = table[table["status"] == "ok"]
    groups = [(None, t)] if hue is None else list(t.groupby(hue, sort=True))
    for value, g in groups:
        g = g.sort_values(x)
        ax.plot(g[x], g[y], "o", ms=4, alpha=0.8, label=None if hue is None else f"{hue} = {_fmt(value)}")
    ax.set_xlabel(x)
    ax.set_ylabel(_LABEL.get(y, y))
    ax.grid(alpha=0.3)
    ax.set_title(f"{_LABEL.get(y, y)} against {x}" + (f", by {hue}" if hue else ""), fontsize=10)
    if hue is not None:
        ax.legend(fontsize=8)
    if path is not None and fig is not None:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig or ax.figure
