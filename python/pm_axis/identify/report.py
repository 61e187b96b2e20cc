"""The identification report: for each fit, data against fitted model per experiment, and the residuals."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from .fit_result import FitResult

__all__ = ["draw_report"]

_MAX_TRACES = 6
_MAX_POINTS = 1500


def draw_report(fits: Mapping[str, FitResult], path: str | Path) -> None:
    """Write the report figure of ``fits`` (a `RigModel`'s, by name) to ``path`` (format from the suffix; needs
    matplotlib)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(fits), 2, figsize=(12, 3.2 * len(fits)), squeeze=False)
    for row, (name, fit) in enumerate(fits.items()):
        ax_d, ax_r = axes[row]
        for tr in fit.traces[:_MAX_TRACES]:
            step = max(1, len(tr.x) // _MAX_POINTS)
            sl = slice(None, None, step)
            (line,) = ax_d.plot(tr.x[sl], tr.data[sl], ".", ms=2, alpha=0.5, label=f"{tr.label} (data)")
            ax_d.plot(tr.x[sl], tr.model[sl], "-", lw=1, color=line.get_color())
            ax_r.plot(tr.x[sl], (tr.data - tr.model)[sl], ".", ms=2, alpha=0.5, color=line.get_color())
            ax_d.set_xlabel(tr.xlabel)
            ax_d.set_ylabel(tr.ylabel)
            ax_r.set_xlabel(tr.xlabel)
            ax_r.set_ylabel(f"residual ({tr.ylabel.split('(')[-1].rstrip(')')})")
        more = len(fit.traces) - _MAX_TRACES
        title = f"{name}: residual RMS {fit.rms:.3g} {fit.unit}, {fit.n_points} points"
        ax_d.set_title(title + (f" ({more} more experiments not drawn)" if more > 0 else ""), fontsize=9)
        ax_d.legend(fontsize=6, loc="best")
        ax_r.axhline(0.0, color="k", lw=0.5)
        ax_r.set_title(f"{name}: data - model", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
