"""Scenarios: one closed-loop experiment each (truth plant, sensors, controller settings, trajectory).

Read from TOML or a dict of the same structure. Every key is optional; an empty scenario is ``nominal``.
Keys, units, defaults and ranges are the schema's (`pm_axis.schema`, listed in ``docs/schema.md``): an
unknown key, a wrong type or a bad value raises `InvalidInput` naming the key, so that a typo is never
silently ignored. Rules that relate several keys are checked by the Rust core, which names the key too.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from . import _core
from .errors import InvalidInput
from .schema import defaults
from .trajectory import resolve_trajectory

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

#: The built-in scenarios as the keys they set (everything else is the default), as the core defines them
#: (`pm_core::scenario_file`).
BUILTINS: dict[str, dict[str, Any]] = _core.builtin_scenarios()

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

#: The controller presets (``controller.preset``), as the core defines them: ``paper`` is the paper's
#: settings (the schema's defaults); ``tuned`` was found by ``pm-axis tune`` (the worst max |e_x| over its
#: training set of robustness cases), and its held-out and rig figures are in docs/robustness.md.
CONTROLLER_PRESETS: dict[str, dict[str, Any]] = _core.controller_presets()

#: The keys a controller preset sets (``controller.preset``): the settings `pm-axis tune` searches.
PRESET_KEYS = tuple(CONTROLLER_PRESETS["paper"])


_PRESET_NAMES = ", ".join(map(repr, CONTROLLER_PRESETS))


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


def _merge(base: Mapping[str, Any], new: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = _core.merge(base, new)
    return out


def with_base(data: Mapping[str, Any], root: Path | None = None) -> dict[str, Any]:
    """``data`` over the keys of its ``base`` (a built-in name, or a scenario file relative to ``root``, which
    may have a base of its own), merged as `Scenario.replace` merges; without ``base``, ``data`` itself."""
    out: dict[str, Any] = _core.with_base(data, None if root is None else str(root))
    return out


def parse_toml(raw: bytes, label: str) -> dict[str, Any]:
    """The TOML document in ``raw`` (UTF-8); `InvalidInput` starting with ``label`` if it is not."""
    out: dict[str, Any] = _core.parse_toml(raw, label)
    return out


def read_toml(path: str | Path, label: str | None = None) -> dict[str, Any]:
    """The TOML file at ``path``; `InvalidInput` naming the file (or ``label``) if it cannot be read or parsed.
    The one reader of scenario and campaign files (the core's, as for the C interface)."""
    out: dict[str, Any] = _core.read_toml(str(path), label)
    return out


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
        self._d: dict[str, Any] = _core.normalise_scenario({} if data is None else data)

    # -- constructors --------------------------------------------------------------------------------

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Scenario:
        """A scenario from a dict of the TOML structure; missing keys take their defaults."""
        return cls(data)

    @classmethod
    def from_toml(cls, path: str | Path) -> Scenario:
        """A scenario from a TOML file (UTF-8); its ``base``, if a file, is read relative to it."""
        s = cls.__new__(cls)
        s._d = _core.scenario_file(str(path))
        return s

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
