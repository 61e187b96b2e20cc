"""Tuning the controller settings by campaigns: a coordinate search over the horizon M (17), the pressure
loops (bandwidth sigma (15) of the scalar laws, or the coupled H2 law), the initialisation ((31) or
(41)-(43)), the discretisation (45), the observer pole (section 5.2) and the Gauss-Newton iterations
(29)-(30), minimising the worst max |e_x| over a training set of robustness cases.

The training set is the corners of the robustness grid (mass 20 and 45 kg, valve conductance x0.7 and
x1.3, friction x0.5 and x2) on ``rig`` and ``rig_hard``, with the sensor seeds of campaign seed
`TRAIN_SEED`. The search starts from the paper's settings and random ones, then moves one setting at a
time (`search`). A candidate is only accepted if the ``rig`` scenario itself still meets every rig bound.
The result is judged on held-out cases with the seeds of `HELD_OUT_SEED`: inner points of the training box
(`HELD_OUT`: mass 25 and 40 kg, valve x0.85 and x1.15, friction x0.7 and x1.4; interpolation), and points
outside it in every key (`OUTSIDE`: mass 15 and 50 kg, valve x0.6 and x1.4, friction x0.4 and x2.5;
extrapolation). The settings found ship as the controller preset ``tuned``
(`pm_axis.scenario.CONTROLLER_PRESETS`).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .analysis import RIG_BOUNDS
from .campaign import Campaign, run, run_one, worst_of
from .scenario import CONTROLLER_PRESETS, PRESET_KEYS, Scenario
from .simulation import mm_text

__all__ = ["HELD_OUT", "OUTSIDE", "SPACE", "TRAINING", "Search", "evaluate", "report", "search"]

#: The scenarios tuned on and judged on.
SCENARIOS: tuple[str, ...] = ("rig", "rig_hard")

#: The values searched for each setting of a preset.
SPACE: dict[str, list[Any]] = {
    "horizon": [6, 8, 10, 12, 15, 20],
    "pressure_bandwidth": [80.0, 150.0, 200.0, 300.0, 400.0],
    "pressure_law": [
        "scalar",
        {"mean_bandwidth": 80.0, "difference_bandwidth": 160.0},
        {"mean_bandwidth": 200.0, "difference_bandwidth": 400.0},
    ],
    "initialisation": ["shift", "inverse_model"],
    "discretisation": ["euler", "heun"],
    "observer_bandwidth": [30.0, 60.0, 120.0, 200.0],
    "iterations": [1, 2, 3],
}

#: The training plants (grid corners), the held-out ones inside their box (inner points) and outside it.
TRAINING: dict[str, list[Any]] = {
    "plant.mass": [20.0, 45.0],
    "plant.valve.sonic_conductance": ["x0.7", "x1.3"],
    "plant.friction": ["x0.5", "x2"],
}
HELD_OUT: dict[str, list[Any]] = {
    "plant.mass": [25.0, 40.0],
    "plant.valve.sonic_conductance": ["x0.85", "x1.15"],
    "plant.friction": ["x0.7", "x1.4"],
}
OUTSIDE: dict[str, list[Any]] = {
    "plant.mass": [15.0, 50.0],
    "plant.valve.sonic_conductance": ["x0.6", "x1.4"],
    "plant.friction": ["x0.4", "x2.5"],
}
TRAIN_SEED = 1
HELD_OUT_SEED = 2

Progress = Callable[[str], None]


def _base(scenario: str, settings: dict[str, Any]) -> Scenario:
    return Scenario.builtin(scenario).replace(controller={"preset": "paper", **copy.deepcopy(settings)})


def evaluate(
    settings: dict[str, Any],
    points: dict[str, list[Any]],
    seed: int,
    executor: Any = None,
    scenarios: Sequence[str] = SCENARIOS,
) -> dict[str, Any]:
    """The worst max |e_x| of ``settings`` over ``points`` on every scenario (infinite if a run diverged or
    failed), and its ``rig`` run's metrics with the rig bounds it fails."""
    worst: dict[str, float] = {}
    for s in scenarios:
        t = run(Campaign(_base(s, settings), grid=points, seed=seed), executor, progress=False).table
        worst[s] = worst_of(t)
    rig = run_one(0, _base("rig", settings).replace(record_interval=0.0).to_dict())
    fails = [k for k, b in RIG_BOUNDS.items() if k != "max_abs_ex_mm" and not rig[k] <= b]
    if rig["status"] != "ok":
        fails.append(rig["status"])
    return {"worst": max(worst.values()), "by_scenario": worst, "rig": rig, "rig_fails": fails}


