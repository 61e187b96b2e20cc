"""`CampaignResult`: the rows of a campaign's runs as a pandas table, its files (CSV, Parquet) and figures,
and the worst case of a metric over table rows."""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ..errors import InvalidInput, PmAxisError
from ..simulation import METRICS
from .keys import factor_column
from .spec import Campaign

__all__ = ["TIMING_COLUMNS", "CampaignResult", "worst_of", "worst_table"]

#: The columns of a row that vary from run to run of the same campaign (wall-clock).
TIMING_COLUMNS = ("wall_s",)


def column(table: Any, k: str, where: str) -> str:
    """The column of ``k``: ``k`` itself, or the factor column of a key varied by a scale factor."""
    if k in table.columns:
        return k
    if factor_column(k) in table.columns:
        return factor_column(k)
    raise InvalidInput(f"{where}: {k!r} is not a column of the table")


def worst_table(table: Any, x: str, y: str, metric: str = "max_abs_ex_mm") -> Any:
    """`CampaignResult.worst` of a table (or a selection of its rows); ``x`` and ``y`` name columns or the
    keys of factor columns."""
    x, y = column(table, x, "heatmap"), column(table, y, "heatmap")
    t = table.copy()
    t[metric] = t[metric].astype(float).where(t["status"] == "ok", math.inf)
    return t.pivot_table(index=y, columns=x, values=metric, aggfunc="max")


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
        from ..plots_campaign import heatmap

        return heatmap(self.worst(x, y, metric), x, y, metric, path=path, ax=ax)

    def plot(self, x: str, y: str, hue: str | None = None, path: str | Path | None = None, ax: Any = None) -> Any:
        """``y`` against ``x``, one series per value of ``hue``; saved to ``path`` if given; returns the figure."""
        from ..plots_campaign import scatter

        x, y = column(self.table, x, "plot"), column(self.table, y, "plot")
        hue = None if hue is None else column(self.table, hue, "plot")
        return scatter(self.table, x, y, hue, path=path, ax=ax)


def worst_of(rows: Any, metric: str = "max_abs_ex_mm") -> float:
    """The largest ``metric`` of campaign table rows, infinite if one of them did not finish or diverged."""
    return math.inf if (rows["status"] != "ok").any() else float(rows[metric].max())
