"""Scenarios: one closed-loop experiment each (truth plant, sensors, controller settings, trajectory).

Read from TOML or a dict of the same structure. Every key is optional; an empty scenario is ``nominal``.
Keys, units, defaults and ranges are the schema's (`pm_axis.schema`, listed in ``docs/schema.md``): an
unknown key, a wrong type or a bad value raises `InvalidInput` naming the key, so that a typo is never
silently ignored. Rules that relate several keys are checked by the Rust core, which names the key too.
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from . import _core
from .errors import InvalidInput
from .schema import defaults, normalise_table
from .trajectory import Trajectory, normalise_trajectory, resolve_trajectory, trajectory_end

__all__ = [
    "Scenario",
    "BUILTIN_NAMES",
    "BUILTINS",
    "CONTROLLER_PRESETS",
    "RIG_FRICTION",
    "as_scenario",
    "set_preset",
    "with_base",
]

#: The friction of the ``rig`` scenario (the members' defaults of ``plant.friction``).
RIG_FRICTION: dict[str, float] = defaults("plant.friction")

_RIG_OVERRIDES: dict[str, Any] = {
    "name": "rig",
    "plant": {"force_map": "martens", "friction": dict(RIG_FRICTION), "valve": {"time_constant": 3e-3}},
    "sensors": {"position_noise": 2e-6, "velocity_noise": 1e-3, "pressure_noise": 500.0},
}

#: The built-in scenarios as the keys they set (everything else is the default).
BUILTINS: dict[str, dict[str, Any]] = {
    "nominal": {"name": "nominal"},
    "rig": _RIG_OVERRIDES,
    "rig_no_observer": {**_RIG_OVERRIDES, "name": "rig_no_observer", "controller": {"observer": False}},
}

# rig_hard: rig with every plant and sensor effect at a plausible value for the paper's hardware (the values
# and their reasoning are in docs/effects.md), and a plant that differs from the controller's (datasheet)
# model in volume map and valve as a real part differs from its datasheet. Frozen before any tuning.
_RIG_HARD_OVERRIDES: dict[str, Any] = {
    "name": "rig_hard",
    "plant": {
        "force_map": "martens",
        "friction": dict(RIG_FRICTION),
        "valve": {"time_constant": 3e-3, "sonic_conductance": 2.5e-8, "critical_ratio": 0.35},
        "volume_map": {"a": [4.886e-4 + 2.5e-5, 2.620e-3, -2.822e-3, -3.786e-4], "b0": 0.99, "b1": 1.0e-7},
        "hysteresis": {"force": 25.0, "deflection": 5e-3, "elements": 8, "reference_pressure": 5e5},
        "supply_reservoir": {"volume": 2e-3, "line_conductance": 2.0e-7, "polytropic_exponent": 1.26},
    },
    "sensors": {
        "position_noise": 2e-6,
        "velocity_noise": 1e-3,
        "pressure_noise": 500.0,
        "position_delay": 2e-4,
        "pressure_delay": 1.5e-3,
        "position_resolution": 5e-6,
        "pressure_resolution": 1e6 / 4096,
        "velocity": "encoder",
        "velocity_filter": 2e-3,
    },
    "controller": {"compute_delay": 5e-4},
}
BUILTINS["rig_hard"] = _RIG_HARD_OVERRIDES
BUILTINS["rig_hard_no_observer"] = {
    **_RIG_HARD_OVERRIDES,
    "name": "rig_hard_no_observer",
    "controller": {**_RIG_HARD_OVERRIDES["controller"], "observer": False},
}

BUILTIN_NAMES = tuple(BUILTINS)

#: What each built-in scenario is, one line (for the reference).
BUILTIN_DOCS: dict[str, str] = {
    "nominal": "the defaults: the plant is the controller's model (datasheet force map, no friction, no spool lag, "
    "no noise)",
    "rig": "a rig unlike the controller's model: the martens force map (another muscle of the same class), guideway "
    "friction, a 3 ms spool lag and sensor noise",
    "rig_no_observer": "rig with the disturbance observer's compensation off",
    "rig_hard": "rig with every plant and sensor effect on (muscle force hysteresis, sensor delays, quantised "
    "encoder and pressure readings, velocity from the encoder, computation delay, supply reservoirs) and a "
    "plant whose volume map and valves differ from the controller's datasheet model (docs/effects.md)",
    "rig_hard_no_observer": "rig_hard with the disturbance observer's compensation off",
}

_REPLACED_WHOLE = ("trajectory", "force_map", "volume_map")

#: The keys a controller preset sets (``controller.preset``): the settings `pm-axis tune` searches.
PRESET_KEYS = (
    "horizon",
    "pressure_bandwidth",
    "pressure_law",
    "initialisation",
    "discretisation",
    "observer_bandwidth",
    "iterations",
)

#: The controller presets: ``paper`` is the paper's settings (the schema's defaults); ``tuned`` was found
#: by ``pm-axis tune`` (the worst max |e_x| over its training set of robustness cases), and its held-out
#: and rig figures are in the README's Robustness section.
CONTROLLER_PRESETS: dict[str, dict[str, Any]] = {
    "paper": {k: defaults("controller")[k] for k in PRESET_KEYS},
    "tuned": {
        "horizon": 15,
        "pressure_bandwidth": 300.0,
        "pressure_law": "scalar",
        "initialisation": "shift",
        "discretisation": "heun",
        "observer_bandwidth": 120.0,
        "iterations": 1,
    },
}


_PRESET_NAMES = ", ".join(map(repr, CONTROLLER_PRESETS))


def _with_preset(c: Mapping[str, Any]) -> dict[str, Any]:
    """A ``[controller]`` table with its preset's settings filled in under the keys given beside it."""
    out = dict(c)
    preset = out.get("preset", "paper")
    if not isinstance(preset, str) or preset not in CONTROLLER_PRESETS:
        raise InvalidInput(f"controller.preset: must be one of {_PRESET_NAMES}, got {preset!r}")
    for k, v in CONTROLLER_PRESETS[preset].items():
        if k == "pressure_bandwidth" and "pressure_weights" in out:
            continue
        out.setdefault(k, copy.deepcopy(v))
    return out