def _cost(e: dict[str, Any]) -> float:
    return math.inf if e["rig_fails"] else float(e["worst"])


@dataclass
class Search:
    """A finished search: the settings found, their training cost, and every candidate tried."""

    settings: dict[str, Any]
    cost: float
    tried: list[tuple[dict[str, Any], float]] = field(default_factory=list)


def _random(rng: np.random.Generator) -> dict[str, Any]:
    return {k: copy.deepcopy(SPACE[k][int(rng.integers(len(SPACE[k])))]) for k in PRESET_KEYS}


def search(
    executor: Any = None, passes: int = 2, starts: int = 24, seed: int = 0, progress: Progress | None = None
) -> Search:
    """Search `SPACE`: the paper's settings and ``starts`` random settings (drawn from ``seed``), then
    coordinate passes from the best of them: each pass tries every value of every setting with the others
    held, and keeps what lowers the training cost (see the module doc)."""
    tried: list[tuple[dict[str, Any], float]] = []
    seen: dict[str, float] = {}

    def cost_of(cand: dict[str, Any]) -> float:
        sig = repr(sorted(cand.items()))
        if sig not in seen:
            seen[sig] = _cost(evaluate(cand, TRAINING, TRAIN_SEED, executor))
            tried.append((copy.deepcopy(cand), seen[sig]))
        return seen[sig]

    best = {k: copy.deepcopy(v) for k, v in CONTROLLER_PRESETS["paper"].items()}
    cost = cost_of(best)
    if progress:
        progress(f"paper settings: worst training max |e_x| {mm_text(cost)}")
    rng = np.random.default_rng(seed)
    for i in range(starts):
        cand = _random(rng)
        c = cost_of(cand)
        if c < cost:
            best, cost = cand, c
        if progress:
            progress(f"start {i + 1}/{starts}: {mm_text(c)} (best {mm_text(cost)})")
    for p in range(passes):
        changed = False
        for key in PRESET_KEYS:
            for value in SPACE[key]:
                cand = {**best, key: copy.deepcopy(value)}
                c = cost_of(cand)
                if c < cost:
                    best, cost, changed = cand, c, True
            if progress:
                progress(f"pass {p + 1}, {key}: best {best[key]!r}, worst training max |e_x| {mm_text(cost)}")
        if not changed:
            break
    return Search(best, cost, tried)


def report(settings: dict[str, dict[str, Any]], executor: Any = None) -> list[dict[str, Any]]:
    """For each named settings (``{"paper": {...}, "tuned": {...}}``): the metrics on each scenario, and the
    worst max |e_x| on the training cases and on the held-out cases inside and outside their box."""
    out = []
    for name, s in settings.items():
        row: dict[str, Any] = {"settings": name}
        for sc in SCENARIOS:
            row[sc] = run_one(0, _base(sc, s).replace(record_interval=0.0).to_dict())
            row[f"{sc}_no_observer"] = run_one(
                0, _base(sc, {**s, "observer": False}).replace(record_interval=0.0).to_dict()
            )
        row["training"] = evaluate(s, TRAINING, TRAIN_SEED, executor)["by_scenario"]
        row["held_out"] = evaluate(s, HELD_OUT, HELD_OUT_SEED, executor)["by_scenario"]
        row["outside"] = evaluate(s, OUTSIDE, HELD_OUT_SEED, executor)["by_scenario"]
        out.append(row)
    return out


