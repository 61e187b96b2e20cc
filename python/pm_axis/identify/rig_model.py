"""`identify_rig`: every fit in the order they depend on each other, giving a `RigModel`: the model keys of a
scenario's ``[plant]`` (and of the controller's model): force map (4), volume map (2), mass (5), valve,
supply pressure, friction, polytropic exponent and temperature of (3), and the muscles' force hysteresis when
the data hold hysteresis tests.

Two routes, by the data: with force tests (a load cell), every fit from its own experiments; without, from
closed-loop runs of a free carriage alone (what recordings of the runner give): the force map's part that
F_l - F_r holds and the friction (`fit_force_difference`), the mass fixed, and the volume map and valve only
if their experiments are there too (the model then leaves them out, and `RigModel.notes` says so).
"""

from __future__ import annotations

import copy
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InvalidInput
from ..scenario import Scenario
from . import _model
from .fit_force import fit_force_map, force_map_of
from .fit_force_motion import MOTION_PURPOSES, fit_force_difference, split_motion_fit
from .fit_hysteresis import DEFLECTION_RANGE, ELEMENTS, REFERENCE_PRESSURE, fit_hysteresis, hysteresis_of
from .fit_motion import FRICTION_BOUNDS, fit_friction, fit_mass, friction_of, motion_covariance
from .fit_result import FitResult
from .fit_valve import fit_valve, valve_of
from .fit_volume import DATASHEET_VOLUME, fit_volume_map, volume_map_of
from .rigdata import RigData

__all__ = ["RigModel", "identify_rig", "as_plant", "MODEL_KEYS", "HYSTERESIS_SIGNIFICANCE"]

#: The purposes the route with force tests needs, every one.
_CSV_PURPOSES = ("force_map", "volume_map", "valve", "friction", "mass")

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
#: A hysteresis fit whose slip force is below this many standard errors shows none: left out of the model.
HYSTERESIS_SIGNIFICANCE = 3.0


