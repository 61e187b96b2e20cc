"""A figure like the paper's Fig. 2: the gain-scheduled H2-optimal feedback law ``u_FB(p_Ml, x_S, v_S)`` of
the left muscle at ``v_S = 0.1 m/s``, and the share of its nonlinear terms over the operating range.

`feedback_law_grid` computes the data (numpy only; the law is evaluated in Rust); `plot_feedback_law`
draws it and needs matplotlib (the optional ``plot`` extra), imported only when called.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .lukes import pressure_feedback
from .trajectory import PRESSURE_LIMITS, X_RANGE

__all__ = ["FeedbackLawGrid", "feedback_law_grid", "nonlinear_share", "plot_feedback_law"]


@dataclass(frozen=True)
class FeedbackLawGrid:
    """The law on a grid: ``u_fb[i, j]`` at ``x_s[i]``, ``p[j]`` (W = R T0 mdot)."""

    p: NDArray[np.float64]
    x_s: NDArray[np.float64]
    v_s: float
    u_fb: NDArray[np.float64]
    u_linear: NDArray[np.float64]

    @property
    def u_nonlinear(self) -> NDArray[np.float64]:
        """The terms of degree 2 and above."""
        return self.u_fb - self.u_linear

    @property
    def nonlinear_share(self) -> NDArray[np.float64]:
        """``|u_FB - u_1 p| / |u_FB|`` pointwise (0 where ``u_FB = 0``)."""
        den = np.abs(self.u_fb)
        return np.divide(np.abs(self.u_nonlinear), den, out=np.zeros_like(den), where=den > 0)


def feedback_law_grid(
    v_s: float = 0.1,
    *,
    side: str = "left",
    n_p: int = 57,
    n_x: int = 55,
    lukes_degree: int = 3,
    pressure_bandwidth: float = 80.0,
    pressure_weights: tuple[float, float] | None = None,
) -> FeedbackLawGrid:
    """``u_FB`` over the operating range at velocity `v_s`: the default ``controller.pressure_limits``
    (``trajectory.PRESSURE_LIMITS``) and the stroke the moves may use (``trajectory.X_RANGE``)."""
    p = np.linspace(*PRESSURE_LIMITS, n_p)
    x = np.linspace(*X_RANGE, n_x)
    pp, xx = np.meshgrid(p, x)
    u, lin = pressure_feedback(
        pp,
        xx,
        v_s,
        side=side,
        lukes_degree=lukes_degree,
        pressure_bandwidth=pressure_bandwidth,
        pressure_weights=pressure_weights,
    )
    return FeedbackLawGrid(p=p, x_s=x, v_s=float(v_s), u_fb=u, u_linear=lin)


def nonlinear_share(
    velocities: NDArray[np.float64] | None = None, *, side: str = "left", lukes_degree: int = 3, **tuning: Any
) -> float:
    """Largest share ``|u_FB - u_1 p| / |u_FB|`` of the nonlinear terms over the operating range and the
    velocities `velocities` (default -0.3..0.3 m/s, the paper trajectory's range)."""
    vs = np.linspace(-0.3, 0.3, 13) if velocities is None else np.asarray(velocities, dtype=np.float64)
    return float(
        max(
            feedback_law_grid(float(v), side=side, lukes_degree=lukes_degree, **tuning).nonlinear_share.max()
            for v in vs
        )
    )


def plot_feedback_law(grid: FeedbackLawGrid | None = None, path: str | Path | None = None) -> Any:
    """Draws the law (3-D surface, kW) and the share of its nonlinear terms (contours, percent); saves the
    figure to `path` when given and returns the matplotlib figure."""
    try:
        import matplotlib

        if path is not None:
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("plotting needs matplotlib: pip install 'pm-axis[plot]'") from e

    g = feedback_law_grid() if grid is None else grid
    pp, xx = np.meshgrid(g.p / 1e5, g.x_s)
    fig = plt.figure(figsize=(11, 4.5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.plot_surface(pp, xx, g.u_fb / 1e3, cmap="viridis", linewidth=0, antialiased=True)
    ax.set_xlabel("p_Ml [bar]")
    ax.set_ylabel("x_S [m]")
    ax.set_zlabel("u_pl,FB [kW]")
    ax.set_title(f"u_FB(p_Ml, x_S), v_S = {g.v_s:g} m/s")
    ax2 = fig.add_subplot(1, 2, 2)
    cs = ax2.contourf(pp, xx, 100.0 * g.nonlinear_share, levels=20, cmap="magma")
    fig.colorbar(cs, ax=ax2, label="share of the nonlinear terms [%]")
    ax2.set_xlabel("p_Ml [bar]")
    ax2.set_ylabel("x_S [m]")
    ax2.set_title("|u_FB - u_1 p| / |u_FB|")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
