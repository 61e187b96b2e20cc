"""The scenario schema: every key of a scenario with its type, unit, default, range or choices and one line
of doc, as the Rust core defines it (`pm_axis._core.schema()`). It is the one source of the keys: scenarios
are normalised and checked by it (`normalise_table`), defaults come from it, and the reference table in
``docs/schema.md`` is printed from it (`markdown`, ``pm-axis schema --markdown``).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from typing import Any

from . import _core
from .errors import InvalidInput

__all__ = ["KEYS", "key", "children", "defaults", "normalise_table", "markdown", "as_json", "check_value"]

#: Every key by dotted path, in the schema's order (members of a list of tables are ``list[].name``).
KEYS: dict[str, dict[str, Any]] = {k["path"]: k for k in _core.schema()}

#: Keys that were replaced, with the key to use instead.
RENAMED = {"controller.model_mass": "controller.model.mass"}

#: Keys without a default that may be left out (derived, alternatives, or one of a pair).
_OPTIONAL = {
    "base",
    "duration",
    "faults[].channel",
    "controller.pressure_weights",
    "trajectory.moves[].x",
    "trajectory.moves[].p_mean",
}


def key(path: str) -> dict[str, Any]:
    """The schema entry of ``path`` (``KeyError`` if there is none)."""
    return KEYS[path]


def _parent(path: str) -> str:
    return path.rsplit(".", 1)[0] if "." in path else ""


def children(path: str) -> list[str]:
    """The member keys of the table at ``path`` (``""``: the top level)."""
    return [p for p in KEYS if _parent(p) == path]


def _name(path: str) -> str:
    return path.rsplit(".", 1)[-1]


def defaults(path: str) -> dict[str, Any]:
    """The table at ``path`` with every member that has a default (tables filled in recursively)."""
    out: dict[str, Any] = {}
    for p in children(path):
        k = KEYS[p]
        if "default" in k:
            out[_name(p)] = copy.deepcopy(k["default"])
        elif k["kind"] == "table" and p not in _OPTIONAL:
            out[_name(p)] = defaults(p)
    return out


def _range_text(r: list[Any] | tuple[Any, ...]) -> str:
    lo, lo_in, hi, hi_in = r
    return f"{'[' if lo_in else '('}{lo:g}, {hi:g}{']' if hi_in else ')'}"


def _in_range(x: float, r: list[Any] | tuple[Any, ...] | None) -> bool:
    if r is None:
        return True
    lo, lo_in, hi, hi_in = r
    return (x >= lo if lo_in else x > lo) and (x <= hi if hi_in else x < hi)


def _number(v: Any, shown: str, r: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise InvalidInput(f"{shown}: must be a number, got {type(v).__name__} {v!r}")
    f = float(v)
    if not math.isfinite(f):
        raise InvalidInput(f"{shown}: must be finite, got {v!r}")
    if not _in_range(f, r):
        raise InvalidInput(f"{shown}: must be within {_range_text(r)}, got {v!r}")
    return f


def _integer(v: Any, shown: str, r: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise InvalidInput(f"{shown}: must be an integer, got {type(v).__name__} {v!r}")
    if not _in_range(v, r):
        raise InvalidInput(f"{shown}: must be within {_range_text(r)}, got {v}")
    return v


def _choice(v: Any, shown: str, choices: list[str]) -> str:
    if not isinstance(v, str) or v not in choices:
        raise InvalidInput(f"{shown}: must be one of {', '.join(map(repr, choices))}, got {v!r}")
    return v


def _list(v: Any, shown: str) -> list[Any]:
    if not isinstance(v, list | tuple):
        raise InvalidInput(f"{shown}: must be a list, got {type(v).__name__}")
    return list(v)


def check_value(path: str, v: Any, shown: str | None = None) -> Any:
    """``v`` checked and normalised as the key at ``path`` (``shown`` names it in errors)."""
    k = KEYS[path]
    shown = shown or path
    kind, r = k["kind"], k["range"]
    if kind == "float":
        return _number(v, shown, r)
    if kind == "int":
        return _integer(v, shown, r)
    if kind == "bool":
        if not isinstance(v, bool):
            raise InvalidInput(f"{shown}: must be true or false, got {v!r}")
        return v
    if kind == "string":
        if not isinstance(v, str):
            raise InvalidInput(f"{shown}: must be a string, got {v!r}")
        return v
    if kind == "choice":
        return _choice(v, shown, k["choices"])
    if kind == "list of floats":
        items = _list(v, shown)
        if len(items) != k["length"]:
            raise InvalidInput(f"{shown}: must be a list of {k['length']} numbers, got {len(items)}")
        return [_number(x, f"{shown}[{i}]", r) for i, x in enumerate(items)]
    if kind == "list of ints":
        return [_integer(x, f"{shown}[{i}]", r) for i, x in enumerate(_list(v, shown))]
    if kind == "table":
        return normalise_table(v, path, shown)
    if kind == "name or table":
        if isinstance(v, str):
            return _choice(v, shown, k["choices"])
        if not isinstance(v, Mapping):
            raise InvalidInput(f"{shown}: must be one of {', '.join(map(repr, k['choices']))} or a table")
        return normalise_table(v, path, shown)
    if kind == "bool or table":
        if v is False:
            return False
        if v is True:
            return defaults(path)
        if not isinstance(v, Mapping):
            raise InvalidInput(f"{shown}: must be true, false or a table, got {v!r}")
        return normalise_table(v, path, shown)
    if kind == "false or float":
        if v is False:
            return False
        if v is True:
            raise InvalidInput(f"{shown}: give a number (the weight) or false")
        return _number(v, shown, r)
    if kind == "list of tables":
        return [normalise_table(x, f"{path}[]", f"{shown}[{i}]") for i, x in enumerate(_list(v, shown))]
    raise AssertionError(f"unknown kind {kind}")  # pragma: no cover


def normalise_table(v: Any, path: str, shown: str | None = None, skip: tuple[str, ...] = ()) -> dict[str, Any]:
    """The table at ``path`` checked key by key (unknown keys, types, ranges, choices) with every default
    filled in; raises `InvalidInput` naming the key. Members in ``skip`` are left to the caller (accepted,
    neither checked nor filled in)."""
    shown = path if shown is None else shown
    if not isinstance(v, Mapping):
        raise InvalidInput(f"{shown or 'scenario'}: must be a table, got {type(v).__name__}")
    names = {_name(p): p for p in children(path)}
    prefix = f"{shown}." if shown else ""
    for k in v:
        if k not in names:
            full = f"{path}.{k}" if path else str(k)
            if full in RENAMED:
                raise InvalidInput(f"{prefix}{k}: was replaced by {RENAMED[full]}")
            raise InvalidInput(f"{prefix or 'scenario.'}{k}: unknown key (known: {', '.join(names)})")
    out: dict[str, Any] = {}
    for name, p in names.items():
        if p in skip:
            continue
        k = KEYS[p]
        if name in v:
            out[name] = check_value(p, v[name], prefix + name)
        elif "default" in k:
            out[name] = copy.deepcopy(k["default"])
        elif k["kind"] == "table" and p not in _OPTIONAL:
            out[name] = normalise_table({}, p, prefix + name)
        elif p not in _OPTIONAL:
            raise InvalidInput(f"{prefix}{name}: missing")
    return out


def _default_text(k: dict[str, Any]) -> str:
    if "default" not in k:
        return ""
    d = k["default"]
    if isinstance(d, bool):
        return "true" if d else "false"
    if isinstance(d, str):
        return f'"{d}"'
    if isinstance(d, float):
        return f"{d:g}"
    return str(d).replace("'", '"')


def _allowed_text(k: dict[str, Any]) -> str:
    parts = []
    if k["choices"]:
        parts.append(" \\| ".join(f'"{c}"' for c in k["choices"]))
    if k["range"] is not None:
        parts.append(_range_text(k["range"]))
    if k["length"]:
        parts.append(f"{k['length']} items")
    return "; ".join(parts)


def as_json() -> list[dict[str, Any]]:
    """Every key as a list of dicts (path, kind, unit, default, range, choices, length, doc)."""
    return copy.deepcopy(list(KEYS.values()))


def markdown(prefix: str = "") -> str:
    """The reference table of every scenario key (``pm-axis schema --markdown``), or of the keys under
    ``prefix`` (e.g. ``"supervisor"``: the table and its members)."""
    lines = [
        "| key | type | unit | default | allowed | what it does |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for p, k in KEYS.items():
        if prefix and not (p == prefix or p.startswith((f"{prefix}.", f"{prefix}[]"))):
            continue
        cells = [f"`{p}`", k["kind"], k["unit"], _default_text(k), _allowed_text(k), k["doc"].replace("|", "\\|")]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
