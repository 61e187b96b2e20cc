"""Scenarios: one closed-loop experiment each (truth plant, sensors, controller settings, trajectory).

Read from TOML or a dict of the same structure (DESIGN.md §6). Every key is optional; an empty scenario
is ``nominal``. An unknown key, a wrong type or a bad value raises `InvalidInput` naming the key, so that a
typo is never silently ignored. Plant and sensor values are checked by the Rust core (one validation).
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from . import _core
from .checks import bool_ as _bool
from .checks import choice as _choice
from .checks import int_ as _int
from .checks import nonneg as _nonneg
from .checks import num as _num
from .checks import pos as _pos
from .checks import str_ as _str
from .checks import table as _table
from .errors import InvalidInput
from .trajectory import Trajectory, normalise_trajectory, trajectory_end

__all__ = ["Scenario", "BUILTIN_NAMES", "RIG_FRICTION", "as_scenario"]

#: Largest number of inner samples of one simulation (as the core's `simulation::MAX_SAMPLES`).
MAX_SAMPLES = 100_000_000

_CORE = _core.defaults()  # the Rust core's own defaults: one source for every number below
RIG_FRICTION: dict[str, float] = _CORE["rig_friction"]
NOMINAL_VALVE: dict[str, float] = _CORE["plant"]["valve"]

DEFAULTS: dict[str, Any] = {
    "name": "nominal",
    "plant": {"force_map": "datasheet", "friction": False, **_CORE["plant"]},
    "sensors": {"position_noise": 0.0, "velocity_noise": 0.0, "pressure_noise": 0.0, "seed": 0},
    "controller": _CORE["controller"],
    "trajectory": {"preset": "paper"},
}

_RIG_OVERRIDES: dict[str, Any] = {
    "name": "rig",
    "plant": {"force_map": "martens", "friction": dict(RIG_FRICTION), "valve": {"time_constant": 3e-3}},
    "sensors": {"position_noise": 2e-6, "velocity_noise": 1e-3, "pressure_noise": 500.0},
}

BUILTINS: dict[str, dict[str, Any]] = {
    "nominal": {"name": "nominal"},
    "rig": _RIG_OVERRIDES,
    "rig_no_observer": {**_RIG_OVERRIDES, "name": "rig_no_observer", "controller": {"observer": False}},
}
BUILTIN_NAMES = tuple(BUILTINS)


def _coeffs(v: Any, key: str) -> list[float]:
    if not isinstance(v, list | tuple) or len(v) != 4:
        raise InvalidInput(f"{key}: must be a list of 4 numbers c0..c3")
    return [_num(c, f"{key}[{i}]") for i, c in enumerate(v)]


# ---- sections ------------------------------------------------------------------------------------------


def _force_map(v: Any, key: str) -> str | dict[str, list[float]]:
    if isinstance(v, str):
        return _choice("datasheet", "martens")(v, key)
    t = _table(v, key, {"fbar": 0, "f": 0})
    for k in ("fbar", "f"):
        if k not in t:
            raise InvalidInput(f"{key}.{k}: missing (a custom map needs fbar and f)")
    return {"fbar": _coeffs(t["fbar"], f"{key}.fbar"), "f": _coeffs(t["f"], f"{key}.f")}


def _friction(v: Any, key: str) -> bool | dict[str, float]:
    if isinstance(v, bool):
        return dict(RIG_FRICTION) if v else False
    t = _table(v, key, RIG_FRICTION)
    return {k: _num(t.get(k, d), f"{key}.{k}") for k, d in RIG_FRICTION.items()}


def _valve(v: Any, key: str) -> dict[str, float]:
    t = _table(v, key, NOMINAL_VALVE)
    return {k: _num(t.get(k, d), f"{key}.{k}") for k, d in NOMINAL_VALVE.items()}


_PLANT: dict[str, Callable[[Any, str], Any]] = {
    "force_map": _force_map,
    "mass": _num,
    "supply_pressure": _num,
    "friction": _friction,
    "valve": _valve,
    "integration_step": _num,
}

_SENSORS: dict[str, Callable[[Any, str], Any]] = {
    "position_noise": _num,
    "velocity_noise": _num,
    "pressure_noise": _num,
    "seed": lambda v, k: _int(v, k, 0, 2**63 - 1),
}


def _limits(v: Any, key: str) -> list[float]:
    if not isinstance(v, list | tuple) or len(v) != 2:
        raise InvalidInput(f"{key}: must be [p_min, p_max] in Pa")
    lo, hi = _pos(v[0], f"{key}[0]"), _pos(v[1], f"{key}[1]")
    if lo >= hi:
        raise InvalidInput(f"{key}: p_min must be below p_max, got [{lo}, {hi}]")
    return [lo, hi]


def _penalty(v: Any, key: str) -> bool | float:
    if v is False:
        return False
    if v is True:
        raise InvalidInput(f"{key}: give the penalty weight w (a number > 0) or false")
    return _pos(v, key)


def _points(v: Any, key: str) -> list[int]:
    if not isinstance(v, list | tuple):
        raise InvalidInput(f"{key}: must be a list of horizon indices")
    return [_int(i, f"{key}[{j}]") for j, i in enumerate(v)]


def _weights(v: Any, key: str) -> dict[str, float]:
    t = _table(v, key, {"q": 0, "r": 0})
    for k in ("q", "r"):
        if k not in t:
            raise InvalidInput(f"{key}.{k}: missing")
    return {"q": _num(t["q"], f"{key}.q"), "r": _num(t["r"], f"{key}.r")}


_CONTROLLER: dict[str, Callable[[Any, str], Any]] = {
    "model_mass": _pos,
    "horizon": lambda v, k: _int(v, k, 1, 10_000),
    "sample_time": _pos,
    "inner_sample_time": _pos,
    "discretisation": _choice("euler", "heun"),
    "iterations": lambda v, k: _int(v, k, 1, 100),
    "mu_relative": _nonneg,
    "armijo": _bool,
    "pressure_limits": _limits,
    "constraint_penalty": _penalty,
    "intermediate_points": _points,
    "mean_pressure_weight": _nonneg,
    "initialisation": _choice("shift", "inverse_model"),
    "lukes_degree": lambda v, k: _int(v, k, 1),
    "pressure_bandwidth": _pos,
    "pressure_weights": _weights,
    "observer": _bool,
    "observer_bandwidth": _pos,
    "pressure_reference": _choice("ramp", "hold"),
}


_REPLACED_WHOLE = ("trajectory", "force_map")


def _merge(base: dict[str, Any], new: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in new.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), dict) and k not in _REPLACED_WHOLE:
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def as_scenario(s: Scenario | str | Mapping[str, Any] | None) -> Scenario:
    """A scenario from a `Scenario`, a built-in name, a TOML path or a dict (None: ``nominal``)."""
    if s is None:
        return Scenario.builtin("nominal")
    if isinstance(s, Scenario):
        return s
    if isinstance(s, str | Path):
        return Scenario.builtin(str(s)) if str(s) in BUILTINS else Scenario.from_toml(s)
    if isinstance(s, Mapping):
        return Scenario.from_dict(s)
    raise InvalidInput(f"scenario: must be a Scenario, a built-in name, a TOML path or a dict, got {type(s).__name__}")


def _section(d: Mapping[str, Any], name: str, spec: Mapping[str, Callable[[Any, str], Any]]) -> dict[str, Any]:
    base = copy.deepcopy(DEFAULTS[name])
    if name not in d:
        return base
    given = _table(d[name], name, spec)
    for k, v in given.items():
        base[k] = spec[k](v, f"{name}.{k}")
    return base


class Scenario:
    """One closed-loop experiment; see DESIGN.md §6 for every key and its default."""

    def __init__(self, data: Mapping[str, Any] | None = None) -> None:
        self._d = self._normalise({} if data is None else data)

    # -- constructors --------------------------------------------------------------------------------

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Scenario:
        """A scenario from a dict of the TOML structure; missing keys take their defaults."""
        return cls(data)

    @classmethod
    def from_toml(cls, path: str | Path) -> Scenario:
        """A scenario from a TOML file."""
        p = Path(path)
        try:
            with p.open("rb") as f:
                data = tomllib.load(f)
        except tomllib.TOMLDecodeError as e:
            raise InvalidInput(f"{p}: not valid TOML ({e})") from None
        except OSError as e:
            raise InvalidInput(f"{p}: cannot read ({e.strerror})") from None
        return cls(data)

    @classmethod
    def builtin(cls, name: str) -> Scenario:
        """One of the built-in scenarios: ``nominal``, ``rig``, ``rig_no_observer``."""
        if name not in BUILTINS:
            raise InvalidInput(f"scenario: unknown built-in {name!r} (known: {', '.join(BUILTINS)})")
        return cls(BUILTINS[name])

    # -- access --------------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The full scenario with every default filled in (``from_dict(s.to_dict())`` gives ``s`` back)."""
        return copy.deepcopy(self._d)

    @property
    def name(self) -> str:
        return self._d["name"]

    @property
    def duration(self) -> float:
        return self._d["duration"]

    def __getitem__(self, key: str) -> Any:
        return copy.deepcopy(self._d[key])

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Scenario) and other._d == self._d

    def __repr__(self) -> str:
        return f"Scenario(name={self.name!r}, duration={self.duration})"

    def replace(self, **sections: Any) -> Scenario:
        """A copy with some keys changed, e.g. ``s.replace(controller={"horizon": 8})``.

        Tables merge key by key at every depth (``plant={"valve": {"sonic_conductance": 3e-8}}`` keeps the
        valve's other keys); ``trajectory`` and ``force_map`` are replaced whole, as are plain values.
        ``pressure_weights`` and ``pressure_bandwidth`` replace each other.
        """
        d = self.to_dict()
        c = sections.get("controller")
        if isinstance(c, Mapping):
            if "pressure_weights" in c:
                d["controller"].pop("pressure_bandwidth", None)
            if "pressure_bandwidth" in c:
                d["controller"].pop("pressure_weights", None)
        return Scenario(_merge(d, sections))

    # -- validation ----------------------------------------------------------------------------------

    @staticmethod
    def _normalise(data: Mapping[str, Any]) -> dict[str, Any]:
        top = {"name": 0, "duration": 0, "plant": 0, "sensors": 0, "controller": 0, "trajectory": 0}
        d = _table(data, "scenario", top)
        out: dict[str, Any] = {"name": _str(d.get("name", DEFAULTS["name"]), "name")}
        out["plant"] = _section(d, "plant", _PLANT)
        out["sensors"] = _section(d, "sensors", _SENSORS)
        out["controller"] = _section(d, "controller", _CONTROLLER)
        c = d.get("controller", {})
        if isinstance(c, Mapping) and "pressure_weights" in c and "pressure_bandwidth" in c:
            raise InvalidInput("controller.pressure_weights: give either pressure_weights or pressure_bandwidth")
        if "pressure_weights" in out["controller"]:
            out["controller"].pop("pressure_bandwidth")
        out["trajectory"] = normalise_trajectory(d.get("trajectory", DEFAULTS["trajectory"]), "trajectory")
        end = trajectory_end(out["trajectory"])
        out["duration"] = _pos(d["duration"], "duration") if "duration" in d else round(end + 2.0, 9)
        n = out["duration"] / out["controller"]["inner_sample_time"]
        if n > MAX_SAMPLES:
            raise InvalidInput(f"duration: needs {n:.3g} inner samples, more than {MAX_SAMPLES:.0e}")
        # Plant and sensor values: the Rust core validates them and names the key.
        _core.check_plant(out["plant"])
        _core.check_sensors(out["sensors"])
        _core.check_controller(out["controller"])
        c = out["controller"]
        Trajectory(out["trajectory"]).check_pressures(tuple(c["pressure_limits"]), c["model_mass"])
        return out
