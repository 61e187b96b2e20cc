"""The paper's experiment and findings, measured (paper §6, Figs. 4 and 5).

`reproduce()` runs the three built-in scenarios; `findings()` measures what the paper claims: the
observer's effect, the horizon (smaller horizons oscillate and finally go unstable, M = 15 works), Lukes
degree 1 versus 3, and Euler versus Heun with the horizon T_P = 75 ms held fixed.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .scenario import BUILTIN_NAMES, Scenario
from .simulation import SimResult, simulate

__all__ = ["PAPER", "RIG_BOUNDS", "Finding", "reproduce", "findings", "diverged", "meets_rig_bounds"]

#: The paper's figures (§6, §7): position error during moves, without observer, mean-pressure error,
#: steady-state pressure error.
PAPER = {"max_abs_ex_mm": 4.0, "max_abs_ex_mm_no_observer": 7.0, "max_abs_ep_bar": 0.12, "ss_abs_ep_bar": 0.02}

#: Bounds a `rig` run must meet (issue 5 acceptance).
RIG_BOUNDS = {"max_abs_ex_mm": 1.5, "max_abs_ep_bar": 0.05, "ss_abs_ex_mm": 0.1, "ss_abs_ep_bar": 0.02}

#: A run whose position error exceeds this is flagged as diverged, mm.
DIVERGED_MM = 50.0

Progress = Callable[[str], None]


def _stderr(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def diverged(m: dict[str, Any]) -> bool:
    """True for a run that went unstable: huge or non-finite error, or an end stop hit."""
    e = m["max_abs_ex_mm"]
    return bool(m["end_stop_hit"]) or not (e == e) or e > DIVERGED_MM


def meets_rig_bounds(m: dict[str, Any]) -> bool:
    """True if a run meets every bound of `RIG_BOUNDS`."""
    return all(m[k] <= v for k, v in RIG_BOUNDS.items()) and not m["end_stop_hit"]


def reproduce(progress: Progress | None = _stderr) -> dict[str, SimResult]:
    """Run the three built-in scenarios."""
    out = {}
    for i, name in enumerate(BUILTIN_NAMES, 1):
        if progress:
            progress(f"[{i}/{len(BUILTIN_NAMES)}] simulating {name} ...")
        out[name] = simulate(Scenario.builtin(name))
    return out


@dataclass
class Finding:
    """One study: runs with a label each, and what the paper says."""

    title: str
    paper: str
    runs: dict[str, SimResult]
    verdict: str

    def rows(self) -> list[dict[str, Any]]:
        return [
            {"case": k, **r.metrics, "diverged": diverged(r.metrics), "meets_rig_bounds": meets_rig_bounds(r.metrics)}
            for k, r in self.runs.items()
        ]


HORIZONS = (8, 10, 12, 15, 20, 30)


def findings(progress: Progress | None = _stderr) -> list[Finding]:
    """Measure the paper's findings on the `rig` scenario."""
    rig = Scenario.builtin("rig")
    cases: list[tuple[str, str, Scenario]] = [
        ("observer", "on", rig),
        ("observer", "off", Scenario.builtin("rig_no_observer")),
    ]
    cases += [("horizon", f"M = {m}", rig.replace(controller={"horizon": m})) for m in HORIZONS]
    cases += [("lukes", f"degree {d}", rig.replace(controller={"lukes_degree": d})) for d in (1, 3)]
    for ts, m in ((5e-3, 15), (25e-3, 3), (25e-3, 4)):
        for disc in ("euler", "heun"):
            label = f"{disc}, t_s = {ts * 1e3:g} ms, M = {m}"
            cases.append(
                (
                    "discretisation",
                    label,
                    rig.replace(controller={"sample_time": ts, "horizon": m, "discretisation": disc}),
                )
            )
    runs: dict[str, dict[str, SimResult]] = {}
    for i, (study, label, sc) in enumerate(cases, 1):
        if progress:
            progress(f"[{i}/{len(cases)}] {study}: {label} ...")
        runs.setdefault(study, {})[label] = simulate(sc)

    def ex(study: str, label: str) -> float:
        return float(runs[study][label].metrics["max_abs_ex_mm"])

    obs_ratio = ex("observer", "off") / ex("observer", "on")
    hz = runs["horizon"]
    stable = [k for k, r in hz.items() if not diverged(r.metrics)]
    meets = [k for k, r in hz.items() if meets_rig_bounds(r.metrics)]
    d1, d3 = ex("lukes", "degree 1"), ex("lukes", "degree 3")
    disc = runs["discretisation"]

    def disc_line(ts: int, m: int) -> str:
        e = ex("discretisation", f"euler, t_s = {ts} ms, M = {m}")
        h = ex("discretisation", f"heun, t_s = {ts} ms, M = {m}")
        return f"t_s = {ts} ms, M = {m}: Euler {e:.3g} mm, Heun {h:.3g} mm"

    return [
        Finding(
            "Disturbance observer",
            "without it the maximum position error grows from 4 mm to 7 mm",
            runs["observer"],
            f"without the observer the maximum position error is {obs_ratio:.1f}x larger "
            f"({ex('observer', 'off'):.2f} mm vs {ex('observer', 'on'):.2f} mm)",
        ),
        Finding(
            "Prediction horizon (t_s = 5 ms)",
            "smaller horizons oscillate and finally go unstable; M = 15 works",
            hz,
            f"stable: {', '.join(stable) or 'none'}; meeting the rig bounds: {', '.join(meets) or 'none'}",
        ),
        Finding(
            "Lukes degree",
            "the linear part of the feedback law dominates",
            runs["lukes"],
            f"degree 1: {d1:.4g} mm, degree 3: {d3:.4g} mm (difference {abs(d1 - d3) / d3 * 100:.2f} %)",
        ),
        Finding(
            "Euler versus Heun",
            "no gain from Heun at t_s = 5 ms; it pays off only for long samples (> 20 ms)",
            disc,
            "; ".join(disc_line(ts, m) for ts, m in ((5, 15), (25, 3), (25, 4))),
        ),
    ]
