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


def fig4_numbers(r: SimResult) -> dict[str, str]:
    """The numbers `fig4` shows (its title), as it shows them: what docgen writes beside the figure."""
    m = r.metrics
    return {
        "scenario": r.scenario.name,
        "horizon": horizon_text(r),
        "max |e_x| [mm]": f"{m['max_abs_ex_mm']:.2f}",
        "max |e_p| [bar]": f"{m['max_abs_ep_bar']:.3f}",
    }


def fig5_numbers(with_obs: SimResult, without: SimResult) -> dict[str, str]:
    """The numbers `fig5` shows (title and legend), as it shows them."""
    return {
        "with observer": with_obs.scenario.name,
        "without observer": without.scenario.name,
        "horizon": horizon_text(with_obs),
        "max |e_x| with observer [mm]": f"{with_obs.metrics['max_abs_ex_mm']:.2f}",
        "max |e_x| without observer [mm]": f"{without.metrics['max_abs_ex_mm']:.2f}",
    }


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
    n = fig4_numbers(r)
    fig.suptitle(
        f"{n['scenario']}: reference trajectories and tracking errors ({n['horizon']})\n"
        f"max |e_x| = {n['max |e_x| [mm]']} mm, max |e_p| = {n['max |e_p| [bar]']} bar"
    )
    for a in ax:
        a.grid(alpha=0.3)
    return _save(fig, path)


def fig5(with_obs: SimResult, without: SimResult, path: str | Path) -> Path:
    """Like the paper's Fig. 5: position error with and without the disturbance observer."""
    plt = _plt()
    n = fig5_numbers(with_obs, without)
    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot(
        without.t,
        without.ex_mm,
        lw=1,
        label=f"{n['without observer']}: without observer (max {n['max |e_x| without observer [mm]']} mm)",
    )
    ax.plot(
        with_obs.t,
        with_obs.ex_mm,
        lw=1,
        label=f"{n['with observer']}: with observer (max {n['max |e_x| with observer [mm]']} mm)",
    )
    ax.set_xlabel("t [s]")
    ax.set_ylabel("e_x [mm]")
    ax.set_title(
        f"Position error with ({n['with observer']}) and without ({n['without observer']}) disturbance "
        f"observer\n{n['horizon']}"
    )
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)
    return _save(fig, path)


def finding_figure(f: Finding, path: str | Path) -> Path:
    """Position error of every run of a study. A diverged run (chaotic errors, see
    `pm_axis.simulation.divergence`) is drawn only up to where it leaves the axis (the largest error of the
    runs that did not diverge), marked there and named as diverged in the legend; the axis fits the rest."""
    import numpy as np

    from .simulation import divergence

    plt = _plt()
    fig, ax = plt.subplots(figsize=(10, 4.5), layout="constrained")
    finite = [float(np.max(np.abs(r.ex_mm))) for r in f.runs.values() if not divergence(r.metrics) and len(r.ex_mm)]
    lim = 1.1 * max(finite) if finite and max(finite) > 0 else 20.0
    for label, r in f.runs.items():
        d = divergence(r.metrics)
        if not d:
            ax.plot(r.t, r.ex_mm, lw=0.8, label=f"{label}: max |e_x| {fmt_ex(r.metrics)}")
            continue
        out = np.flatnonzero(~(np.abs(r.ex_mm) <= lim))
        end = int(out[0]) if len(out) else len(r.ex_mm)
        (line,) = ax.plot(r.t[:end], r.ex_mm[:end], lw=0.8, ls="--", label=f"{label}: {d}")
        if end < len(r.ex_mm):
            ax.plot(r.t[end], np.clip(r.ex_mm[end], -lim, lim), "x", color=line.get_color(), ms=8)
    ax.set_ylim(-lim, lim)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("e_x [mm]")
    names = sorted({r.scenario.name for r in f.runs.values()})
    ax.set_title(f"{f.title} ({', '.join(names)}): position error\npaper: {f.paper}", fontsize=10)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, title="run", title_fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)
