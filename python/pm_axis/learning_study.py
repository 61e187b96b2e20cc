"""The study "learning the rig and compensating hysteresis (beyond the paper)" of `pm-axis findings`: the
controller with online learning (`[controller.learning]`, docs/learning.md) on the built-ins and on plants
it was not tuned on, run twice (the second run from the model the first learned), and the hysteresis
feedforward with a hysteresis fitted on virtual-rig data (`pm_axis.identify`)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from .analysis import Finding
from .identify._model import force, plant_force_map
from .scenario import Scenario
from .simulation import SimResult, simulate

__all__ = [
    "HELD_OUT",
    "OFFSET_CASES",
    "OFFSET_SWEEP",
    "offset_runs",
    "offsets_markdown",
    "TITLE",
    "force_difference_error",
    "learning_finding",
    "learning_runs",
    "two_runs",
]

TITLE = "Learning the rig and compensating hysteresis (beyond the paper)"
TRUE_MAP = "the plant's force map"

_MARTENS = plant_force_map("martens")


def _scaled(fm: Mapping[str, list[float]], k: float) -> dict[str, list[float]]:
    return {"fbar": [k * v for v in fm["fbar"]], "f": [k * v for v in fm["f"]]}


#: Plants unlike both presets, kept aside while the learning was tuned on `rig`, `rig_hard` and `nominal`
#: (each a `[plant]` table over `rig`'s).
HELD_OUT: dict[str, dict[str, Any]] = {
    "martens x0.95, 34 kg, more friction": {
        "force_map": _scaled(_MARTENS, 0.95),
        "mass": 34.0,
        "friction": {"coulomb": 25.0, "static": 32.0, "viscous": 80.0},
    },
    "martens x1.08, 26 kg, less friction, 40 N hysteresis": {
        "force_map": _scaled(_MARTENS, 1.08),
        "mass": 26.0,
        "friction": {"coulomb": 10.0, "static": 13.0, "viscous": 35.0},
        "hysteresis": {"force": 40.0},
    },
}

#: One-sided pressure-sensor offsets (a ``sensor_bias`` fault to the end of the run), with the supervisor
#: on: (label, scenario, channel, offset in Pa, start in s). A 10-bar transducer of 1 % reads up to 0.1 bar
#: off; 0.5 bar is 5 % of its span.
OFFSET_CASES: tuple[tuple[str, str, str, float, float], ...] = (
    ("rig, p_l reads +0.5 bar", "rig", "p_l", 0.5e5, 0.0),
    ("rig, p_r reads -0.2 bar", "rig", "p_r", -0.2e5, 0.0),
    ("rig, p_l reads +0.2 bar from 10 s", "rig", "p_l", 0.2e5, 10.0),
    ("rig_hard, p_r reads -0.2 bar", "rig_hard", "p_r", -0.2e5, 0.0),
    ("rig_hard, p_l reads -0.5 bar from 10 s", "rig_hard", "p_l", -0.5e5, 10.0),
)


#: The offset cases of docs/learning.md and tests/test_learning_offsets.py: (scenario, channel, offset Pa,
#: start s), one-sided offsets up to 0.5 bar on either sensor, from the start and appearing mid-run, on
#: both rigs (the study's and more).
OFFSET_SWEEP: tuple[tuple[str, str, float, float], ...] = tuple((n, c, v, t0) for _, n, c, v, t0 in OFFSET_CASES) + (
    ("rig", "p_r", 0.5e5, 10.0),
    ("rig", "p_l", -0.5e5, 10.0),
    ("rig", "p_l", -0.3e5, 0.0),
    ("rig", "p_r", 0.1e5, 0.0),
    ("rig_hard", "p_l", 0.5e5, 0.0),
    ("rig_hard", "p_l", -0.5e5, 0.0),
    ("rig_hard", "p_r", 0.5e5, 0.0),
    ("rig_hard", "p_r", -0.5e5, 10.0),
    ("rig_hard", "p_l", 0.2e5, 10.0),
    ("rig_hard", "p_r", -0.3e5, 10.0),
    ("rig_hard", "p_l", 0.1e5, 10.0),
)


def offsets_markdown() -> str:
    """The table of `OFFSET_SWEEP` (docs/learning.md): max |e_x| of the datasheet and the learning controller
    (supervisor on), their ratio, whether either reached the safe state, and the learned offset difference."""
    lines = [
        "| scenario | sensor reads | from | datasheet: max \\|e_x\\| (mm) | learning: max \\|e_x\\| (mm) | ratio | "
        "safe state (datasheet, learning) | learned b_l - b_r at the end (bar) |",
        "| --- | --- | ---: | ---: | ---: | ---: | --- | ---: |",
    ]
    for name, channel, value, start in OFFSET_SWEEP:
        ds, ln = offset_runs(name, channel, value, start)
        a, b = _ex(ds), _ex(ln)
        safe = ", ".join("yes" if r.metrics["safe_state_entered"] else "no" for r in (ds, ln))
        offset = ln.learning["pressure_offset"][-1]
        lines.append(
            f"| `{name}` | {channel} {value / 1e5:+.1f} bar | {start:g} s | {a:.3f} | {b:.3f} | {b / a:.2f} | {safe} | "
            f"{offset / 1e5:+.3f} |"
        )
    return "\n".join(lines) + "\n"


def offset_runs(name: str, channel: str, value: float, start: float) -> tuple[SimResult, SimResult]:
    """The datasheet controller and the learning one on ``name`` with the supervisor on and the pressure
    sensor ``channel`` reading ``value`` Pa off from ``start`` s to the end."""
    fault = {"kind": "sensor_bias", "channel": channel, "start": start, "end": 1e6, "value": value}
    sc = Scenario.builtin(name).replace(supervisor={"enabled": True}, faults=[fault])
    return simulate(sc), simulate(sc.replace(controller={"learning": {"enabled": True}}))


#: The hysteresis case: `rig_hard` with a slip force of 75 N.
HYSTERESIS_PLANT = {"hysteresis": {"force": 75.0}}

#: The working range over which the learned force difference is compared with the plant's.
WORKING_X = np.linspace(0.02, 0.29, 28)
WORKING_P = np.linspace(1.5e5, 6.5e5, 11)


def force_difference_error(model: Mapping[str, Any], plant: Mapping[str, Any]) -> float:
    """The largest |(F_l - F_r) of ``model`` - (F_l - F_r) of ``plant``| over the working range (x in
    [0.02, 0.29] m, both pressures in [1.5, 6.5] bar), relative to the plant's largest |F_l - F_r| there;
    ``model`` and ``plant`` are resolved model tables (``force_map`` a preset name or ``{fbar, f}``)."""
    x, pl, pr = (a.ravel() for a in np.meshgrid(WORKING_X, WORKING_P, WORKING_P, indexing="ij"))

    def net(m: Mapping[str, Any]) -> Any:
        fm = plant_force_map(m["force_map"])
        return force(fm["fbar"], fm["f"], "l", x, pl) - force(fm["fbar"], fm["f"], "r", x, pr)

    truth = net(plant)
    return float(np.max(np.abs(net(model) - truth)) / np.max(np.abs(truth)))


def two_runs(sc: Scenario) -> tuple[SimResult, SimResult]:
    """``sc`` with learning on, then again from the model the first run learned."""
    learn = sc.replace(controller={"learning": {"enabled": True}})
    first = simulate(learn)
    return first, simulate(learn.replace(controller={"model": first.learned_model()}))


def learning_runs(
    progress: Callable[[str], None] | None = None,
    hysteresis_model: Callable[[Scenario], dict[str, Any]] | None = None,
) -> tuple[dict[str, SimResult], dict[str, float]]:
    """Every run of the study by label, and the learned models' force-difference errors (relative) by
    label of the second run. ``hysteresis_model`` gives the controller's ``[controller.model] hysteresis``
    for a plant (default: `pm_axis.identify.fit_hysteresis_of` on virtual-rig data)."""
    runs: dict[str, SimResult] = {}
    errors: dict[str, float] = {}

    def say(msg: str) -> None:
        if progress:
            progress(msg)

    rig = Scenario.builtin("rig")
    truth = rig.resolved()["plant"]
    for preset in ("paper", "tuned"):
        say(f"learning: rig, {preset} ...")
        sc = rig.replace(controller={"preset": preset})
        runs[f"rig, {preset}: datasheet model"] = simulate(sc)
        runs[f"rig, {preset}: {TRUE_MAP}"] = simulate(sc.replace(controller={"model": {"force_map": "martens"}}))
        first, second = two_runs(sc)
        runs[f"rig, {preset}: learning, first run"] = first
        runs[f"rig, {preset}: learning, second run"] = second
        errors[f"rig, {preset}"] = force_difference_error(second.learned_model(), truth)
    for name in ("nominal", "rig_hard"):
        for preset in ("paper", "tuned"):
            say(f"learning: {name}, {preset} ...")
            sc = Scenario.builtin(name).replace(controller={"preset": preset})
            runs[f"{name}, {preset}: learning off"] = simulate(sc)
            learned = simulate(sc.replace(controller={"learning": {"enabled": True}}))
            runs[f"{name}, {preset}: learning, first run"] = learned
            errors[f"{name}, {preset}"] = force_difference_error(learned.learned_model(), sc.resolved()["plant"])
    for name, plant in HELD_OUT.items():
        say(f"learning: {name} ...")
        sc = rig.replace(plant=plant)
        runs[f"{name}: datasheet model"] = simulate(sc)
        _, second = two_runs(sc)
        runs[f"{name}: learning, second run"] = second
        errors[name] = force_difference_error(second.learned_model(), sc.resolved()["plant"])
    for label, name, channel, value, start in OFFSET_CASES:
        say(f"learning: {label} ...")
        ds, learn = offset_runs(name, channel, value, start)
        runs[f"{label}: datasheet model"] = ds
        runs[f"{label}: learning"] = learn
    hard = Scenario.builtin("rig_hard").replace(plant=HYSTERESIS_PLANT)
    if hysteresis_model is None:
        from .identify import fit_hysteresis_of

        def hysteresis_model(s: Scenario) -> dict[str, Any]:
            return fit_hysteresis_of(s)

    say("hysteresis: fitting rig_hard with 75 N on the virtual rig ...")
    fitted = hysteresis_model(hard)
    for preset in ("paper", "tuned"):
        say(f"hysteresis: rig_hard 75 N, {preset} ...")
        sc = hard.replace(controller={"preset": preset})
        runs[f"rig_hard 75 N hysteresis, {preset}: uncompensated"] = simulate(sc)
        runs[f"rig_hard 75 N hysteresis, {preset}: fitted hysteresis"] = simulate(
            sc.replace(controller={"model": {"hysteresis": fitted}})
        )
    return runs, errors


def _ex(r: SimResult) -> float:
    return float(r.metrics["max_abs_ex_mm"])


def learning_finding(
    progress: Callable[[str], None] | None = None,
    hysteresis_model: Callable[[Scenario], dict[str, Any]] | None = None,
) -> Finding:
    """The study as a `Finding`: its runs and a verdict with the ratios the runs show."""
    runs, err = learning_runs(progress, hysteresis_model)

    def ratio(a: str, b: str) -> str:
        return f"{_ex(runs[a]):.3g} mm ({_ex(runs[a]) / _ex(runs[b]):.2f}x of {_ex(runs[b]):.3g})"

    parts = []
    for preset in ("paper", "tuned"):
        parts.append(
            f"rig, {preset}: {_ex(runs[f'rig, {preset}: datasheet model']):.3g} mm with the datasheet model, "
            f"{_ex(runs[f'rig, {preset}: learning, first run']):.3g} mm learning, "
            f"{_ex(runs[f'rig, {preset}: learning, second run']):.3g} mm in the second run "
            f"(the plant's force map: {_ex(runs[f'rig, {preset}: {TRUE_MAP}']):.3g} mm); "
            f"learned F_l - F_r within {100 * err[f'rig, {preset}']:.2f} %"
        )
    for name in ("nominal", "rig_hard"):
        for preset in ("paper", "tuned"):
            off, on = runs[f"{name}, {preset}: learning off"], runs[f"{name}, {preset}: learning, first run"]
            parts.append(
                f"{name}, {preset}: {100 * (_ex(on) / _ex(off) - 1):+.1f} % learning (first run), learned F_l - F_r "
                f"within {100 * err[f'{name}, {preset}']:.2f} %"
            )
    for name in HELD_OUT:
        parts.append(f"{name}: {ratio(f'{name}: learning, second run', f'{name}: datasheet model')}")
    for label, *_ in OFFSET_CASES:
        safe = runs[f"{label}: learning"].metrics["safe_state_entered"]
        parts.append(
            f"{label} (supervisor on): {ratio(f'{label}: learning', f'{label}: datasheet model')} learning"
            + (", safe state" if safe else "")
        )
    for preset in ("paper", "tuned"):
        parts.append(
            f"rig_hard 75 N hysteresis, {preset}: "
            + ratio(
                f"rig_hard 75 N hysteresis, {preset}: fitted hysteresis",
                f"rig_hard 75 N hysteresis, {preset}: uncompensated",
            )
            + " with the fitted hysteresis"
        )
    return Finding(
        TITLE,
        "not studied: the controller's model is the datasheet's, identified once; hysteresis is not modelled",
        runs,
        "; ".join(parts),
    )
