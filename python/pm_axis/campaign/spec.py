"""`Campaign`: a base scenario, a grid and samples of its keys, ``n`` and a seed; run ``i`` of it (a `Job`)
depends on these and ``i`` only."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import schema
from ..errors import InvalidInput
from ..scenario import Scenario, as_scenario, read_toml
from .keys import (
    SEED_KEY,
    Draw,
    assign,
    check_key,
    check_scalable,
    column_value,
    factor_column,
    get_value,
    grid_value,
    parse_distribution,
)

__all__ = ["Campaign", "Job"]


@dataclass(frozen=True)
class Job:
    """One run of a campaign: its index, the values of the varied keys, and its scenario dict."""

    index: int
    varied: dict[str, Any]
    scenario: dict[str, Any]


@dataclass
class Campaign:
    """A campaign: ``base`` (a scenario, a built-in name, a TOML path or a dict) run over ``grid`` (dotted
    key -> list of values; the full product), ``samples`` (dotted key -> distribution) with ``n`` samples per
    grid point, all drawn from ``seed``. With neither grid nor samples it is ``n`` runs of the base that
    differ in ``sensors.seed``."""

    base: Any = "rig"
    grid: Mapping[str, Sequence[Any]] = field(default_factory=dict)
    samples: Mapping[str, Any] = field(default_factory=dict)
    n: int = 1
    seed: int = 0
    name: str = ""

    def __post_init__(self) -> None:
        self._base = as_scenario(self.base)
        if isinstance(self.n, bool) or not isinstance(self.n, int) or not 1 <= self.n <= 10_000_000:
            raise InvalidInput(f"campaign.n: must be an integer in [1, 1e7], got {self.n!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InvalidInput(f"campaign.seed: must be an integer >= 0, got {self.seed!r}")
        if not isinstance(self.grid, Mapping) or not isinstance(self.samples, Mapping):
            raise InvalidInput("campaign: grid and samples must be tables of dotted key -> values")
        self._grid: list[tuple[str, list[tuple[Any, bool]]]] = []
        for k, values in self.grid.items():
            check_key(k, "grid")
            if not isinstance(values, list | tuple) or not values:
                raise InvalidInput(f"grid.{k}: must be a non-empty list of values")
            parsed = [grid_value(v, f"grid.{k}[{i}]") for i, v in enumerate(values)]
            if len({rel for _, rel in parsed}) > 1:
                raise InvalidInput(
                    f"grid.{k}: mixes scale factors ('x0.5') and values; its column holds one or the other"
                )
            for i, (v, rel) in enumerate(parsed):
                if rel:
                    check_scalable(k, "grid")
                elif k != "controller.preset":
                    schema.check_value(k, v, f"grid.{k}[{i}]")
            self._grid.append((k, parsed))
        self._samples: list[tuple[str, Draw]] = []
        for k, spec in self.samples.items():
            check_key(k, "samples")
            if k in self.grid:
                raise InvalidInput(f"samples.{k}: is also a grid key")
            d = parse_distribution(spec, f"samples.{k}")
            if d.relative:
                check_scalable(k, "samples")
            elif d.kind == "choice":
                for i, v in enumerate(d.params):
                    if k != "controller.preset":
                        schema.check_value(k, v, f"samples.{k}.choice[{i}]")
            elif schema.KEYS[k]["kind"] not in ("float", "int", "false or float"):
                raise InvalidInput(f"samples.{k}: a {schema.KEYS[k]['kind']} key takes a choice, not {d.kind}")
            self._samples.append((k, d))
        self.name = self.name or self._base.name

    # -- construction ---------------------------------------------------------------------------------

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], root: Path | None = None) -> Campaign:
        """A campaign from a dict of the TOML structure: ``base`` (a built-in name, a TOML path relative to
        ``root``, or a scenario table), ``grid``, ``samples``, ``n``, ``seed``, ``name``; ``plot`` is
        accepted (read by the CLI)."""
        known = ("base", "grid", "samples", "n", "seed", "name", "plot")
        for k in data:
            if k not in known:
                raise InvalidInput(f"campaign.{k}: unknown key (known: {', '.join(known)})")
        base = data.get("base", "rig")
        if isinstance(base, str) and root is not None and base.endswith(".toml") and not Path(base).is_absolute():
            base = root / base
        return cls(
            base=base,
            grid=data.get("grid", {}),
            samples=data.get("samples", {}),
            n=data.get("n", 1),
            seed=data.get("seed", 0),
            name=data.get("name", ""),
        )

    @classmethod
    def from_toml(cls, path: str | Path) -> Campaign:
        """A campaign from a TOML file (see `from_dict`; a relative ``base`` path is read beside it)."""
        p = Path(path)
        data = read_toml(p)
        try:
            return cls.from_dict(data, root=p.parent)
        except InvalidInput as e:
            raise InvalidInput(f"{p}: {e}") from None

    # -- the runs ---------------------------------------------------------------------------------------

    @property
    def varied(self) -> list[str]:
        """The columns of the varied keys, in order (grid keys, sample keys, then ``sensors.seed``): a key's
        dotted path, or `factor_column` of it for a key varied by a scale factor (the column holds the
        factor, not the key's value)."""
        keys = [factor_column(k) if v[0][1] else k for k, v in self._grid]
        keys += [factor_column(k) if d.relative else k for k, d in self._samples]
        return keys if SEED_KEY in keys else [*keys, SEED_KEY]

    @property
    def grid_keys(self) -> list[str]:
        """The columns of the grid's keys, in order (see `varied`)."""
        return [factor_column(k) if v[0][1] else k for k, v in self._grid]

    def __len__(self) -> int:
        return math.prod(len(v) for _, v in self._grid) * self.n

    def job(self, index: int, arrays: bool = False) -> Job:
        """Run ``index``: grid point ``index // n`` (the grid's product in key order, the last key fastest)
        with sample ``index % n``; the scenario keeps ``record_interval`` only when ``arrays`` is asked."""
        if not 0 <= index < len(self):
            raise IndexError(f"run {index} of a campaign of {len(self)}")
        point, rest = divmod(index, self.n)
        d = self._base.to_dict()
        d["name"] = f"{self.name}#{index}"
        if not arrays:
            d["record_interval"] = 0.0
        varied: dict[str, Any] = {}
        for k, values in reversed(self._grid):
            point, j = divmod(point, len(values))
            v, rel = values[j]
            assign(d, k, v, rel)
            varied[factor_column(k) if rel else k] = v
        rng = np.random.default_rng([self.seed, index])
        for k, dist in self._samples:
            v = dist.sample(rng)
            assign(d, k, v, dist.relative)
            if dist.relative:
                varied[factor_column(k)] = v
            else:
                varied[k] = get_value(d, k)
        seed = int(rng.integers(0, 2**63 - 1))
        if SEED_KEY not in varied:
            d["sensors"]["seed"] = seed
            varied[SEED_KEY] = seed
        return Job(index, {k: column_value(varied[k]) for k in self.varied}, d)

    def jobs(self, arrays: bool = False) -> list[Job]:
        """Every run, in index order."""
        return [self.job(i, arrays) for i in range(len(self))]

    def scenario(self, index: int) -> Scenario:
        """Run ``index``'s scenario (with the base's ``record_interval``): to re-run one row alone."""
        return Scenario.from_dict(self.job(index, arrays=True).scenario)