@dataclass
class RigModel:
    """An identified rig: one `FitResult` per fit, and the fixed gas parameters.

    From closed-loop motion alone (no force test) the volume map and valve are None unless their experiments
    were there, ``mass`` is the fixed mass (kg) the force map and friction are relative to, and `notes` says
    what was not fitted and why; `to_dict` then holds only what was identified. ``hysteresis`` is the muscles'
    force hysteresis (`fit_hysteresis`) when the data held hysteresis tests that show one, else None."""

    force_map: FitResult
    volume_map: FitResult | None
    valve: FitResult | None
    friction: FitResult
    mass: FitResult | float
    polytropic_exponent: float
    temperature: float
    #: What the data did not determine, one line each (`summary` ends with them).
    notes: list[str] = field(default_factory=list)
    hysteresis: FitResult | None = None

    @property
    def fits(self) -> dict[str, FitResult]:
        """The fits made, by name (a fit the data did not allow is absent)."""
        out = {
            "force_map": self.force_map,
            "volume_map": self.volume_map,
            "valve": self.valve,
            "friction": self.friction,
            "mass": self.mass,
            "hysteresis": self.hysteresis,
        }
        return {k: f for k, f in out.items() if isinstance(f, FitResult)}

    @property
    def from_motion(self) -> bool:
        """Whether the force map and friction come from closed-loop motion alone (the mass then fixed)."""
        return not isinstance(self.mass, FitResult)

    @property
    def mass_value(self) -> float:
        """The carriage mass, kg: fitted, or fixed (from motion alone)."""
        return self.mass.value("mass") if isinstance(self.mass, FitResult) else float(self.mass)

    def to_dict(self) -> dict[str, Any]:
        """The model keys, usable as a scenario's ``plant`` or as the controller's model: every key the data
        determined (without a volume map and valve fit, neither they, the supply pressure nor the gas
        constants of (3) they use; ``hysteresis = {force, deflection, elements, reference_pressure}`` when
        fitted)."""
        out: dict[str, Any] = {"force_map": force_map_of(self.force_map)}
        if self.volume_map is not None:
            out["volume_map"] = volume_map_of(self.volume_map)
        out["mass"] = self.mass_value
        if self.valve is not None:
            out["valve"], out["supply_pressure"] = valve_of(self.valve)
        out["friction"] = friction_of(self.friction)
        if self.volume_map is not None or self.valve is not None:
            out["polytropic_exponent"] = float(self.polytropic_exponent)
            out["temperature"] = float(self.temperature)
        if self.hysteresis is not None:
            out["hysteresis"] = hysteresis_of(self.hysteresis)
        return out

    def std_errors(self) -> dict[str, dict[str, float]]:
        """Standard error of every fitted value, by fit and parameter name."""
        return {k: dict(zip(f.names, map(float, f.std_errors), strict=True)) for k, f in self.fits.items()}

    def warnings(self) -> list[str]:
        """What makes a fit doubtful: residuals that are not white (`FitResult.checks`) and values outside the
        model's assumptions (static friction below Coulomb's, a value at a nonzero bound of its fit, a
        hysteresis deflection at an end of its search)."""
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
        if self.hysteresis is not None:
            d, (lo, hi) = self.hysteresis.value("deflection"), DEFLECTION_RANGE
            if d <= lo * (1 + 1e-6) or d >= hi * (1 - 1e-6):
                out.append(
                    f"hysteresis: deflection {d:.3g} m at an end of its search ({lo:g}..{hi:g} m): the reversals do "
                    "not determine it (amplitudes below and above it are needed)"
                )
        return out

    def to_toml(self, path: str | Path | None = None, section: str | None = None) -> str:
        """The model keys as TOML (under ``[section]`` if given, e.g. ``"plant"``); written to ``path`` if given."""
        text = _toml(self.to_dict(), section)
        if path is not None:
            Path(path).write_text(text, encoding="utf-8")
        return text

    def summary(self) -> str:
        """Every fit's values, standard errors and residual RMS (and the hysteresis' fixed element count and
        reference pressure), then the `notes`."""
        rows = []
        for k, f in self.fits.items():
            rows.append(f"{k}:\n{f.summary()}")
            if k == "hysteresis":
                rows.append(
                    f"  elements {int(f.fixed['elements'])}, reference_pressure {f.fixed['reference_pressure']:g} Pa "
                    "(fixed)"
                )
        return "\n".join(rows + [f"note: {n}" for n in self.notes])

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
    base_force_map: str | Mapping[str, Sequence[float]] = "datasheet",
    hysteresis_elements: int = ELEMENTS,
    hysteresis_reference_pressure: float = REFERENCE_PRESSURE,
) -> RigModel:
    """Identify the rig from its recorded experiments (one `RigData` each).

    With force tests (purpose ``force_map``) every purpose must be present; the order: volume map
    (closed-valve motions and ``reference_volume``, the muscle's volume at one contraction, default the
    datasheet muscle's), valve (with that volume), force map (force tests), friction (with the force map and
    ``prior_mass``), mass (with force map and friction), then friction and mass once more with the fitted
    mass; the covariance of friction and mass is their joint one (`motion_covariance`). Runs of purpose
    ``closed_loop`` are not used on this route. With hysteresis tests (purpose ``hysteresis``) the muscles'
    force hysteresis too, after the force map (`fit_hysteresis`, on the force map fitted, with
    ``hysteresis_elements`` elements and its slip force at ``hysteresis_reference_pressure``): in the model if
    its slip force is at least `HYSTERESIS_SIGNIFICANCE` standard errors, else left out with a note (the tests
    show no hysteresis); friction and mass then take the muscle forces less the hysteresis along the runs.

    Without force tests, from closed-loop runs (purposes ``friction``, ``mass``, ``closed_loop``; recordings):
    the force map's part the force difference F_l - F_r determines and the friction, jointly
    (`fit_force_difference`), with the mass fixed at ``prior_mass`` and the rest of the force map
    ``base_force_map``'s; the volume map and valve as above if their experiments are among the data, else left
    out of the model (`RigModel.notes` says what was not fitted). Hysteresis tests need the force tests' map:
    on this route they are refused.
    """
    if not datasets:
        raise InvalidInput("datasets: no experiments given")
    names = [d.name for d in datasets]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise InvalidInput(f"datasets: experiment names must be unique ({', '.join(sorted(dup))} repeat)")
    have = {d.purpose for d in datasets}
    n, temp = float(polytropic_exponent), float(temperature)
    if "force_map" in have or not have & set(MOTION_PURPOSES):
        missing = [p for p in _CSV_PURPOSES if p not in have]
        if missing:
            raise InvalidInput(f"datasets: no experiment for {', '.join(missing)} (have: {', '.join(sorted(have))})")
        vol = fit_volume_map(datasets, reference_volume, polytropic_exponent)
        valve = fit_valve(datasets, vol, polytropic_exponent, temperature)
        fmap = fit_force_map(datasets)
        notes: list[str] = []
        hyst = None
        if "hysteresis" in have:
            hyst = fit_hysteresis(datasets, hysteresis_elements, hysteresis_reference_pressure, force_map=fmap)
            fs, se = hyst.value("force"), hyst.std_error("force")
            if not fs >= HYSTERESIS_SIGNIFICANCE * se:
                notes.append(
                    f"hysteresis: not seen by the hysteresis tests (slip force {fs:.3g} +- {se:.2g} N, below "
                    f"{HYSTERESIS_SIGNIFICANCE:g} standard errors): left out of the model"
                )
                hyst = None
        fric = fit_friction(datasets, fmap, prior_mass, hysteresis=hyst)
        mass = fit_mass(datasets, fmap, fric, hysteresis=hyst)
        fric = fit_friction(datasets, fmap, mass, hysteresis=hyst)
        mass = fit_mass(datasets, fmap, fric, hysteresis=hyst)
        cov = motion_covariance(datasets, fmap, fric, mass, hysteresis=hyst)
        fric.covariance, mass.covariance = cov[:4, :4], cov[4:, 4:]
        return RigModel(fmap, vol, valve, fric, mass, n, temp, notes, hyst)
    if "hysteresis" in have:
        raise InvalidInput(
            "datasets: hysteresis tests need the force map of force tests (purpose force_map) beside them; from "
            "closed-loop runs alone the map's part even about mid-stroke is not identified"
        )
    return _from_motion(datasets, reference_volume, n, temp, float(prior_mass), base_force_map)