def _mm(m: dict[str, Any] | float) -> str:
    if isinstance(m, dict):
        return "diverged" if m["status"] != "ok" else mm_text(m["max_abs_ex_mm"], unit="")
    return mm_text(m, unit="")


def settings_text(s: dict[str, Any]) -> str:
    """Settings as one line of TOML keys."""

    def v(x: Any) -> str:
        if isinstance(x, str):
            return f'"{x}"'
        if isinstance(x, dict):
            return "{" + ", ".join(f"{k} = {v(y)}" for k, y in x.items()) + "}"
        return f"{x:g}" if isinstance(x, float) else str(x)

    return ", ".join(f"{k} = {v(s[k])}" for k in PRESET_KEYS if k in s)


def _points_text(points: dict[str, list[Any]]) -> str:
    """``mass 20 and 45 kg, valve x0.7 and x1.3, friction x0.5 and x2`` of a grid of `TRAINING`'s keys."""
    names = {
        "plant.mass": ("mass", " kg"),
        "plant.valve.sonic_conductance": ("valve", ""),
        "plant.friction": ("friction", ""),
    }
    parts = []
    for k, values in points.items():
        name, unit = names[k]
        parts.append(f"{name} {' and '.join(v if isinstance(v, str) else f'{v:g}' for v in values)}{unit}")
    return ", ".join(parts)


def report_markdown(rows: list[dict[str, Any]]) -> str:
    """The README's table: each settings on every scenario (with and without observer), on the training and
    the held-out cases, beside the paper's figures."""
    from .analysis import PAPER

    header = ["metric", *(f"`{r['settings']}`" for r in rows), "paper's rig"]
    lines = ["| " + " | ".join(header) + " |", "| --- |" + " ---: |" * (len(header) - 1)]

    def add(label: str, cells: list[str], paper: str = "") -> None:
        lines.append("| " + " | ".join([label, *cells, paper]) + " |")

    for sc in SCENARIOS:
        add(f"`{sc}` max \\|e_x\\| [mm]", [_mm(r[sc]) for r in rows], f"~{PAPER['max_abs_ex_mm']:g}")
        add(
            f"`{sc}` without observer, max \\|e_x\\| [mm]",
            [_mm(r[f"{sc}_no_observer"]) for r in rows],
            f"~{PAPER['max_abs_ex_mm_no_observer']:g}",
        )
        for k, label, unit, fmt in (
            ("max_abs_ep_bar", "max \\|e_p\\|", "bar", "{:.4f}"),
            ("ss_abs_ex_mm", "steady \\|e_x\\|", "mm", "{:.4f}"),
            ("ss_abs_ep_bar", "steady \\|e_p\\|", "bar", "{:.5f}"),
        ):
            cells = ["-" if r[sc]["status"] != "ok" else fmt.format(r[sc][k]) for r in rows]
            paper = {
                "max_abs_ep_bar": f"~{PAPER['max_abs_ep_bar']:g}",
                "ss_abs_ep_bar": f"< {PAPER['ss_abs_ep_bar']:g}",
            }
            add(f"`{sc}` {label} [{unit}]", cells, paper.get(k, ""))
    for sc in SCENARIOS:
        add(f"training cases on `{sc}`, worst max \\|e_x\\| [mm]", [_mm(r["training"][sc]) for r in rows])
        add(f"held-out cases on `{sc}`, worst max \\|e_x\\| [mm]", [_mm(r["held_out"][sc]) for r in rows])
        add(
            f"held-out cases outside the training box on `{sc}`, worst max \\|e_x\\| [mm]",
            [_mm(r["outside"][sc]) for r in rows],
        )
    lines.append("")
    lines.append(
        f"Training cases: the corners of the robustness grid ({_points_text(TRAINING)}). Held-out cases: inside "
        f"their box ({_points_text(HELD_OUT)}), and outside it in every key ({_points_text(OUTSIDE)})."
    )
    lines.append("")
    for r in rows:
        s = CONTROLLER_PRESETS.get(r["settings"])
        if s is not None:
            lines.append(f"- `{r['settings']}`: {settings_text(s)}.")
    return "\n".join(lines)
