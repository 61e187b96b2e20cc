"""Recordings of runs read back: `read(path) -> Recording` (docs/recording.md).

A recording is an MCAP file written by `simulate(..., record=...)` (and the runner): JSON messages on the
topics of `TOPICS` (``/pm_axis/measurement``, ``/pm_axis/command``, ...), the resolved scenario, the
pm-axis version and the start time as the ``pm_axis.run`` metadata, and at a clean end the run's own
metrics as ``pm_axis.metrics``. The file is read by the core (`_core.read_recording`: the records in order,
the zstd chunks decompressed, the messages parsed into one column per field, the GIL released), so a
truncated file (a killed run) gives every sample up to its last complete chunk and says that it was
truncated. `Recording.frame` needs pandas (the ``record`` extra); everything else only numpy.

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
    #: Per topic, its fields' values in message order (numpy arrays; lists of texts).
    columns: dict[str, dict[str, Any]] = field(repr=False)
    #: The runner's counters at a clean end (``cycles``, ``overruns``, ``missed_deadlines``,
    #: ``recording_dropped``, ``period_us``, ``paced``; the ``pm_axis.runner`` metadata), else None.
    runner: dict[str, Any] | None = None
    #: What the caller attached to the run (``record_meta=``, e.g. an identification program's ``name`` and
    #: ``purpose``), the ``pm_axis.user`` metadata.
    meta: dict[str, str] = field(default_factory=dict)

    @property
    def topics(self) -> list[str]:
        """The topics that hold messages, in the order of `TOPICS`."""
        return [t[0] for t in TOPICS if len(self.columns[t[0]]["t"])]

    def _name(self, topic: str) -> str:
        name = topic if topic.startswith("/") else f"/pm_axis/{topic}"
        if name not in _NAMES:
            raise InvalidInput(f"topic: must be one of {', '.join(sorted(_NAMES))}, got {topic!r}")
        return name

    def column(self, topic: str, field: str) -> Any:
        """The values of ``field`` of ``topic`` in message order: a numpy array (a list for texts)."""
        cols = self.columns[self._name(topic)]
        if field not in cols:
            raise InvalidInput(f"field: {topic} has {', '.join(cols)}, got {field!r}")
        return cols[field]

    def frame(self, topic: str) -> pd.DataFrame:
        """The messages of ``topic`` (``/pm_axis/measurement`` or its last part ``measurement``) as a pandas
        DataFrame indexed by time ``t`` (s); null numbers read as NaN. Needs pandas (the ``record`` extra)."""
        name = self._name(topic)
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the installed extras
            raise InvalidInput("recording: frames need pandas (pip install 'pm-axis[record]')") from e
        return pd.DataFrame(self.columns[name]).set_index("t")

    def _state(self) -> tuple[Any, Any, Any, Any]:
        """``(x, v, p_l, p_r)``: the truth state where recorded, else the measurement."""
        if len(self.column("truth", "t")):
            return tuple(self.column("truth", f) for f in ("x", "v", "p_l", "p_r"))
        return tuple(self.column("measurement", f) for f in ("x_s", "v_s", "p_l", "p_r"))

    def metrics(self) -> dict[str, Any]:
        """The metrics recomputed from the recorded samples (the truth state where recorded, else the
        measurement) by the core's accumulator."""
        x, _, p_l, p_r = self._state()
        hit = self.column("truth", "end_stop_hit")
        level = self.column("supervisor", "level")
        return _core.metrics_of(
            self.column("measurement", "k").tolist(),
            self.column("measurement", "t").tolist(),
            x.tolist(),
            p_l.tolist(),
            p_r.tolist(),
            self.column("reference", "x_d").tolist(),
            self.column("reference", "p_mean_d").tolist(),
            self.nmpc_ratio,
            float(self.scenario["duration"]),
            bool(hit[-1]) if len(hit) else False,
            int(level.max()) if len(level) else 0,
        )

    def to_result(self) -> SimResult:
        """The recording as a `pm_axis.SimResult` (for `pm_axis.plots.fig4` and the tables): the truth state
        where recorded, else the measurement; the metrics recomputed (`metrics`)."""
        x, v, p_l, p_r = self._state()
        x_ref, p_mean_ref = self.column("reference", "x_d"), self.column("reference", "p_mean_d")
        ex, ep = _core.errors_of(x.tolist(), p_l.tolist(), p_r.tolist(), x_ref.tolist(), p_mean_ref.tolist())
        return SimResult(
            scenario=self.scenario,
            t=self.column("measurement", "t"),
            x=x,
            v=v,
            p_l=p_l,
            p_r=p_r,
            x_ref=x_ref,
            p_mean_ref=p_mean_ref,
            f_hat=self.column("controller", "f_hat"),
            valve_l=self.column("command", "s_l"),
            valve_r=self.column("command", "s_r"),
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
        meas = {f: self.column("measurement", f) for f in ("t", "x_s", "v_s", "p_l", "p_r")}
        return RigData(
            name=name or self.meta.get("program") or self.path.stem,
            purpose=purpose or self.meta.get("purpose") or "closed_loop",
            t=meas["t"],
            x=meas["x_s"],
            v=meas["v_s"],
            p_l=meas["p_l"],
            p_r=meas["p_r"],
            s_l=self.column("command", "s_l"),
            s_r=self.column("command", "s_r"),
            meta={"recording": str(self.path), "source": self.source},
        )


def _scenario(text: str, path: Path) -> Scenario:
    """The recording's scenario: TOML text (JSON in recordings of pm-axis 0.1.0)."""
    if text.lstrip().startswith("{"):
        return Scenario.from_dict(json.loads(text))
    return Scenario.from_dict(_core.parse_toml(text.encode(), f"recording {path}: its scenario"))


def read(path: str | Path) -> Recording:
    """Read the recording at ``path``. `pm_axis.InvalidInput` for a missing file, a file that is not MCAP, an
    MCAP file without pm-axis topics, or one that holds no sample."""
    p = Path(path)
    if p.is_dir():
        mcaps = sorted(q.name for q in p.glob("*.mcap"))
        hint = f" (it holds {', '.join(mcaps[:3])}{', ...' if len(mcaps) > 3 else ''})" if mcaps else ""
        raise InvalidInput(f"recording: {p} is a directory, not an MCAP file{hint}")
    if not p.is_file():
        raise InvalidInput(f"recording: {p} does not exist")
    raw = _core.read_recording(str(p))
    meta: dict[str, dict[str, str]] = raw["metadata"]
    run = meta.get("pm_axis.run")
    # pm-axis writes its run's metadata first and its channels with the first chunk: a file cut before
    # that chunk has the metadata and no channel (one without samples, below).
    if run is None or (raw["channels"] and not set(raw["channels"]) & _NAMES):
        raise InvalidInput(f"recording: {p} is an MCAP file without pm-axis topics")
    if not len(raw["columns"]["/pm_axis/measurement"]["t"]):
        cut = "" if raw["complete"] else " (cut short before its first complete chunk)"
        raise InvalidInput(f"recording: {p} holds no samples{cut}")
    stored = meta.get("pm_axis.metrics")
    return Recording(
        path=p,
        scenario=_scenario(run["scenario"], p),
        version=run.get("version", ""),
        start_time_ns=int(run.get("start_time_ns", "0")),
        inner_sample_time=float(run["inner_sample_time"]),
        nmpc_ratio=int(run["nmpc_ratio"]),
        source=run.get("source", ""),
        truncated=not raw["complete"],
        stored_metrics=json.loads(stored["json"]) if stored else None,
        columns=raw["columns"],
        meta=meta.get("pm_axis.user", {}),
        runner=json.loads(meta["pm_axis.runner"]["json"]) if "pm_axis.runner" in meta else None,
    )
