"""`identify_rig`: every fit in the order they depend on each other, giving a `RigModel`: the model keys of a
scenario's ``[plant]`` (and of the controller's model): force map (4), volume map (2), mass (5), valve,
supply pressure, friction, polytropic exponent and temperature of (3).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import InvalidInput
from ..scenario import Scenario
from . import _model
from .fit_force import fit_force_map, force_map_of
from .fit_motion import fit_friction, fit_mass, friction_of
from .fit_result import FitResult
from .fit_valve import fit_valve, valve_of
from .fit_volume import DATASHEET_VOLUME, fit_volume_map, volume_map_of
from .rigdata import RigData

__all__ = ["RigModel", "identify_rig", "as_plant", "MODEL_KEYS", "PASS_THROUGH"]

MODEL_KEYS = (
    "force_map",
    "volume_map",
    "mass",
    "valve",
    "supply_pressure",
    "friction",
    "polytropic_exponent",
    "temperature",
)
#: Model keys a scenario's `[plant]` may not take yet; `as_plant` drops them only if the scenario refuses them.
PASS_THROUGH = ("volume_map", "polytropic_exponent", "temperature")


@dataclass
class RigModel:
    """An identified rig: one `FitResult` per fit, and the fixed gas parameters."""

    force_map: FitResult
    volume_map: FitResult
    valve: FitResult
    friction: FitResult
    mass: FitResult
    polytropic_exponent: float
    temperature: float

    @property
    def fits(self) -> dict[str, FitResult]:
        return {
            "force_map": self.force_map,
            "volume_map": self.volume_map,
            "valve": self.valve,
            "friction": self.friction,
            "mass": self.mass,
        }

    def to_dict(self) -> dict[str, Any]:
        """The model keys, usable as a scenario's ``plant`` or as the controller's model."""
        valve, supply = valve_of(self.valve)
        return {
            "force_map": force_map_of(self.force_map),
            "volume_map": volume_map_of(self.volume_map),
            "mass": self.mass.value("mass"),
            "valve": valve,
            "supply_pressure": supply,
            "friction": friction_of(self.friction),
            "polytropic_exponent": float(self.polytropic_exponent),
            "temperature": float(self.temperature),
        }

    def std_errors(self) -> dict[str, dict[str, float]]:
        """Standard error of every fitted value, by fit and parameter name."""
        return {k: dict(zip(f.names, map(float, f.std_errors), strict=True)) for k, f in self.fits.items()}

    def to_toml(self, path: str | Path | None = None, section: str | None = None) -> str:
        """The model keys as TOML (under ``[section]`` if given, e.g. ``"plant"``); written to ``path`` if given."""
        text = _toml(self.to_dict(), section)
        if path is not None:
            Path(path).write_text(text, encoding="utf-8")
        return text

    def summary(self) -> str:
        """Every fit's values, standard errors and residual RMS."""
        return "\n".join(f"{k}:\n{f.summary()}" for k, f in self.fits.items())

    def report(self, path: str | Path) -> None:
        """A figure: data against fitted model for each experiment, with residuals (needs matplotlib)."""
        from .report import draw_report

        draw_report(self.fits, path)


def identify_rig(
    datasets: Sequence[RigData],
    reference_volume: tuple[float, ...] = DATASHEET_VOLUME,
    polytropic_exponent: float = _model.PRESETS["polytropic_exponent"],
    temperature: float = _model.PRESETS["temperature"],
    prior_mass: float = 30.0,
) -> RigModel:
    """Identify the rig from its recorded experiments (one `RigData` each, every purpose present).

    Order: volume map (closed-valve motions and ``reference_volume``, the muscle's volume at one contraction,
    default the datasheet muscle's), valve (with that volume), force map (force tests), friction (with the
    force map and ``prior_mass``), mass (with force map and friction), then friction and mass once more with
    the fitted mass.
    """
    if not datasets:
        raise InvalidInput("datasets: no experiments given")
    have = {d.purpose for d in datasets}
    missing = [p for p in ("force_map", "volume_map", "valve", "friction", "mass") if p not in have]
    if missing:
        raise InvalidInput(f"datasets: no experiment for {', '.join(missing)} (have: {', '.join(sorted(have))})")
    names = [d.name for d in datasets]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise InvalidInput(f"datasets: experiment names must be unique ({', '.join(sorted(dup))} repeat)")
    vol = fit_volume_map(datasets, reference_volume, polytropic_exponent)
    valve = fit_valve(datasets, vol, polytropic_exponent, temperature)
    fmap = fit_force_map(datasets)
    fric = fit_friction(datasets, fmap, prior_mass)
    mass = fit_mass(datasets, fmap, fric)
    fric = fit_friction(datasets, fmap, mass)
    mass = fit_mass(datasets, fmap, fric)
    return RigModel(fmap, vol, valve, fric, mass, float(polytropic_exponent), float(temperature))


def as_plant(model: Mapping[str, Any], base: Mapping[str, Any] | None = None) -> tuple[dict[str, Any], list[str]]:
    """A scenario ``plant`` table from model keys (merged over ``base``), and the keys left out.

    Keys of `PASS_THROUGH` are kept when the scenario takes them and left out (returned) only when it refuses
    them as unknown; any other refusal raises.
    """
    plant = {**copy.deepcopy(dict(base or {})), **copy.deepcopy(dict(model))}
    dropped: list[str] = []
    while True:
        try:
            Scenario.from_dict({"plant": plant})
            return plant, dropped
        except InvalidInput as e:
            key = next((k for k in PASS_THROUGH if str(e).startswith(f"plant.{k}: unknown key")), None)
            if key is None or key not in plant:
                raise
            plant.pop(key)
            dropped.append(key)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(float(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _toml(d: Mapping[str, Any], section: str | None) -> str:
    lines = [f"[{section}]"] if section else []
    tables = []
    for k, v in d.items():
        if isinstance(v, Mapping):
            tables.append((k, v))
        else:
            lines.append(f"{k} = {_value(v)}")
    for k, v in tables:
        name = f"{section}.{k}" if section else k
        lines += ["", f"[{name}]"] + [f"{kk} = {_value(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"
