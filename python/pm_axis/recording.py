"""Recordings of runs read back: `read(path) -> Recording` (docs/recording.md).

A recording is an MCAP file written by `simulate(..., record=...)` (and the runner): JSON messages on the
topics of `TOPICS` (``/pm_axis/measurement``, ``/pm_axis/command``, ...), the resolved scenario, the
pm-axis version and the start time as the ``pm_axis.run`` metadata, and at a clean end the run's own
metrics as ``pm_axis.metrics``. The file is read record by record with the upstream ``mcap`` package, so
a truncated file (a killed run) gives every sample up to its last complete chunk and says that it was
truncated. Reading needs the ``record`` extra (``mcap``, ``lz4``, ``pandas``).

`Recording.metrics()` recomputes the metrics of `pm_axis.simulation.METRICS` from the recorded samples with
the core's own accumulator (`_core.metrics_of`): the truth plant state in a simulation, the measurement of
a real run; at ``record_interval`` equal to the inner sample time they equal `simulate`'s metrics.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import _core
from .errors import InvalidInput
from .identify import RigData
from .scenario import Scenario
from .simulation import SimResult

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["TOPICS", "Recording", "read"]

#: The topics of a recording: (topic, schema, what it holds, [(field, kind, unit, meaning)]).
TOPICS = _core.recording_topics()

_NAMES = {t[0] for t in TOPICS}


@dataclass
class Recording:
    """A recording read back: its messages per topic, the run's metadata and stored metrics."""

    path: Path
    scenario: Scenario
    version: str
    start_time_ns: int
    inner_sample_time: float
    nmpc_ratio: int
    source: str
    truncated: bool
    stored_metrics: dict[str, Any] | None
    rows: dict[str, list[dict[str, Any]]] = field(repr=False)
    #: What the caller attached to the run (``record_meta=``, e.g. an identification program's ``name`` and
    #: ``purpose``), the ``pm_axis.user`` metadata.
    meta: dict[str, str] = field(default_factory=dict)

    @property
    def topics(self) -> list[str]:
        """The topics that hold messages, in the order of `TOPICS`."""
        return [t[0] for t in TOPICS if self.rows.get(t[0])]

    def frame(self, topic: str) -> pd.DataFrame:
        """The messages of ``topic`` (``/pm_axis/measurement`` or its last part ``measurement``) as a pandas
        DataFrame indexed by time ``t`` (s); null numbers read as NaN."""
        import pandas as pd

        name = topic if topic.startswith("/") else f"/pm_axis/{topic}"
        if name not in _NAMES:
            raise InvalidInput(f"topic: must be one of {', '.join(sorted(_NAMES))}, got {topic!r}")
        rows = self.rows.get(name, [])
        fields = next(t[3] for t in TOPICS if t[0] == name)
        df = pd.DataFrame.from_records(rows, columns=[f[0] for f in fields])
        for f in fields:
            if f[1] == "number":
                df[f[0]] = df[f[0]].astype(np.float64)
        return df.set_index("t")

    def metrics(self) -> dict[str, Any]:
        """The metrics recomputed from the recorded samples (the truth state where recorded, else the
        measurement) by the core's accumulator."""
        ref = self.frame("reference")
        meas = self.frame("measurement")
        truth = self.frame("truth")
        if len(truth):
            x, p_l, p_r = truth["x"], truth["p_l"], truth["p_r"]
            end_stop = bool(truth["end_stop_hit"].iloc[-1])
        else:
            x, p_l, p_r = meas["x_s"], meas["p_l"], meas["p_r"]
            end_stop = False
        sup = self.frame("supervisor")
        level_max = int(sup["level"].max()) if len(sup) else 0
        duration = float(self.scenario["duration"])
        return _core.metrics_of(
            [int(k) for k in meas["k"]],
            list(meas.index.to_numpy(np.float64)),
            list(x.to_numpy(np.float64)),
            list(p_l.to_numpy(np.float64)),
            list(p_r.to_numpy(np.float64)),
            list(ref["x_d"].to_numpy(np.float64)),
            list(ref["p_mean_d"].to_numpy(np.float64)),
            self.nmpc_ratio,
            duration,
            end_stop,
            level_max,
        )

    def to_result(self) -> SimResult:
        """The recording as a `pm_axis.SimResult` (for `pm_axis.plots.fig4` and the tables): the truth state
        where recorded, else the measurement; the metrics recomputed (`metrics`)."""
        meas, cmd, ref, ctrl = (self.frame(n) for n in ("measurement", "command", "reference", "controller"))
        truth = self.frame("truth")
        src = truth if len(truth) else meas.rename(columns={"x_s": "x", "v_s": "v"})

        def col(df: pd.DataFrame, name: str) -> np.ndarray:
            return df[name].to_numpy(np.float64)

        x, p_l, p_r = col(src, "x"), col(src, "p_l"), col(src, "p_r")
        ex, ep = _core.errors_of(list(x), list(p_l), list(p_r), list(col(ref, "x_d")), list(col(ref, "p_mean_d")))
        return SimResult(
            scenario=self.scenario,
            t=meas.index.to_numpy(np.float64),
            x=x,
            v=col(src, "v"),
            p_l=p_l,
            p_r=p_r,
            x_ref=col(ref, "x_d"),
            p_mean_ref=col(ref, "p_mean_d"),
            f_hat=col(ctrl, "f_hat"),
            valve_l=col(cmd, "s_l"),
            valve_r=col(cmd, "s_r"),
            metrics=self.metrics(),
            timing={},
            extra={"ex_mm": np.asarray(ex), "ep_bar": np.asarray(ep)},
        )

    def to_rigdata(self, purpose: str | None = None, name: str | None = None) -> RigData:
        """The recorded measurements and commands as `pm_axis.identify.RigData`, for ``purpose``'s fit.

        Without ``purpose`` or ``name``: the ``purpose`` and ``program`` of `meta` (what the runner stores for an
        identification program, ``record_meta={"program": ..., "purpose": ...}``), else ``closed_loop`` (any run
        of the closed loop: a recording always is one) and the file's stem.
        """
        meas, cmd = self.frame("measurement"), self.frame("command")
        return RigData(
            name=name or self.meta.get("program") or self.path.stem,
            purpose=purpose or self.meta.get("purpose") or "closed_loop",
            t=meas.index.to_numpy(np.float64),
            x=meas["x_s"].to_numpy(np.float64),
            v=meas["v_s"].to_numpy(np.float64),
            p_l=meas["p_l"].to_numpy(np.float64),
            p_r=meas["p_r"].to_numpy(np.float64),
            s_l=cmd["s_l"].to_numpy(np.float64),
            s_r=cmd["s_r"].to_numpy(np.float64),
            meta={"recording": str(self.path), "source": self.source},
        )


