"""Campaigns: many closed-loop runs of one base scenario, over a full grid of scenario keys, Monte Carlo
samples of them, or both (each grid point gets the ``n`` samples).

A key is named by its dotted path (``plant.mass``, ``plant.valve.sonic_conductance``, see
``docs/schema.md``). A grid value is a value of the key, or ``"x0.5"``: the base value times 0.5. A
sample is drawn from ``{"uniform": [lo, hi]}``, ``{"normal": [mean, sd]}``, ``{"log_uniform": [lo, hi]}``,
``{"choice": [a, b, ...]}``, or scales the base value: ``"x0.7..1.3"`` (a factor uniform in [0.7, 1.3]) or
``{"scale": <any numeric distribution>}``. Scaling a table key (``plant.friction``) scales every float
member of it (integer members such as ``plant.hysteresis.elements`` are counts and stay); a table that is
``false`` (off) stays off, since a zero force scaled is zero. A scaled integer key is rounded. The column
of a scaled key holds the factor.

Run ``i``'s scenario depends only on the campaign (base, grid, samples, ``n``, ``seed``) and ``i``: its
samples come from a generator seeded with ``(seed, i)``, and so does ``sensors.seed`` unless the campaign
varies that key itself (``grid = {"sensors.seed": [0]}`` holds it fixed). So the table is the same
whatever runs it: serially, on threads, on processes or on a Dask cluster.

`run` executes a campaign (the runs travel as scenario dicts and return their metrics) and returns a
`CampaignResult` whose ``table`` is a pandas DataFrame (``pip install 'pm-axis[campaign]'``).
"""

from __future__ import annotations

import copy
import difflib
import math
import os
import re
import sys
import time
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import Executor, Future, ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import schema
from .analysis import METRICS, divergence
from .errors import InvalidInput, PmAxisError, SolverError
from .scenario import Scenario, as_scenario, set_preset
from .simulation import ARRAYS, CancelToken, simulate

__all__ = ["Campaign", "CampaignInterrupted", "CampaignResult", "run", "run_one"]

#: The status of a row: ok; diverged (see docs/metrics.md); end_stop (the carriage hit an end stop);
#: invalid (the run's scenario was refused, the message names the key); failed (a solver error); error
#: (any other exception, named in the message).
STATUSES = ("ok", "diverged", "end_stop", "invalid", "failed", "error")

#: The columns of a row that vary from run to run of the same campaign (wall-clock).
TIMING_COLUMNS = ("wall_s",)

_DISTRIBUTIONS = ("uniform", "normal", "log_uniform", "choice")
_NUM = r"((?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)"
_SCALE = re.compile(rf"^x{_NUM}(?:\.\.{_NUM})?$")
_NUMERIC_KINDS = ("float", "int", "list of floats", "false or float")
_TABLE_KINDS = ("table", "bool or table", "name or table")
_SEED_KEY = "sensors.seed"


@dataclass(frozen=True)
class _Draw:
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


def _parse_distribution(spec: Any, shown: str, relative: bool = False) -> _Draw:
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
        d = _parse_distribution(args, f"{shown}.scale", relative=True)
        return _Draw(d.kind, d.params, True)
    if kind not in _DISTRIBUTIONS:
        raise InvalidInput(f"{shown}: unknown distribution {kind!r} (known: {', '.join(_DISTRIBUTIONS)}, scale)")
    where = f"{shown}.{kind}"
    if kind == "choice":
        if not isinstance(args, list | tuple) or not args:
            raise InvalidInput(f"{where}: must be a non-empty list of values")
        if relative:
            return _Draw(kind, tuple(_number(x, f"{where}[{i}]") for i, x in enumerate(args)), True)
        return _Draw(kind, tuple(args), False)
    a, b = _pair(args, where)
    if kind == "normal" and not b >= 0:
        raise InvalidInput(f"{where}: the standard deviation must be >= 0, got {b:g}")
    if kind in ("uniform", "log_uniform") and not a <= b:
        raise InvalidInput(f"{where}: needs lo <= hi, got [{a:g}, {b:g}]")
    if kind == "log_uniform" and not a > 0:
        raise InvalidInput(f"{where}: needs lo > 0, got {a:g}")
    if relative and kind != "normal" and not a >= 0:
        raise InvalidInput(f"{where}: a scale factor must be >= 0, got {a:g}")
    return _Draw(kind, (a, b), relative)


def _grid_value(v: Any, shown: str) -> tuple[Any, bool]:
    """A grid value and whether it is a scale factor (``"x0.5"``)."""
    if isinstance(v, str):
        m = _SCALE.match(v)
        if m and m.group(2) is None:
            return float(m.group(1)), True
    return copy.deepcopy(v), False


