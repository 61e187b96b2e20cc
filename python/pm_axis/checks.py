"""Type checks of scenario values: each raises `InvalidInput` naming the key. Values are checked by the Rust
core where it has them (one validation); these only make sure the types are right."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from .errors import InvalidInput

__all__ = ["num", "pos", "nonneg", "int_", "bool_", "choice", "str_", "table"]


def num(v: Any, key: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise InvalidInput(f"{key}: must be a number, got {type(v).__name__} {v!r}")
    f = float(v)
    if not math.isfinite(f):
        raise InvalidInput(f"{key}: must be finite, got {v!r}")
    return f


def pos(v: Any, key: str) -> float:
    f = num(v, key)
    if f <= 0:
        raise InvalidInput(f"{key}: must be > 0, got {v!r}")
    return f


def nonneg(v: Any, key: str) -> float:
    f = num(v, key)
    if f < 0:
        raise InvalidInput(f"{key}: must be >= 0, got {v!r}")
    return f


def int_(v: Any, key: str, lo: int | None = None, hi: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise InvalidInput(f"{key}: must be an integer, got {type(v).__name__} {v!r}")
    if lo is not None and v < lo:
        raise InvalidInput(f"{key}: must be >= {lo}, got {v}")
    if hi is not None and v > hi:
        raise InvalidInput(f"{key}: must be <= {hi}, got {v}")
    return v


def bool_(v: Any, key: str) -> bool:
    if not isinstance(v, bool):
        raise InvalidInput(f"{key}: must be true or false, got {v!r}")
    return v


def choice(*options: str) -> Callable[[Any, str], str]:
    def check(v: Any, key: str) -> str:
        if v not in options:
            raise InvalidInput(f"{key}: must be one of {', '.join(map(repr, options))}, got {v!r}")
        return v

    return check


def str_(v: Any, key: str) -> str:
    if not isinstance(v, str):
        raise InvalidInput(f"{key}: must be a string, got {v!r}")
    return v


def table(v: Any, key: str, allowed: Mapping[str, Any]) -> dict[str, Any]:
    if not isinstance(v, Mapping):
        raise InvalidInput(f"{key}: must be a table, got {type(v).__name__}")
    for k in v:
        if k not in allowed:
            raise InvalidInput(f"{key}.{k}: unknown key (known: {', '.join(allowed)})")
    return dict(v)
