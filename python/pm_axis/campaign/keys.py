"""The varied keys of a campaign: a dotted key checked against the schema, its grid values and sample
distributions parsed, and a value (or a scale factor of the base value) set into a scenario dict."""

from __future__ import annotations

import copy
import difflib
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import schema
from ..errors import InvalidInput
from ..scenario import set_preset

__all__ = [
    "SEED_KEY",
    "Draw",
    "assign",
    "check_key",
    "check_scalable",
    "column_value",
    "factor_column",
    "get_value",
    "grid_value",
    "parse_distribution",
]

_DISTRIBUTIONS = ("uniform", "normal", "log_uniform", "choice")
_NUM = r"((?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)"
_SCALE = re.compile(rf"^x{_NUM}(?:\.\.{_NUM})?$")
_NUMERIC_KINDS = ("float", "int", "list of floats", "false or float")
_TABLE_KINDS = ("table", "bool or table", "name or table")
SEED_KEY = "sensors.seed"


@dataclass(frozen=True)
class Draw:
    """A parsed distribution: ``kind`` of _DISTRIBUTIONS, its parameters, and whether it scales the base."""

    kind: str
    params: tuple[Any, ...]
    relative: bool

    def sample(self, rng: np.random.Generator) -> Any:
        a = self.params
        if self.kind == "uniform":
            return float(rng.uniform(a[0], a[1]))
        if self.kind == "normal":
            return float(rng.normal(a[0], a[1]))
        if self.kind == "log_uniform":
            return float(math.exp(rng.uniform(math.log(a[0]), math.log(a[1]))))
        return copy.deepcopy(a[int(rng.integers(len(a)))])


def _number(v: Any, shown: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise InvalidInput(f"{shown}: must be a finite number, got {v!r}")
    return float(v)


def _pair(v: Any, shown: str) -> tuple[float, float]:
    if not isinstance(v, list | tuple) or len(v) != 2:
        raise InvalidInput(f"{shown}: must be a list of two numbers, got {v!r}")
    return _number(v[0], f"{shown}[0]"), _number(v[1], f"{shown}[1]")


def parse_distribution(spec: Any, shown: str, relative: bool = False) -> Draw:
    if isinstance(spec, str):
        m = _SCALE.match(spec)
        if not m or m.group(2) is None or relative:
            raise InvalidInput(f"{shown}: a scaling sample is written 'x<lo>..<hi>' (e.g. 'x0.7..1.3'), got {spec!r}")
        lo, hi = float(m.group(1)), float(m.group(2))
        spec = {"uniform": [lo, hi]}
        relative = True
    if not isinstance(spec, Mapping) or len(spec) != 1:
        raise InvalidInput(
            f"{shown}: a distribution is one of {{uniform = [lo, hi]}}, {{normal = [mean, sd]}}, "
            f"{{log_uniform = [lo, hi]}}, {{choice = [...]}}, {{scale = <distribution>}} or 'x<lo>..<hi>', "
            f"got {spec!r}"
        )
    (kind, args), *_ = spec.items()
    if kind == "scale" and not relative:
        d = parse_distribution(args, f"{shown}.scale", relative=True)
        return Draw(d.kind, d.params, True)
    if kind not in _DISTRIBUTIONS:
        raise InvalidInput(f"{shown}: unknown distribution {kind!r} (known: {', '.join(_DISTRIBUTIONS)}, scale)")
    where = f"{shown}.{kind}"
    if kind == "choice":
        if not isinstance(args, list | tuple) or not args:
            raise InvalidInput(f"{where}: must be a non-empty list of values")
        if relative:
            return Draw(kind, tuple(_number(x, f"{where}[{i}]") for i, x in enumerate(args)), True)
        return Draw(kind, tuple(args), False)
    a, b = _pair(args, where)
    if kind == "normal" and not b >= 0:
        raise InvalidInput(f"{where}: the standard deviation must be >= 0, got {b:g}")
    if kind in ("uniform", "log_uniform") and not a <= b:
        raise InvalidInput(f"{where}: needs lo <= hi, got [{a:g}, {b:g}]")
    if kind == "log_uniform" and not a > 0:
        raise InvalidInput(f"{where}: needs lo > 0, got {a:g}")
    if relative and kind != "normal" and not a >= 0:
        raise InvalidInput(f"{where}: a scale factor must be >= 0, got {a:g}")
    return Draw(kind, (a, b), relative)


def grid_value(v: Any, shown: str) -> tuple[Any, bool]:
    """A grid value and whether it is a scale factor (``"x0.5"``)."""
    if isinstance(v, str):
        m = _SCALE.match(v)
        if m and m.group(2) is None:
            return float(m.group(1)), True
    return copy.deepcopy(v), False


def check_key(k: Any, where: str) -> str:
    if not isinstance(k, str):
        raise InvalidInput(f"{where}: keys are dotted key paths (strings), got {k!r}")
    if k not in schema.KEYS:
        near = difflib.get_close_matches(k, list(schema.KEYS), n=3)
        hint = f" (did you mean {', '.join(near)}?)" if near else " (see docs/schema.md)"
        raise InvalidInput(f"{where}.{k}: unknown scenario key{hint}")
    if k.startswith("trajectory.") or k in ("trajectory", "name", "record_interval"):
        raise InvalidInput(f"{where}.{k}: a campaign cannot vary this key")
    return k


def check_scalable(key: str, where: str) -> None:
    kind = schema.KEYS[key]["kind"]
    if kind not in _NUMERIC_KINDS + _TABLE_KINDS:
        raise InvalidInput(f"{where}.{key}: a {kind} key cannot be scaled")


def _scaled(key: str, v: Any, f: float) -> Any:
    """``v`` (the value of ``key``) times ``f``: a number, a list of numbers, or every float member of a
    table (recursively); integer members (counts) and ``false`` (off) stay as they are."""
    kind = schema.KEYS[key]["kind"] if key in schema.KEYS else "float"
    if isinstance(v, bool) or isinstance(v, str):
        return v
    if isinstance(v, dict):
        return {k: _scaled(f"{key}.{k}", x, f) for k, x in v.items()}
    if kind == "int" or kind == "list of ints":
        return v
    if isinstance(v, int | float):
        return float(v) * f
    if isinstance(v, list):
        return [float(x) * f for x in v]
    return v


def get_value(d: dict[str, Any], key: str) -> Any:
    cur: Any = d
    for part in key.split("."):
        if not isinstance(cur, dict):
            return None
        cur = cur.get(part)
    return cur


def _set_value(d: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    cur = d
    for part in parts[:-1]:
        nxt = cur.get(part)
        if not isinstance(nxt, dict):
            nxt = {}
            cur[part] = nxt
        cur = nxt
    cur[parts[-1]] = value


def assign(d: dict[str, Any], key: str, value: Any, relative: bool) -> None:
    if key == "controller.preset":
        set_preset(d["controller"], value)
        return
    if relative:
        value = (
            _scaled(key, get_value(d, key), value)
            if schema.KEYS[key]["kind"] != "int"
            else int(round(get_value(d, key) * value))
        )
    elif schema.KEYS[key]["kind"] == "int" and isinstance(value, float) and value.is_integer():
        value = int(value)
    _set_value(d, key, value)


def factor_column(key: str) -> str:
    """The table column of ``key`` varied by a scale factor (``"x0.5"``, ``"x0.7..1.3"``): it holds the
    factor, so it is named for it (``"plant.friction factor"``), not for the key's value."""
    return f"{key} factor"


def column_value(v: Any) -> Any:
    return str(v) if isinstance(v, dict | list) else v