def _from_motion(
    datasets: Sequence[RigData],
    reference_volume: tuple[float, ...],
    n: float,
    temp: float,
    mass: float,
    base_force_map: str | Mapping[str, Sequence[float]],
) -> RigModel:
    """`identify_rig` without force tests: the force difference and friction from the closed-loop runs, the
    volume map and valve where their experiments are, notes on what was not fitted."""
    have = {d.purpose for d in datasets}
    base = f"the {base_force_map} map" if isinstance(base_force_map, str) else "the base map"
    notes = [
        "force_map: from closed-loop motion alone (no force test): Fbar and the part of f odd about mid-stroke "
        f"fitted; f's even part cancels in F_l - F_r (not identifiable) and is {base}'s",
        f"mass: {mass:g} kg, fixed (motion alone sees force / mass: the force map and friction are relative to it)",
    ]
    fmap, fric = split_motion_fit(fit_force_difference(datasets, base_force_map, mass))
    vol = fit_volume_map(datasets, reference_volume, n) if "volume_map" in have else None
    valve = fit_valve(datasets, vol, n, temp) if vol is not None and "valve" in have else None
    if vol is None:
        notes.append(
            "volume_map: not identified (no closed-valve motion, purpose volume_map, among the data; closed-loop "
            "runs do not give one): left out of the model"
        )
    if valve is None:
        why = "no valve test, purpose valve, among the data" if "valve" not in have else "it needs the volume map"
        notes.append(f"valve: not identified ({why}): left out of the model, with the supply pressure")
    return RigModel(fmap, vol, valve, fric, mass, n, temp, notes)


def as_plant(model: Mapping[str, Any], base: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """A scenario ``plant`` table from model keys (merged over ``base``), checked by the scenario."""
    plant = {**copy.deepcopy(dict(base or {})), **copy.deepcopy(dict(model))}
    Scenario.from_dict({"plant": plant})
    return plant


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, numbers.Integral):  # an element count: TOML's integer
        return str(int(v))
    if isinstance(v, numbers.Real):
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