def _mcap() -> Any:
    try:
        from mcap.stream_reader import StreamReader
    except ImportError as e:  # pragma: no cover - depends on the installed extras
        raise InvalidInput("recording: reading needs the 'record' extra (pip install 'pm-axis[record]')") from e
    return StreamReader


def read(path: str | Path) -> Recording:
    """Read the recording at ``path``. `pm_axis.InvalidInput` for a missing file, a file that is not MCAP or
    an MCAP file without pm-axis topics."""
    from mcap import records as r

    p = Path(path)
    if not p.is_file():
        raise InvalidInput(f"recording: {p} does not exist")
    with p.open("rb") as fh:
        if fh.read(8) != b"\x89MCAP0\r\n":
            raise InvalidInput(f"recording: {p} is not an MCAP file")
    topics: dict[int, str] = {}
    rows: dict[str, list[dict[str, Any]]] = {}
    meta: dict[str, dict[str, str]] = {}
    complete = False
    with p.open("rb") as fh:
        reader = _mcap()(fh)
        try:
            for rec in reader.records:
                if isinstance(rec, r.Channel):
                    topics[rec.id] = rec.topic
                elif isinstance(rec, r.Message):
                    name = topics.get(rec.channel_id)
                    if name in _NAMES:
                        rows.setdefault(name, []).append(json.loads(rec.data))
                elif isinstance(rec, r.Metadata):
                    meta[rec.name] = dict(rec.metadata)
                elif isinstance(rec, r.Footer):
                    complete = True
        except Exception:  # noqa: BLE001 - any failure past the last complete record is a truncation
            complete = False
    run = meta.get("pm_axis.run")
    if run is None or not (set(topics.values()) & _NAMES):
        raise InvalidInput(f"recording: {p} is an MCAP file without pm-axis topics")
    stored = meta.get("pm_axis.metrics")
    return Recording(
        path=p,
        scenario=Scenario.from_dict(json.loads(run["scenario"])),
        version=run.get("version", ""),
        start_time_ns=int(run.get("start_time_ns", "0")),
        inner_sample_time=float(run["inner_sample_time"]),
        nmpc_ratio=int(run["nmpc_ratio"]),
        source=run.get("source", ""),
        truncated=not complete,
        stored_metrics=json.loads(stored["json"]) if stored else None,
        rows=rows,
        meta=meta.get("pm_axis.user", {}),
    )
