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

    @property
    def slug(self) -> str:
        """A file-name-friendly short name."""
        return "_".join(self.title.lower().replace("(", "").replace(")", "").split()[:2])

    def rows(self) -> list[dict[str, Any]]:
        return [
            {"case": k, **r.metrics, "diverged": diverged(r.metrics), "meets_rig_bounds": meets_rig_bounds(r.metrics)}
            for k, r in self.runs.items()
        ]


HORIZONS = (8, 10, 12, 15, 20, 30)

#: Steps beyond the paper's tuning on the rig, each adding to the previous one.
BEYOND: tuple[tuple[str, dict[str, Any]], ...] = (
    ("paper's settings", {}),
    ("+ inverse-model initialisation", {"initialisation": "inverse_model"}),
    ("+ 200 1/s pressure loops", {"initialisation": "inverse_model", "pressure_bandwidth": 200.0}),
    ("+ M = 10", {"initialisation": "inverse_model", "pressure_bandwidth": 200.0, "horizon": 10}),
)


def _cases(rig: Scenario) -> list[tuple[str, str, Scenario]]:
    cases: list[tuple[str, str, Scenario]] = [
        ("observer", "on", rig),
        ("observer", "off", Scenario.builtin("rig_no_observer")),
    ]
    cases += [("horizon", f"M = {m}", rig.replace(controller={"horizon": m})) for m in HORIZONS]
    cases += [("lukes", f"degree {d}", rig.replace(controller={"lukes_degree": d})) for d in (1, 3)]
    for ts, m, ref in DISCRETISATION_CASES:
        for disc in ("euler", "heun"):
            dc: dict[str, Any] = {"sample_time": ts * 1e-3, "horizon": m, "discretisation": disc}
            dc["pressure_reference"] = ref
            cases.append(("discretisation", _disc_label(disc, ts, m, ref), rig.replace(controller=dc)))
    for sigma in (80.0, 200.0, 400.0):
        inner: tuple[tuple[str, dict[str, Any]], ...] = (
            (f"M = 8, {sigma:g} 1/s", {"horizon": 8}),
            (f"points [5, 10], {sigma:g} 1/s", {"intermediate_points": [5, 10]}),
        )
        for label, c in inner:
            cases.append(("inner", label, rig.replace(controller={**c, "pressure_bandwidth": sigma})))
    cases += [("beyond", label, rig.replace(controller=c)) for label, c in BEYOND]
    return cases


#: (t_s in ms, M, pressure_reference) of the Euler/Heun comparison; T_P = 75 ms in the first three.
DISCRETISATION_CASES = ((5, 15, "ramp"), (25, 3, "ramp"), (25, 3, "hold"), (25, 4, "hold"))


def _disc_label(disc: str, ts: int, m: int, ref: str) -> str:
    return f"{disc}, t_s = {ts} ms, M = {m}, {ref}"


def findings(progress: Progress | None = _stderr) -> list[Finding]:
    """Measure the paper's findings on the `rig` scenario, and what lies beyond them."""
    cases = _cases(Scenario.builtin("rig"))
    runs: dict[str, dict[str, SimResult]] = {}
    for i, (study, label, sc) in enumerate(cases, 1):
        if progress:
            progress(f"[{i}/{len(cases)}] {study}: {label} ...")
        runs.setdefault(study, {})[label] = simulate(sc)

    def ex(study: str, label: str) -> float:
        return float(runs[study][label].metrics["max_abs_ex_mm"])

    def ok(study: str, test: Callable[[dict[str, Any]], bool]) -> str:
        return "; ".join(k for k, r in runs[study].items() if test(r.metrics)) or "none"

    obs_ratio = ex("observer", "off") / ex("observer", "on")
    d1, d3 = ex("lukes", "degree 1"), ex("lukes", "degree 3")
    disc = "; ".join(
        f"t_s = {ts} ms, M = {m}, {ref}: Euler {ex('discretisation', _disc_label('euler', ts, m, ref)):.3g} mm, "
        f"Heun {ex('discretisation', _disc_label('heun', ts, m, ref)):.3g} mm"
        for ts, m, ref in DISCRETISATION_CASES
    )
    first, last = BEYOND[0][0], BEYOND[-1][0]
    best = runs["beyond"][last].metrics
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
            runs["horizon"],
            f"stable: {ok('horizon', lambda m: not diverged(m))}; meeting the rig bounds: "
            f"{ok('horizon', meets_rig_bounds)}",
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
            runs["discretisation"],
            f"{disc}. With DESIGN's ramp of the desired pressures (u_1 toward u_2) both diverge at 25 ms; "
            "holding u_1 over the sample (pressure_reference = hold, what the NMPC model assumes) makes "
            "25 ms work, and there Heun beats Euler",
        ),
        Finding(
            "Inner-loop bandwidth (beyond the paper)",
            "not studied: the horizon limit and the intermediate error points (40) depend on the pressure loops",
            runs["inner"],
            f"meeting the rig bounds: {ok('inner', meets_rig_bounds)}; a short horizon and intermediate "
            "points need fast pressure loops",
        ),
        Finding(
            "Beyond the paper's tuning",
            "about 4 mm maximum position error on the rig",
            runs["beyond"],
            f"{first}: {ex('beyond', first):.3g} mm; {last}: {best['max_abs_ex_mm']:.3g} mm max, "
            f"{best['max_abs_ep_bar']:.3g} bar",
        ),
    ]
