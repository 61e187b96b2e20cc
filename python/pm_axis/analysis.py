"""The paper's experiment and findings, measured (paper §6, Figs. 4 and 5).

`reproduce()` runs every built-in scenario; `findings()` measures what the paper claims: the
observer's effect, the horizon (smaller horizons oscillate and finally go unstable, M = 15 works), Lukes
degree 1 versus 3, and Euler versus Heun with the horizon T_P = 75 ms held fixed. The metrics and the rule
of a diverged run are `pm_axis.simulation`'s (`METRICS`, `divergence`), named here too.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .scenario import BUILTIN_NAMES, Scenario
from .simulation import DIVERGED_MM, ERRORS_DOC, METRICS, TIMING_DOC, Metric, SimResult, diverged, divergence, simulate

__all__ = [
    "DIVERGED_MM",
    "ERRORS_DOC",
    "METRICS",
    "PAPER",
    "RIG_BOUNDS",
    "TIMING_DOC",
    "Finding",
    "Metric",
    "classify",
    "diverged",
    "divergence",
    "failed_bounds",
    "findings",
    "fmt_ex",
    "meets_rig_bounds",
    "reproduce",
]

#: The paper's figures (§6, §7): position error during moves, without observer, mean-pressure error,
#: steady-state pressure error.
PAPER = {"max_abs_ex_mm": 4.0, "max_abs_ex_mm_no_observer": 7.0, "max_abs_ep_bar": 0.12, "ss_abs_ep_bar": 0.02}

#: Bounds a `rig` run must meet: what the README and the findings call "the rig bounds".
RIG_BOUNDS = {"max_abs_ex_mm": 1.5, "max_abs_ep_bar": 0.05, "ss_abs_ex_mm": 0.1, "ss_abs_ep_bar": 0.02}

_UNITS = {m.name: m.unit for m in METRICS}
_BOUND_LABEL = {m.name: m.label for m in METRICS}

Progress = Callable[[str], None]


def _stderr(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def failed_bounds(m: dict[str, Any]) -> list[str]:
    """The bounds of `RIG_BOUNDS` a run fails, each as ``"max |e_p| 0.0519 > 0.05 bar"``."""
    out = []
    for k, bound in RIG_BOUNDS.items():
        if not m[k] <= bound:
            fmt = next(x.fmt for x in METRICS if x.name == k)
            out.append(f"{_BOUND_LABEL[k]} {fmt.format(m[k])} > {bound:g} {_UNITS[k]}")
    if m["end_stop_hit"]:
        out.append("end stop hit")
    return out


def meets_rig_bounds(m: dict[str, Any]) -> bool:
    """True if a run meets every bound of `RIG_BOUNDS`."""
    return not failed_bounds(m)


def fmt_ex(m: dict[str, Any], digits: int = 3) -> str:
    """The maximum position error of a run as text: ``"1.09 mm"`` (`digits` significant), or its divergence."""
    return divergence(m) or f"{m['max_abs_ex_mm']:#.{digits}g} mm"


def reproduce(progress: Progress | None = _stderr) -> dict[str, SimResult]:
    """Run every built-in scenario (`BUILTIN_NAMES`)."""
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
        """The whole title as a file name: ``"Euler versus Heun"`` -> ``"euler_versus_heun"``."""
        return re.sub(r"[^a-z0-9]+", "_", self.title.lower()).strip("_")

    def rows(self) -> list[dict[str, Any]]:
        return [
            {
                "case": k,
                **r.metrics,
                "diverged": diverged(r.metrics),
                "meets_rig_bounds": meets_rig_bounds(r.metrics),
                "failed_bounds": failed_bounds(r.metrics),
            }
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


def classify(runs: dict[str, SimResult]) -> str:
    """Which runs diverged, which fail a rig bound (and which), which meet every one."""
    div = [k for k, r in runs.items() if diverged(r.metrics)]
    fail = [
        f"{k} ({', '.join(failed_bounds(r.metrics))})"
        for k, r in runs.items()
        if not diverged(r.metrics) and not meets_rig_bounds(r.metrics)
    ]
    ok = [k for k, r in runs.items() if meets_rig_bounds(r.metrics)]
    parts = [
        ("diverged", div),
        ("outside the rig bounds", fail),
        ("meeting every rig bound", ok),
    ]
    return ". ".join(f"{what}: {'; '.join(ks)}" for what, ks in parts if ks)


def _compare(a_name: str, a: SimResult, b_name: str, b: SimResult) -> str:
    """``"Euler 1.09 mm, Heun 0.937 mm (Heun ahead)"`` from the two runs' data."""
    ma, mb = a.metrics, b.metrics
    text = f"{a_name} {fmt_ex(ma)}, {b_name} {fmt_ex(mb)}"
    if diverged(ma) or diverged(mb):
        return text
    return f"{text} ({b_name if mb['max_abs_ex_mm'] < ma['max_abs_ex_mm'] else a_name} ahead)"


