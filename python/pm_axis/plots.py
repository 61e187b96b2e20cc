"""Figures like the paper's (matplotlib, the optional extra ``pm-axis[plot]``; imported lazily)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from .analysis import fmt_ex
from .errors import PmAxisError

if TYPE_CHECKING:
    from .analysis import Finding
    from .simulation import SimResult


def _plt() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise PmAxisError("plots need matplotlib: pip install 'pm-axis[plot]'") from e
    return plt


def formats() -> dict[str, str]:
    """The figure formats matplotlib writes here: extension -> description."""
    _plt()
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    return dict(FigureCanvasAgg.get_supported_filetypes())


def horizon_text(r: SimResult) -> str:
    """``"M = 15, t_s = 5 ms, T_P = 75 ms"``: the run's own prediction horizon T_P = M t_s."""
    c = r.scenario.to_dict()["controller"]
    m, ts = int(c["horizon"]), float(c["sample_time"])
    return f"M = {m}, t_s = {ts * 1e3:g} ms, T_P = {m * ts * 1e3:g} ms"


def _save(fig: Any, path: str | Path) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=120, bbox_inches="tight")
    _plt().close(fig)
    return p


def fig4(r: SimResult, path: str | Path) -> Path:
    """Like the paper's Fig. 4: references and the tracking errors of position and mean pressure."""
    plt = _plt()
    fig, ax = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    ax[0].plot(r.t, r.x_ref * 1e3, "k--", lw=1, label="x_Sd")
    ax[0].plot(r.t, r.x * 1e3, lw=1, label="x_S")
    ax[0].set_ylabel("position [mm]")
    ax[0].legend(loc="upper right")
    ax[1].plot(r.t, r.p_mean_ref * 1e-5, "k--", lw=1, label="p_Md")
    ax[1].plot(r.t, 0.5 * (r.p_l + r.p_r) * 1e-5, lw=1, label="p_M")
    ax[1].set_ylabel("mean pressure [bar]")
    ax[1].legend(loc="upper right")
    ax[2].plot(r.t, r.ex_mm, lw=1)
    ax[2].set_ylabel("e_x [mm]")
    ax[3].plot(r.t, r.ep_bar, lw=1)
    ax[3].set_ylabel("e_p [bar]")
    ax[3].set_xlabel("t [s]")
    m = r.metrics
    fig.suptitle(
        f"{r.scenario.name}: reference trajectories and tracking errors ({horizon_text(r)})\n"
        f"max |e_x| = {m['max_abs_ex_mm']:.2f} mm, max |e_p| = {m['max_abs_ep_bar']:.3f} bar"
    )
    for a in ax:
        a.grid(alpha=0.3)
    return _save(fig, path)


def fig5(with_obs: SimResult, without: SimResult, path: str | Path) -> Path:
    """Like the paper's Fig. 5: position error with and without the disturbance observer."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot(
        without.t,
        without.ex_mm,
        lw=1,
        label=f"{without.scenario.name}: without observer (max {without.metrics['max_abs_ex_mm']:.2f} mm)",
    )
    ax.plot(
        with_obs.t,
        with_obs.ex_mm,
        lw=1,
        label=f"{with_obs.scenario.name}: with observer (max {with_obs.metrics['max_abs_ex_mm']:.2f} mm)",
    )
    ax.set_xlabel("t [s]")
    ax.set_ylabel("e_x [mm]")
    ax.set_title(
        f"Position error with ({with_obs.scenario.name}) and without ({without.scenario.name}) disturbance "
        f"observer\n{horizon_text(with_obs)}"
    )
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)
    return _save(fig, path)


def finding_figure(f: Finding, path: str | Path, clip_mm: float = 20.0) -> Path:
    """Position error of every run of a study, clipped to +-clip_mm so diverging runs stay readable."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for label, r in f.runs.items():
        ax.plot(r.t, r.ex_mm.clip(-clip_mm, clip_mm), lw=0.8, label=f"{label}: max {fmt_ex(r.metrics)}")
    ax.set_ylim(-clip_mm * 1.05, clip_mm * 1.05)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"e_x [mm] (clipped at +-{clip_mm:g})")
    names = sorted({r.scenario.name for r in f.runs.values()})
    ax.set_title(f"{f.title} ({', '.join(names)}): position error\npaper: {f.paper}")
    ax.legend(loc="upper right", fontsize=7)
    ax.grid(alpha=0.3)
    return _save(fig, path)
