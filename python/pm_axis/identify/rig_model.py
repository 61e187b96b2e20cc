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
from .fit_motion import FRICTION_BOUNDS, fit_friction, fit_mass, friction_of, motion_covariance
from .fit_result import FitResult
from .fit_valve import fit_valve, valve_of
from .fit_volume import DATASHEET_VOLUME, fit_volume_map, volume_map_of
from .rigdata import RigData

__all__ = ["RigModel", "identify_rig", "as_plant", "MODEL_KEYS"]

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

    def warnings(self) -> list[str]:
        """What makes a fit doubtful: residuals that are not white (`FitResult.checks`) and values outside the
        model's assumptions (static friction below Coulomb's, a value at a nonzero bound of its fit)."""
        out = [w for k, f in self.fits.items() for w in f.checks(k)]
        fr = self.friction.as_dict()
        if fr["static"] < fr["coulomb"] - 3 * self.friction.std_error("static"):
            out.append(
                f"friction: static force {fr['static']:.3g} N below the Coulomb force {fr['coulomb']:.3g} N: outside "
                "the Stribeck model (static >= Coulomb); an effect the model lacks went into the friction"
            )
        for name, lo, hi in FRICTION_BOUNDS:
            v = fr[name]
            if (lo > 0 and v <= lo * (1 + 1e-6)) or v >= hi * (1 - 1e-6):  # 0 is a physical value
                out.append(f"friction: {name} {v:.3g} at a bound of its fit ({lo:g}..{hi:g})")
        return out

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
    the fitted mass; the covariance of friction and mass is their joint one (`motion_covariance`).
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
    cov = motion_covariance(datasets, fmap, fric, mass)
    fric.covariance, mass.covariance = cov[:4, :4], cov[4:, 4:]
    return RigModel(fmap, vol, valve, fric, mass, float(polytropic_exponent), float(temperature))


def as_plant(model: Mapping[str, Any], base: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """A scenario ``plant`` table from model keys (merged over ``base``), checked by the scenario."""
    plant = {**copy.deepcopy(dict(base or {})), **copy.deepcopy(dict(model))}
    Scenario.from_dict({"plant": plant})
    return plant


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
