"""The scenario schema: every key of a scenario with its type, unit, default, range or choices and one line
of doc, as the Rust core defines it (`pm_axis._core.schema()`). It is the one source of the keys: scenarios
are normalised and checked by it (`normalise_table`), defaults come from it, and the reference table in
``docs/schema.md`` is printed from it (`markdown`, ``pm-axis schema --markdown``).
"""

from __future__ import annotations

import copy
from typing import Any

from . import _core

__all__ = ["KEYS", "key", "children", "defaults", "normalise_table", "markdown", "as_json", "check_value"]

#: Every key by dotted path, in the schema's order (members of a list of tables are ``list[].name``).
KEYS: dict[str, dict[str, Any]] = {k["path"]: k for k in _core.schema()}


def key(path: str) -> dict[str, Any]:
    """The schema entry of ``path`` (``KeyError`` if there is none)."""
    return KEYS[path]


def _parent(path: str) -> str:
    return path.rsplit(".", 1)[0] if "." in path else ""


def children(path: str) -> list[str]:
    """The member keys of the table at ``path`` (``""``: the top level)."""
    return [p for p in KEYS if _parent(p) == path]


def defaults(path: str) -> dict[str, Any]:
    """The table at ``path`` with every member that has a default (tables filled in recursively)."""
    out: dict[str, Any] = _core.defaults(path)
    return out


def check_value(path: str, v: Any, shown: str | None = None) -> Any:
    """``v`` checked and normalised as the key at ``path`` (``shown`` names it in errors); the core's
    check (`pm_core::scenario_file`), the same for TOML files, dicts and the C interface."""
    return _core.check_value(path, v, shown)


def normalise_table(v: Any, path: str, shown: str | None = None, skip: tuple[str, ...] = ()) -> dict[str, Any]:
    """The table at ``path`` checked key by key (unknown keys, types, ranges, choices) with every default
    filled in; raises `InvalidInput` naming the key. Members in ``skip`` are left to the caller (accepted,
    neither checked nor filled in)."""
    out: dict[str, Any] = _core.normalise_table(v, path, shown, list(skip))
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
        parts.append(str(_core.range_text(k["path"])))  # the core's notation, as in its error messages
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