def _check_key(k: Any, where: str) -> str:
    if not isinstance(k, str):
        raise InvalidInput(f"{where}: keys are dotted key paths (strings), got {k!r}")
    if k not in schema.KEYS:
        near = difflib.get_close_matches(k, list(schema.KEYS), n=3)
        hint = f" (did you mean {', '.join(near)}?)" if near else " (see docs/schema.md)"
        raise InvalidInput(f"{where}.{k}: unknown scenario key{hint}")
    if k.startswith("trajectory.") or k in ("trajectory", "name", "record_interval"):
        raise InvalidInput(f"{where}.{k}: a campaign cannot vary this key")
    return k


def _scalable(key: str, where: str) -> None:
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


def _get(d: dict[str, Any], key: str) -> Any:
    cur: Any = d
    for part in key.split("."):
        if not isinstance(cur, dict):
            return None
        cur = cur.get(part)
    return cur


def _set(d: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    cur = d
    for part in parts[:-1]:
        nxt = cur.get(part)
        if not isinstance(nxt, dict):
            nxt = {}
            cur[part] = nxt
        cur = nxt
    cur[parts[-1]] = value


def _assign(d: dict[str, Any], key: str, value: Any, relative: bool) -> None:
    if key == "controller.preset":
        set_preset(d["controller"], value)
        return
    if relative:
        value = (
            _scaled(key, _get(d, key), value) if schema.KEYS[key]["kind"] != "int" else int(round(_get(d, key) * value))
        )
    elif schema.KEYS[key]["kind"] == "int" and isinstance(value, float) and value.is_integer():
        value = int(value)
    _set(d, key, value)


def _column_value(v: Any) -> Any:
    return str(v) if isinstance(v, dict | list) else v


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
            _check_key(k, "grid")
            if not isinstance(values, list | tuple) or not values:
                raise InvalidInput(f"grid.{k}: must be a non-empty list of values")
            parsed = [_grid_value(v, f"grid.{k}[{i}]") for i, v in enumerate(values)]
            for i, (v, rel) in enumerate(parsed):
                if rel:
                    _scalable(k, "grid")
                elif k != "controller.preset":
                    schema.check_value(k, v, f"grid.{k}[{i}]")
            self._grid.append((k, parsed))
        self._samples: list[tuple[str, _Draw]] = []
        for k, spec in self.samples.items():
            _check_key(k, "samples")
            if k in self.grid:
                raise InvalidInput(f"samples.{k}: is also a grid key")
            d = _parse_distribution(spec, f"samples.{k}")
            if d.relative:
                _scalable(k, "samples")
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
        from .scenario import read_toml

        p = Path(path)
        data = read_toml(p)
        try:
            return cls.from_dict(data, root=p.parent)
        except InvalidInput as e:
            raise InvalidInput(f"{p}: {e}") from None

    # -- the runs ---------------------------------------------------------------------------------------

    @property
    def varied(self) -> list[str]:
        """The varied keys, in column order (grid keys, sample keys, then ``sensors.seed``)."""
        keys = [k for k, _ in self._grid] + [k for k, _ in self._samples]
        return keys if _SEED_KEY in keys else [*keys, _SEED_KEY]

    @property
    def grid_keys(self) -> list[str]:
        """The grid's keys, in order."""
        return [k for k, _ in self._grid]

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
            _assign(d, k, v, rel)
            varied[k] = v
        rng = np.random.default_rng([self.seed, index])
        for k, dist in self._samples:
            v = dist.sample(rng)
            _assign(d, k, v, dist.relative)
            varied[k] = v if dist.relative else _get(d, k)
        seed = int(rng.integers(0, 2**63 - 1))
        if _SEED_KEY not in varied:
            d["sensors"]["seed"] = seed
            varied[_SEED_KEY] = seed
        return Job(index, {k: _column_value(varied[k]) for k in self.varied}, d)

    def jobs(self, arrays: bool = False) -> list[Job]:
        """Every run, in index order."""
        return [self.job(i, arrays) for i in range(len(self))]

    def scenario(self, index: int) -> Scenario:
        """Run ``index``'s scenario (with the base's ``record_interval``): to re-run one row alone."""
        return Scenario.from_dict(self.job(index, arrays=True).scenario)


def run_one(index: int, scenario: dict[str, Any], arrays: bool = False, cancel: Any = None) -> dict[str, Any]:
    """One run as a table row: status, message, the metrics (NaN if the run did not finish) and wall time;
    never raises but for a cancelled run (``KeyboardInterrupt``). What `run` sends to its workers."""
    t0 = time.perf_counter()
    row: dict[str, Any] = {"index": index}
    out: dict[str, Any] = {m.name: math.nan for m in METRICS}
    out["end_stop_hit"] = None
    status, message = "ok", ""
    result = None
    try:
        result = simulate(Scenario.from_dict(scenario), cancel=cancel)
    except InvalidInput as e:
        status, message = "invalid", str(e)
    except SolverError as e:
        status, message = "failed", str(e)
    except PmAxisError as e:
        status, message = "error", str(e)
    except Exception as e:  # a run must never end a campaign: the row says what went wrong
        status, message = "error", f"{type(e).__name__}: {e}"
    if result is not None:
        out = dict(result.metrics)
        d = divergence(out)
        if d:
            status = "end_stop" if out["end_stop_hit"] else "diverged"
            message = d
    row.update(out)
    row["status"] = status
    row["message"] = message
    row["wall_s"] = time.perf_counter() - t0
    if arrays and result is not None:
        row["_arrays"] = {k: getattr(result, k) for k in ARRAYS}
    return row


class CampaignInterrupted(KeyboardInterrupt):
    """Ctrl-C during `run`: the running simulations were stopped; ``result`` holds the finished rows."""

    def __init__(self, result: CampaignResult) -> None:
        super().__init__(f"campaign interrupted after {len(result.table)} of {len(result.campaign)} runs")
        self.result = result


def _is_dask_client(ex: Any) -> bool:
    return type(ex).__module__.startswith("distributed") and hasattr(ex, "gather") and hasattr(ex, "submit")


class _Bar:
    """A tqdm bar on a terminal, nothing otherwise."""

    def __init__(self, total: int, show: bool, desc: str) -> None:
        self._bar = None
        if show and sys.stderr.isatty():
            try:
                from tqdm import tqdm
            except ImportError:  # pragma: no cover - tqdm comes with the campaign extra
                return
            self._bar = tqdm(total=total, desc=desc, unit="run", file=sys.stderr)

    def update(self) -> None:
        if self._bar is not None:
            self._bar.update(1)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def run(
    c: Campaign,
    executor: Executor | str | Any | None = None,
    progress: bool = True,
    arrays: bool = False,
) -> CampaignResult:
    """Run every case of ``c`` and return its table.

    ``executor``: None, a local thread pool with one thread per core (`simulate` releases the GIL);
    ``"serial"``; any `concurrent.futures.Executor`; or a ``dask.distributed.Client``. ``arrays=True``
    keeps each run's recorded arrays (``result.arrays``); otherwise runs record none. A run that fails or
    diverges is a row with its status. Ctrl-C stops the running simulations and raises
    `CampaignInterrupted` holding the finished rows.
    """
    jobs = c.jobs(arrays)
    token = CancelToken()
    rows: list[dict[str, Any]] = []
    bar = _Bar(len(jobs), progress, c.name)
    own: Executor | None = None
    pending: list[Any] = []
    client: Any = executor if _is_dask_client(executor) else None
    try:
        if executor == "serial":
            for j in jobs:
                rows.append(run_one(j.index, j.scenario, arrays, token))
                bar.update()
        elif client is not None:
            from distributed import as_completed as dask_completed

            pending = [client.submit(run_one, j.index, j.scenario, arrays, pure=False) for j in jobs]
            for f in dask_completed(pending):
                rows.append(f.result())
                bar.update()
        else:
            if executor is None:
                own = ThreadPoolExecutor(max_workers=os.cpu_count() or 1, thread_name_prefix="pm-axis-campaign")
            elif isinstance(executor, str) or not isinstance(executor, Executor):
                raise InvalidInput(
                    "executor: must be None, 'serial', a concurrent.futures.Executor or a dask Client, "
                    f"got {executor!r}"
                )
            ex = own or executor
            assert isinstance(ex, Executor)
            # The cancel token is shared memory: it reaches threads, not other processes.
            tok = token if isinstance(ex, ThreadPoolExecutor) else None
            futs: list[Future[dict[str, Any]]] = [ex.submit(run_one, j.index, j.scenario, arrays, tok) for j in jobs]
            pending = futs
            for f in as_completed(futs):
                rows.append(f.result())
                bar.update()
    except KeyboardInterrupt:
        token.cancel()
        if client is not None:
            client.cancel(pending)
        else:
            for f in pending:
                f.cancel()
        if own is not None:
            own.shutdown(wait=True, cancel_futures=True)
        rows = _finished(rows, pending, client is not None)
        bar.close()
        raise CampaignInterrupted(CampaignResult(c, rows, interrupted=True)) from None
    finally:
        bar.close()
    if own is not None:
        own.shutdown(wait=True)
    return CampaignResult(c, rows)


def worst_table(table: Any, x: str, y: str, metric: str = "max_abs_ex_mm") -> Any:
    """`CampaignResult.worst` of a table (or a selection of its rows)."""
    for k in (x, y):
        if k not in table.columns:
            raise InvalidInput(f"heatmap: {k!r} is not a column of the table")
    t = table.copy()
    t[metric] = t[metric].astype(float).where(t["status"] == "ok", math.inf)
    return t.pivot_table(index=y, columns=x, values=metric, aggfunc="max")


def _finished(rows: list[dict[str, Any]], futures: list[Any], dask: bool) -> list[dict[str, Any]]:
    """``rows`` and every other run that finished (a run stopped by the cancel token has no row)."""
    have = {r["index"] for r in rows}
    out = list(rows)
    for f in futures:
        ok = f.status == "finished" if dask else f.done() and not f.cancelled() and f.exception() is None
        if ok:
            r = f.result()
            if r["index"] not in have:
                out.append(r)
    return out


class CampaignResult:
    """The rows of a campaign's runs: ``table`` (a pandas DataFrame in index order), ``arrays`` (index ->
    recorded arrays, when asked) and ``interrupted`` (Ctrl-C stopped it: the table holds the finished rows)."""

    def __init__(self, campaign: Campaign, rows: Iterable[dict[str, Any]], interrupted: bool = False) -> None:
        try:
            import pandas as pd
        except ImportError:
            raise PmAxisError("campaign tables need pandas: pip install 'pm-axis[campaign]'") from None
        self.campaign = campaign
        self.interrupted = interrupted
        rows = sorted(rows, key=lambda r: r["index"])
        self.arrays: dict[int, dict[str, Any]] = {r["index"]: r.pop("_arrays") for r in rows if "_arrays" in r}
        varied = campaign.varied
        records = []
        for r in rows:
            job = campaign.job(r["index"])
            records.append({"index": r["index"], **job.varied, **{k: v for k, v in r.items() if k != "index"}})
        columns = ["index", *varied, *(m.name for m in METRICS), "status", "message", *TIMING_COLUMNS]
        self.table = pd.DataFrame.from_records(records, columns=columns)

    def __len__(self) -> int:
        return len(self.table)

    def to_csv(self, path: str | Path) -> Path:
        """The table as CSV (no pandas index column)."""
        self.table.to_csv(path, index=False)
        return Path(path)

    def to_parquet(self, path: str | Path) -> Path:
        """The table as Parquet (needs pyarrow)."""
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise PmAxisError("Parquet output needs pyarrow: pip install pyarrow") from None
        t = self.table.copy()
        t["end_stop_hit"] = t["end_stop_hit"].astype("boolean")
        t.to_parquet(path, index=False)
        return Path(path)

    def worst(self, x: str, y: str, metric: str = "max_abs_ex_mm") -> Any:
        """``metric`` over the grid keys ``x`` (columns) and ``y`` (rows), the worst (largest) over every other
        key; a run that did not finish or diverged counts as infinite."""
        return worst_table(self.table, x, y, metric)

    def heatmap(
        self, x: str, y: str, metric: str = "max_abs_ex_mm", path: str | Path | None = None, ax: Any = None
    ) -> Any:
        """A heatmap of ``metric`` over two grid keys, the worst case over the other keys (`worst`);
        diverged or failed cells are marked. Saved to ``path`` if given; returns the figure."""
        from .plots_campaign import heatmap

        return heatmap(self.worst(x, y, metric), x, y, metric, path=path, ax=ax)

    def plot(self, x: str, y: str, hue: str | None = None, path: str | Path | None = None, ax: Any = None) -> Any:
        """``y`` against ``x``, one series per value of ``hue``; saved to ``path`` if given; returns the figure."""
        from .plots_campaign import scatter

        for k in (x, y, hue):
            if k is not None and k not in self.table.columns:
                raise InvalidInput(f"plot: {k!r} is not a column of the table")
        return scatter(self.table, x, y, hue, path=path, ax=ax)


def worst_of(rows: Any, metric: str = "max_abs_ex_mm") -> float:
    """The largest ``metric`` of campaign table rows, infinite if one of them did not finish or diverged."""
    return math.inf if (rows["status"] != "ok").any() else float(rows[metric].max())
