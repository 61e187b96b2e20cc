"""The robustness campaign: the paper's controller and the ``tuned`` preset on ``rig`` and ``rig_hard`` over
carriage mass 20 to 45 kg, valve sonic conductance +-30 % and guideway friction 0.5x to 2x (the friction
(5) of the scenario, every member scaled), with and without the observer (section 5.2).

The controller's model stays the scenario's (mass 30 kg, the datasheet valve): the grid moves the truth
plant away from it, as a heavier load or a worn valve would.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .analysis import PAPER
from .campaign import Campaign, CampaignResult, factor_column, run, worst_of, worst_table
from .scenario import Scenario

__all__ = [
    "CORNERS",
    "GRID",
    "PRESETS",
    "SCENARIOS",
    "campaign",
    "markdown",
    "figure",
    "figure_numbers",
    "off_corners",
    "robustness",
]

#: The scenarios of the campaign.
SCENARIOS: tuple[str, ...] = ("rig", "rig_hard")

#: The controller presets compared.
PRESETS = ("paper", "tuned")

#: The plant grid (the observer and the preset are grid keys too, see `campaign`).
GRID: dict[str, list[Any]] = {
    "plant.mass": [20.0, 25.0, 30.0, 35.0, 40.0, 45.0],
    "plant.valve.sonic_conductance": ["x0.7", "x1", "x1.3"],
    "plant.friction": ["x0.5", "x1", "x2"],
}

#: The table columns of the grid (the scaled keys' columns hold their factors).
COLUMNS = ["plant.mass", factor_column("plant.valve.sonic_conductance"), factor_column("plant.friction")]
#: The grid's corners by column: the extremes of each key (the factors as numbers); they are the training
#: cases of `pm_axis.tune`, which found the ``tuned`` preset.
CORNERS = {
    c: (min(vals), max(vals))
    for c, vals in ((c, [float(str(v).lstrip("x")) for v in GRID[k]]) for c, k in zip(COLUMNS, GRID, strict=True))
}
#: The grid point of the scenario itself (by column).
NOMINAL = dict(zip(COLUMNS, (30.0, 1.0, 1.0), strict=True))

_SEED = 2026


def campaign(scenario: str, presets: Sequence[str] = PRESETS) -> Campaign:
    """The campaign of one scenario: `GRID` x observer on/off x ``presets``, every run with the scenario's
    own sensor seed (so that its grid point is the scenario's run)."""
    sc = Scenario.builtin(scenario)
    grid: dict[str, list[Any]] = {
        "controller.preset": list(presets),
        "controller.observer": [True, False],
        **GRID,
        "sensors.seed": [sc.to_dict()["sensors"]["seed"]],
    }
    return Campaign(sc, grid=grid, seed=_SEED, name=f"robustness {scenario}")


def robustness(
    scenarios: Sequence[str] = SCENARIOS, executor: Any = None, progress: bool = True
) -> dict[str, CampaignResult]:
    """Run the campaign of every scenario."""
    return {s: run(campaign(s), executor, progress) for s in scenarios}


def _rows(t: Any, preset: str, observer: bool) -> Any:
    return t[(t["controller.preset"] == preset) & (t["controller.observer"] == observer)]


def _nominal(rows: Any) -> Any:
    sel = rows
    for k, v in NOMINAL.items():
        sel = sel[sel[k] == v]
    return sel.iloc[0]


def off_corners(rows: Any) -> Any:
    """The rows of ``rows`` not at a corner of the grid (`CORNERS`): the cases ``tuned`` was not tuned on."""
    at = None
    for c, ends in CORNERS.items():
        on = rows[c].isin(ends)
        at = on if at is None else at & on
    return rows if at is None else rows[~at]


def _mm(v: float, status: str = "ok") -> str:
    if status != "ok" or not math.isfinite(v):
        return "diverged" if status in ("ok", "diverged", "end_stop") else status
    return f"{v:.2f}"


def worse_points(t: Any, metric: str = "max_abs_ex_mm") -> list[str]:
    """The grid points (observer included) where ``tuned`` has a larger ``metric`` than ``paper``."""
    keys = ["controller.observer", *COLUMNS]
    p = _key_index(t[t["controller.preset"] == "paper"], keys)
    q = _key_index(t[t["controller.preset"] == "tuned"], keys)
    out = []
    for k, a in p.items():
        b = q.get(k)
        if b is None:
            continue
        ea = a[metric] if a["status"] == "ok" else math.inf
        eb = b[metric] if b["status"] == "ok" else math.inf
        if eb > ea:
            obs = "observer" if k[0] else "no observer"
            out.append(f"{obs}, {k[1]:g} kg, valve x{k[2]:g}, friction x{k[3]:g}: {_mm(eb)} vs {_mm(ea)}")
    return out


def _key_index(t: Any, keys: list[str]) -> dict[tuple[Any, ...], Any]:
    return {tuple(r[k] for k in keys): r for _, r in t.iterrows()}


def markdown(results: dict[str, CampaignResult]) -> str:
    """The robustness tables of docs/robustness.md: the scenario's own point and the worst over the grid, for each
    preset with and without the observer, beside the paper's figures; then where ``tuned`` is worse."""
    header = "| scenario | controller | observer | max \\|e_x\\| at the scenario [mm] | worst over the grid [mm] | "
    header += "worst off the grid's corners [mm] | median over the grid [mm] | paper's rig [mm] |"
    lines = [header, "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: |"]
    for name, r in results.items():
        t = r.table
        for preset in PRESETS:
            for observer in (True, False):
                rows = _rows(t, preset, observer)
                if rows.empty:
                    continue
                nom = _nominal(rows)
                ok = rows[rows["status"] == "ok"]
                median = float(ok["max_abs_ex_mm"].median()) if len(ok) else math.nan
                paper = PAPER["max_abs_ex_mm"] if observer else PAPER["max_abs_ex_mm_no_observer"]
                cells = [
                    f"`{name}`",
                    preset,
                    "on" if observer else "off",
                    _mm(float(nom["max_abs_ex_mm"]), str(nom["status"])),
                    _mm(worst_of(rows)),
                    _mm(worst_of(off_corners(rows))),
                    _mm(median),
                    f"~{paper:g}",
                ]
                lines.append("| " + " | ".join(cells) + " |")
    n = len(next(iter(results.values())).table) // (2 * len(PRESETS)) if results else 0
    lines.append("")
    lines.append(
        f"The grid: {n} plants per scenario (mass {', '.join(f'{m:g}' for m in GRID['plant.mass'])} kg; valve "
        "conductance x0.7, x1, x1.3; friction x0.5, x1, x2), each with and without the observer; a diverged run "
        "makes the worst case diverged. The worst over the grid includes its 8 corners (mass 20 and 45 kg, valve "
        "x0.7 and x1.3, friction x0.5 and x2), which are the training cases `tuned` was tuned on (`pm-axis tune`); "
        "the worst off the corners leaves them out."
    )
    for name, r in results.items():
        worse = worse_points(r.table)
        total = len(r.table) // len(PRESETS)
        if not worse:
            lines.append(
                f"- `{name}`: `tuned`'s max \\|e_x\\| is at most `paper`'s at every one of the {total} points."
            )
        else:
            lines.append(
                f"- `{name}`: `tuned`'s max \\|e_x\\| is larger than `paper`'s at {len(worse)} of {total} points:"
            )
            lines.extend(f"  - {w}" for w in worse)
        ep = worse_points(r.table, "max_abs_ep_bar")
        if ep:
            t = r.table
            wp = worst_of(_preset_rows(t, "paper"), "max_abs_ep_bar")
            wt = worst_of(_preset_rows(t, "tuned"), "max_abs_ep_bar")
            lines.append(
                f"- `{name}`: `tuned`'s max \\|e_p\\| (mean pressure) is larger than `paper`'s at {len(ep)} of "
                f"{total} points (worst over the grid {_bar(wt)} vs {_bar(wp)} bar)."
            )
    return "\n".join(lines)


def _preset_rows(t: Any, preset: str) -> Any:
    return t[t["controller.preset"] == preset]


def _bar(v: float) -> str:
    return f"{v:.4f}" if math.isfinite(v) else "diverged"


def _panels(results: dict[str, CampaignResult]) -> list[tuple[str, str, Any]]:
    """(scenario, panel title, worst table over mass and valve conductance) of every panel of `figure`."""
    return [
        (
            name,
            f"{name}, {preset}, observer {'on' if observer else 'off'}",
            worst_table(_rows(r.table, preset, observer), "plant.mass", "plant.valve.sonic_conductance"),
        )
        for name, r in results.items()
        for preset in PRESETS
        for observer in (True, False)
    ]


def _g(v: Any) -> str:
    return f"{v:g}" if isinstance(v, int | float) else str(v)


def figure_numbers(results: dict[str, CampaignResult]) -> dict[str, Any]:
    """The numbers `figure` shows, as its cells show them (mm, two decimals; ``div``: a run diverged or
    failed): what docgen writes beside the figure."""
    out: dict[str, Any] = {}
    for _, title, w in _panels(results):
        v = w.to_numpy(dtype=float)
        out[title] = {
            f"valve conductance x{_g(y)}": {
                f"{_g(x)} kg": f"{c:.2f}" if math.isfinite(c) else "div" for x, c in zip(w.columns, row, strict=True)
            }
            for y, row in zip(w.index, v, strict=True)
        }
    return out


def figure(results: dict[str, CampaignResult], path: str | Path) -> Path:
    """One heatmap per scenario, preset and observer setting: the max |e_x| over mass and valve conductance,
    the worst over the friction factors."""
    from .plots_campaign import _pyplot, heatmap

    plt = _pyplot()
    combos = [(p, o) for p in PRESETS for o in (True, False)]
    fig, axes = plt.subplots(
        len(results), len(combos), figsize=(4.2 * len(combos), 3.4 * len(results)), squeeze=False, layout="constrained"
    )
    panels = iter(_panels(results))
    for i, r in enumerate(results.values()):
        ok = r.table.loc[r.table["status"] == "ok", "max_abs_ex_mm"]
        limits = (float(ok.min()), float(ok.max())) if len(ok) else None
        for j in range(len(combos)):
            _, title, worst = next(panels)
            heatmap(
                worst,
                "plant.mass [kg]",
                "valve conductance factor",
                "max_abs_ex_mm",
                ax=axes[i][j],
                title=title,
                limits=limits,
            )
    fig.suptitle(
        "max |e_x| [mm] over the robustness grid, worst over friction "
        f"{', '.join(GRID['plant.friction'])} (log colour scale per row)"
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