def findings(progress: Progress | None = _stderr) -> list[Finding]:
    """Measure the paper's findings on the `rig` scenario, and what lies beyond them."""
    from .figures_lukes import nonlinear_share

    cases = _cases(Scenario.builtin("rig"))
    runs: dict[str, dict[str, SimResult]] = {}
    for i, (study, label, sc) in enumerate(cases, 1):
        if progress:
            progress(f"[{i}/{len(cases)}] {study}: {label} ...")
        runs.setdefault(study, {})[label] = simulate(sc)

    def m(study: str, label: str) -> dict[str, Any]:
        return runs[study][label].metrics

    on, off = m("observer", "on"), m("observer", "off")
    if diverged(on) or diverged(off):
        observer = f"with the observer {fmt_ex(on)}, without {fmt_ex(off)}"
    else:
        observer = (
            f"without the observer the maximum position error is "
            f"{off['max_abs_ex_mm'] / on['max_abs_ex_mm']:.1f}x larger ({fmt_ex(off)} vs {fmt_ex(on)})"
        )
    d1, d3 = m("lukes", "degree 1"), m("lukes", "degree 3")
    lukes = f"degree 1: {fmt_ex(d1, 4)}, degree 3: {fmt_ex(d3, 4)}"
    if not (diverged(d1) or diverged(d3)):
        diff = abs(d1["max_abs_ex_mm"] - d3["max_abs_ex_mm"]) / d3["max_abs_ex_mm"] * 100
        lukes += f" (difference {diff:.2f} %)"
    share = nonlinear_share(velocities=np.array([0.1])) * 100
    lukes += f"; the nonlinear terms are at most {share:.2f} % of u_FB over the operating range at v_S = 0.1 m/s"
    disc = "; ".join(
        f"t_s = {ts} ms, M = {mm} (T_P = {ts * mm} ms), {ref}: "
        + _compare(
            "Euler",
            runs["discretisation"][_disc_label("euler", ts, mm, ref)],
            "Heun",
            runs["discretisation"][_disc_label("heun", ts, mm, ref)],
        )
        for ts, mm, ref in DISCRETISATION_CASES
    )
    steps = " -> ".join(f"{label}: {fmt_ex(m('beyond', label))}" for label, _ in BEYOND)
    last = m("beyond", BEYOND[-1][0])
    return [
        Finding(
            "Disturbance observer",
            "without it the maximum position error grows from 4 mm to 7 mm",
            runs["observer"],
            observer,
        ),
        Finding(
            "Prediction horizon (t_s = 5 ms)",
            "smaller horizons oscillate and finally go unstable; M = 15 works",
            runs["horizon"],
            classify(runs["horizon"]),
        ),
        Finding("Lukes degree", "the linear part of the feedback law dominates", runs["lukes"], lukes),
        Finding(
            "Euler versus Heun",
            "no gain from Heun at t_s = 5 ms; it pays off only for long samples (> 20 ms)",
            runs["discretisation"],
            f"{disc}. ramp: the desired pressures run from u_1 toward u_2 over a sample; hold: u_1 is held "
            "over the sample, as the NMPC model assumes",
        ),
        Finding(
            "Inner-loop bandwidth (beyond the paper)",
            "not studied: the horizon limit and the intermediate error points (40) depend on the pressure loops",
            runs["inner"],
            classify(runs["inner"]),
        ),
        Finding(
            "Beyond the paper's tuning",
            "about 4 mm maximum position error on the rig",
            runs["beyond"],
            f"{steps}, with max |e_p| {last['max_abs_ep_bar']:.3g} bar. {classify(runs['beyond'])}",
        ),
    ]
