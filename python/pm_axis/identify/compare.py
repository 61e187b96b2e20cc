"""Identified against true values: the truth of a scenario's plant and the accuracy measures of the fits
(force map error relative to the largest muscle force on the working range, volume error relative to the
volume), as the demo prints them and the tests check them."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..scenario import Scenario, as_scenario
from ..trajectory import PRESSURE_LIMITS, X_RANGE
from . import _model
from .fit_force_motion import force_difference
from .rig_model import RigModel

__all__ = [
    "truth_of",
    "force_map_error",
    "force_difference_error",
    "volume_error",
    "comparison",
    "format_table",
    "WORKING_RANGE",
]

#: Contraction (m) and absolute pressure (Pa) ranges on which the maps are compared.
WORKING_RANGE = (X_RANGE, PRESSURE_LIMITS)


def truth_of(scenario: Scenario | str | dict[str, Any]) -> dict[str, Any]:
    """The model keys of a scenario's plant, presets resolved to coefficients (``hysteresis`` its table, or None
    for a plant without)."""
    p = as_scenario(scenario)["plant"]
    pre = _model.PRESETS
    fr = p.get("friction") or {"coulomb": 0.0, "static": 0.0, "stribeck_velocity": 0.02, "viscous": 0.0}
    return {
        "force_map": _model.plant_force_map(p["force_map"]),
        "volume_map": _model.plant_volume_map(p.get("volume_map")),
        "mass": p["mass"],
        "valve": dict(p["valve"]),
        "supply_pressure": p["supply_pressure"],
        "friction": dict(fr),
        "polytropic_exponent": p.get("polytropic_exponent", pre["polytropic_exponent"]),
        "temperature": p.get("temperature", pre["temperature"]),
        "hysteresis": dict(p["hysteresis"]) if isinstance(p.get("hysteresis"), dict) else None,
    }


def _grid(n: int = 60) -> tuple[np.ndarray, np.ndarray]:
    (d0, d1), (p0, p1) = WORKING_RANGE
    dl, p = np.meshgrid(np.linspace(d0, d1, n), np.linspace(p0, p1, n))
    return dl.ravel(), p.ravel()


def force_map_error(fitted: dict[str, list[float]], true: dict[str, list[float]]) -> float:
    """Largest |F_fit - F_true| where F_true > 0 on the working range, relative to the largest true force."""
    dl, p = _grid()
    ft = _model.force(true["fbar"], true["f"], "l", dl, p)
    ff = _model.force(fitted["fbar"], fitted["f"], "l", dl, p)
    pos = ft > 0
    return float(np.max(np.abs(ff - ft)[pos]) / np.max(ft))


def force_difference_error(fitted: dict[str, list[float]], true: dict[str, list[float]], n: int = 30) -> float:
    """Largest |(F_l - F_r)_fit - (F_l - F_r)_true| of the unclipped maps on the working range (every position
    and each muscle's pressure on its own, an n^3 grid), relative to the largest true |F_l - F_r| there: the
    accuracy of what closed-loop motion determines (`fit_force_difference`)."""
    (x0, x1), (p0, p1) = WORKING_RANGE
    x, p_l, p_r = (a.ravel() for a in np.meshgrid(np.linspace(x0, x1, n), *(2 * [np.linspace(p0, p1, n)])))
    ft = force_difference(true, x, p_l, p_r)
    ff = force_difference(fitted, x, p_l, p_r)
    return float(np.max(np.abs(ff - ft)) / np.max(np.abs(ft)))


def volume_error(fitted: dict[str, Any], true: dict[str, Any]) -> float:
    """Largest |V_fit - V_true| / V_true on the working range."""
    dl, p = _grid()
    vt = _model.volume(true["a"], true["b0"], true["b1"], "l", dl, p)
    vf = _model.volume(fitted["a"], fitted["b0"], fitted["b1"], "l", dl, p)
    return float(np.max(np.abs(vf - vt) / vt))


def comparison(model: RigModel, truth: dict[str, Any]) -> list[tuple[str, float, float, float, str]]:
    """Rows (quantity, true, fitted, standard error, unit); the maps as their largest relative error. A model from
    motion alone has the force difference's error for the force map's, its fixed mass (no standard error) and
    no rows for the fits it lacks; a model with a hysteresis fit has its slip force and deflection (true 0 and
    nan for a plant without hysteresis)."""
    d = model.to_dict()
    se = model.std_errors()
    rows: list[tuple[str, float, float, float, str]] = []
    if model.from_motion:
        err = force_difference_error(d["force_map"], truth["force_map"])
        rows.append(("F_l - F_r error (of its max)", 0.0, err, float("nan"), ""))
    else:
        rows.append(
            (
                "force map error (of max force)",
                0.0,
                force_map_error(d["force_map"], truth["force_map"]),
                float("nan"),
                "",
            )
        )
    if "volume_map" in d:
        rows.append(("volume map error", 0.0, volume_error(d["volume_map"], truth["volume_map"]), float("nan"), ""))
    if model.from_motion:
        rows.append(("mass (fixed)", truth["mass"], d["mass"], float("nan"), "kg"))
    else:
        rows.append(("mass", truth["mass"], d["mass"], se["mass"]["mass"], "kg"))
    if "valve" in d:
        for k, u in (("sonic_conductance", "m^3/(s Pa)"), ("critical_ratio", ""), ("time_constant", "s")):
            rows.append((f"valve {k}", truth["valve"][k], d["valve"][k], se["valve"][k], u))
        rows.append(
            ("supply_pressure", truth["supply_pressure"], d["supply_pressure"], se["valve"]["supply_pressure"], "Pa")
        )
    for k, u in (("coulomb", "N"), ("static", "N"), ("stribeck_velocity", "m/s"), ("viscous", "N s/m")):
        rows.append((f"friction {k}", truth["friction"][k], d["friction"][k], se["friction"][k], u))
    if "hysteresis" in d:
        th = truth.get("hysteresis") or {"force": 0.0, "deflection": float("nan")}
        for k, u in (("force", "N"), ("deflection", "m")):
            rows.append((f"hysteresis {k}", th[k], d["hysteresis"][k], se["hysteresis"][k], u))
    return rows


def _is_error_row(name: str) -> bool:
    """The map-error rows of `comparison` (a relative error, shown in % with no truth or std error)."""
    return name.endswith("error") or "error (" in name


def _se(s: float) -> str:
    """A standard error for the tables; none (a fixed value) is blank."""
    return f"{s:.2g}" if np.isfinite(s) else ""


def format_table(rows: list[tuple[str, float, float, float, str]]) -> str:
    """A plain-text table of `comparison` rows."""
    out = [f"{'quantity':<32} {'true':>12} {'fitted':>12} {'std error':>10}  unit", "-" * 76]
    for name, t, f, s, u in rows:
        if _is_error_row(name):
            out.append(f"{name:<32} {'':>12} {f * 100:>11.3f}% {'':>10}")
        else:
            out.append(f"{name:<32} {t:>12.5g} {f:>12.5g} {_se(s):>10}  {u}")
    return "\n".join(out)


def format_markdown(rows: list[tuple[str, float, float, float, str]]) -> str:
    """`comparison` rows as a markdown table (the README's "Your own rig" section)."""
    out = ["| quantity | true | fitted | std error | unit |", "| --- | ---: | ---: | ---: | --- |"]
    for name, t, f, s, u in rows:
        if _is_error_row(name):
            out.append(f"| {name} | | {f * 100:.3f} % | | |")
        else:
            out.append(f"| {name} | {t:.5g} | {f:.5g} | {_se(s)} | {u} |")
    return "\n".join(out)


def closed_loop(model: RigModel, scenario: Scenario | str | dict[str, Any] = "rig") -> list[tuple[str, float, float]]:
    """The max position error (mm) of ``scenario`` (the one identified) and of the same scenario without the
    observer's compensation, each with the datasheet controller model and with ``model`` as
    ``[controller.model]``, every other setting the scenario's."""
    from ..simulation import simulate

    base = as_scenario(scenario)
    no_obs = base.replace(name=f"{base.name}_no_observer", controller={"observer": False})
    rows = []
    for sc in (base, no_obs):
        before = simulate(sc).metrics["max_abs_ex_mm"]
        after = simulate(sc.replace(controller={"model": model.to_dict()})).metrics["max_abs_ex_mm"]
        rows.append((sc.name, float(before), float(after)))
    return rows