def set_preset(controller: dict[str, Any], preset: str) -> None:
    """Switch a full ``[controller]`` table (as `Scenario.to_dict` gives it) to ``preset`` in place: every
    preset key still at the old preset's value takes the new one; a key set apart from the preset stays."""
    if preset not in CONTROLLER_PRESETS:
        raise InvalidInput(f"controller.preset: must be one of {_PRESET_NAMES}, got {preset!r}")
    old = CONTROLLER_PRESETS.get(controller.get("preset", "paper"), {})
    for k, v in old.items():
        if k in controller and controller[k] == v:
            controller[k] = copy.deepcopy(CONTROLLER_PRESETS[preset][k])
    controller["preset"] = preset


def _merge(base: dict[str, Any], new: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in new.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), dict) and k not in _REPLACED_WHOLE:
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def with_base(data: Mapping[str, Any], root: Path | None = None, _seen: tuple[Path, ...] = ()) -> dict[str, Any]:
    """``data`` over the keys of its ``base`` (a built-in name, or a scenario file relative to ``root``, which
    may have a base of its own), merged as `Scenario.replace` merges; without ``base``, ``data`` itself."""
    if "base" not in data:
        return dict(data)
    base, rest = data["base"], {k: v for k, v in data.items() if k != "base"}
    if not isinstance(base, str):
        raise InvalidInput(f"base: must be a built-in scenario name or a scenario file, got {base!r}")
    if base in BUILTINS:
        under = copy.deepcopy(BUILTINS[base])
    else:
        p = Path(base) if root is None or Path(base).is_absolute() else root / base
        if not p.is_file():
            raise InvalidInput(f"base: {base!r} is neither a built-in scenario ({', '.join(BUILTINS)}) nor a file")
        if p.resolve() in _seen:
            raise InvalidInput(f"base: {base!r} starts from itself")
        under = with_base(read_toml(p, f"base: {base!r}"), p.parent, (*_seen, p.resolve()))
        under.setdefault("name", p.stem)
    c, uc = rest.get("controller"), under.get("controller")
    if isinstance(c, Mapping) and isinstance(uc, dict):  # either pressure_weights or pressure_bandwidth
        for k, other in (("pressure_weights", "pressure_bandwidth"), ("pressure_bandwidth", "pressure_weights")):
            if k in c:
                uc.pop(other, None)
    return _merge(under, rest)


