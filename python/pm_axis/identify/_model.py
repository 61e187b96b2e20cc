"""The model evaluations the fits use: thin, typed wrappers of the Rust kernels (force map (4), volume map (2),
friction, the muscles' Maxwell-slip force hysteresis, held-muscle pressure response (3) with the ISO 6358 valve).
No formula is written here."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _core

__all__ = [
    "PRESETS",
    "force",
    "volume",
    "friction",
    "hysteresis",
    "held_pressures",
    "plant_force_map",
    "plant_volume_map",
]

PRESETS: dict[str, Any] = _core.model_presets()
DL_MAX: float = PRESETS["dl_max"]
P_ATM: float = PRESETS["atmospheric_pressure"]


def _coeffs(c: ArrayLike) -> list[float]:
    return [float(v) for v in np.asarray(c, dtype=np.float64).ravel()]


def _f(a: ArrayLike) -> NDArray[np.float64]:
    return np.ascontiguousarray(a, dtype=np.float64).ravel()


def force(fbar: ArrayLike, f: ArrayLike, side: str, x: ArrayLike, p: ArrayLike) -> NDArray[np.float64]:
    """Unclipped force (4) of muscle ``side`` at carriage positions ``x`` and pressures ``p``."""
    x_, p_ = np.broadcast_arrays(_f(x), _f(p))
    return _core.force_map_eval(_coeffs(fbar), _coeffs(f), side, _f(x_), _f(p_))


def volume(a: ArrayLike, b0: float, b1: float, side: str, x: ArrayLike, p: ArrayLike) -> NDArray[np.float64]:
    """Volume (2) of muscle ``side`` at carriage positions ``x`` and pressures ``p``, m^3."""
    x_, p_ = np.broadcast_arrays(_f(x), _f(p))
    return _core.volume_eval(_coeffs(a), float(b0), float(b1), side, _f(x_), _f(p_))


def friction(
    coulomb: float, static: float, stribeck_velocity: float, viscous: float, v: ArrayLike
) -> NDArray[np.float64]:
    """Guideway friction force at velocities ``v``, N."""
    return _core.friction_eval(float(coulomb), float(static), float(stribeck_velocity), float(viscous), _f(v))


def hysteresis(
    force: float, deflection: float, elements: int, reference_pressure: float, dl: ArrayLike, p_gauge: ArrayLike
) -> NDArray[np.float64]:
    """The hysteresis force F_H (N) of a muscle along the contraction path ``dl`` (m) at the gauge pressures
    ``p_gauge`` (Pa): the plant's Maxwell-slip model, relaxed at ``dl[0]``, the sliders moved to each sample in
    turn."""
    d_, p_ = np.broadcast_arrays(_f(dl), _f(p_gauge))
    return _core.hysteresis_eval(
        float(force), float(deflection), int(elements), float(reference_pressure), _f(d_), _f(p_)
    )


def held_pressures(
    volume_map: dict[str, Any],
    valve: dict[str, float],
    supply_pressure: float,
    x: float,
    dt: float,
    commands: NDArray[np.float64],
    p0: tuple[float, float],
    polytropic_exponent: float = PRESETS["polytropic_exponent"],
    temperature: float = PRESETS["temperature"],
) -> NDArray[np.float64]:
    """Pressures (N+1, 2) of both muscles, carriage held at ``x``, for (N, 2) commands each held ``dt``."""
    return _core.held_pressure_response(
        list(volume_map["a"]),
        float(volume_map["b0"]),
        float(volume_map["b1"]),
        float(polytropic_exponent),
        float(temperature),
        float(valve["sonic_conductance"]),
        float(valve["critical_ratio"]),
        float(valve["time_constant"]),
        float(supply_pressure),
        float(x),
        float(dt),
        np.ascontiguousarray(commands, dtype=np.float64),
        (float(p0[0]), float(p0[1])),
    )


def plant_force_map(force_map: Any) -> dict[str, list[float]]:
    """The coefficients of a ``force_map`` value: a preset name or ``{fbar, f}``."""
    if isinstance(force_map, str):
        m = PRESETS["force_maps"][force_map]
        return {"fbar": list(m["fbar"]), "f": list(m["f"])}
    return {"fbar": list(force_map["fbar"]), "f": list(force_map["f"])}


def plant_volume_map(volume_map: Any) -> dict[str, Any]:
    """The coefficients of a ``volume_map`` value: ``"nominal"``, None or ``{a, b0, b1}``."""
    if volume_map is None or volume_map == "nominal":
        v = PRESETS["volume_map"]
        return {"a": list(v["a"]), "b0": v["b0"], "b1": v["b1"]}
    return {"a": list(volume_map["a"]), "b0": float(volume_map["b0"]), "b1": float(volume_map["b1"])}