def parse_toml(raw: bytes, label: str) -> dict[str, Any]:
    """The TOML document in ``raw`` (UTF-8); `InvalidInput` starting with ``label`` if it is not."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InvalidInput(f"{label}: not UTF-8 text (byte 0x{raw[e.start]:02x} at offset {e.start})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise InvalidInput(f"{label}: not valid TOML ({e})") from None


def read_toml(path: str | Path, label: str | None = None) -> dict[str, Any]:
    """The TOML file at ``path``; `InvalidInput` naming the file (or ``label``) if it cannot be read or parsed.
    The one reader of scenario and campaign files."""
    p = Path(path)
    label = label or str(p)
    try:
        raw = p.read_bytes()
    except IsADirectoryError:
        raise InvalidInput(f"{label}: is a folder, not a TOML file") from None
    except OSError as e:
        raise InvalidInput(f"{label}: cannot read ({e.strerror})") from None
    return parse_toml(raw, label)


def as_scenario(s: Scenario | str | Path | Mapping[str, Any] | None) -> Scenario:
    """A scenario from a `Scenario`, a built-in name, a TOML path or a dict (None: ``nominal``)."""
    if s is None:
        return Scenario.builtin("nominal")
    if isinstance(s, Scenario):
        return s
    if isinstance(s, str | Path):
        if str(s) in BUILTINS:
            return Scenario.builtin(str(s))
        if isinstance(s, str) and not Path(s).exists() and not s.endswith(".toml"):
            raise InvalidInput(
                f"scenario: {s!r} is neither a built-in scenario ({', '.join(BUILTINS)}) nor a TOML file"
            )
        return Scenario.from_toml(s)
    if isinstance(s, Mapping):
        return Scenario.from_dict(s)
    raise InvalidInput(f"scenario: must be a Scenario, a built-in name, a TOML path or a dict, got {type(s).__name__}")


class Scenario:
    """One closed-loop experiment; every key and its default are listed in ``docs/schema.md``."""

    def __init__(self, data: Mapping[str, Any] | None = None) -> None:
        self._d = self._normalise({} if data is None else data)

    # -- constructors --------------------------------------------------------------------------------

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Scenario:
        """A scenario from a dict of the TOML structure; missing keys take their defaults."""
        return cls(data)

    @classmethod
    def from_toml(cls, path: str | Path) -> Scenario:
        """A scenario from a TOML file (UTF-8); its ``base``, if a file, is read relative to it."""
        return cls(with_base(read_toml(path), Path(path).parent))

    @classmethod
    def builtin(cls, name: str) -> Scenario:
        """One of the built-in scenarios (`BUILTIN_NAMES`): ``nominal``, ``rig``, ``rig_no_observer``, ``rig_hard``,
        ``rig_hard_no_observer``."""
        if name not in BUILTINS:
            raise InvalidInput(f"scenario: unknown built-in {name!r} (known: {', '.join(BUILTINS)})")
        return cls(BUILTINS[name])

    # -- access --------------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The full scenario with every default filled in (``from_dict(s.to_dict())`` gives ``s`` back)."""
        return copy.deepcopy(self._d)

    def resolved(self) -> dict[str, Any]:
        """`to_dict` with the trajectory resolved to ``{x0, p_mean0, moves}`` (a preset replaced by its
        moves): the form the Rust core reads."""
        d = self.to_dict()
        d["trajectory"] = resolve_trajectory(d["trajectory"])
        return d

    @property
    def name(self) -> str:
        """The scenario's name."""
        return self._d["name"]

    @property
    def duration(self) -> float:
        """Simulated time, s."""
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
        valve's other keys); ``trajectory``, ``force_map`` and ``volume_map`` are replaced whole, as are
        plain values. ``pressure_weights`` and ``pressure_bandwidth`` replace each other. A new
        ``controller.preset`` changes the settings still at the old preset's values (see `set_preset`).
        """
        d = self.to_dict()
        c = sections.get("controller")
        if isinstance(c, Mapping) and "preset" in c:
            set_preset(d["controller"], c["preset"])
        if isinstance(c, Mapping):
            if "pressure_weights" in c:
                d["controller"].pop("pressure_bandwidth", None)
            if "pressure_bandwidth" in c:
                d["controller"].pop("pressure_weights", None)
        return Scenario(_merge(d, sections))

    # -- validation ----------------------------------------------------------------------------------

    @staticmethod
    def _normalise(data: Mapping[str, Any]) -> dict[str, Any]:
        if isinstance(data, Mapping):
            data = with_base(data)
        c = data.get("controller", {}) if isinstance(data, Mapping) else {}
        if isinstance(c, Mapping) and "pressure_weights" in c and "pressure_bandwidth" in c:
            raise InvalidInput("controller.pressure_weights: give either pressure_weights or pressure_bandwidth")
        if isinstance(data, Mapping) and isinstance(c, Mapping):
            data = {**data, "controller": _with_preset(c)}
        out = normalise_table(data, "", skip=("trajectory",))
        if "pressure_weights" in out["controller"]:
            out["controller"].pop("pressure_bandwidth")
        out["trajectory"] = normalise_trajectory(data.get("trajectory", {"preset": "paper"}), "trajectory")
        if "duration" not in out:
            out["duration"] = round(trajectory_end(out["trajectory"]) + 2.0, 9)
        # Rules that relate several keys (sample grid, horizon bounds, maps valid on the stroke, run length
        # and memory bounds): the Rust core checks them and names the key.
        resolved = {**out, "trajectory": resolve_trajectory(out["trajectory"])}
        _core.check_scenario(resolved)
        ctrl = out["controller"]
        Trajectory(out["trajectory"]).check_pressures(tuple(ctrl["pressure_limits"]), ctrl["model"])
        return out
