"""The closed loop of the paper's experiment: `simulate(scenario)` and the embedded-style `AxisController`.

The truth plant, sensors, the cascade controller and the reference (evaluated from the trajectory's moves
at each inner sample) run in Rust in one call, without the GIL; the metrics accumulate as the run goes and
the arrays are recorded every ``record_interval``, so memory grows with what is recorded only. Ctrl-C
stops a run within a few tens of milliseconds (``KeyboardInterrupt``); a `CancelToken` stops it from any
thread.

What a run's metrics mean (`METRICS`) and when a run counts as diverged (`divergence`) are written down here,
beside the result that holds them; `pm_axis.analysis` and every table use these.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from . import _core
from .errors import InvalidInput
from .scenario import Scenario, as_scenario

__all__ = [
    "DIVERGED_MM",
    "ERRORS_DOC",
    "METRICS",
    "TIMING_DOC",
    "AxisController",
    "CancelToken",
    "Metric",
    "SimResult",
    "diverged",
    "divergence",
    "mm_text",
    "simulate",
]

CancelToken = _core.CancelToken

ARRAYS = ("t", "x", "v", "p_l", "p_r", "x_ref", "p_mean_ref", "f_hat", "valve_l", "valve_r")


#: A run whose position error exceeds this (without an end stop) is flagged as diverged, mm.
DIVERGED_MM = 50.0


@dataclass(frozen=True)
class Metric:
    """One entry of `SimResult.metrics`: its label, unit, table format and how the core computes it."""

    name: str
    label: str
    unit: str
    fmt: str
    doc: str


_ERRORS = (
    "e_x = x_S - x_Sd (carriage position minus its reference) and e_p = (p_l + p_r)/2 - p_Md (mean muscle "
    "pressure minus its reference) of the true plant state, taken at every NMPC sample t = k t_s and accumulated "
    "as the run goes (independent of record_interval)"
)

#: Every metric of a run, in table order: the one place their meaning is written down (the CLI tables,
#: the README and docs/metrics.md read it from here).
METRICS: tuple[Metric, ...] = (
    Metric(
        "max_abs_ex_mm",
        "max |e_x|",
        "mm",
        "{:.3f}",
        "largest |e_x| after the first 0.5 s (start-up excluded); infinite if the state became non-finite",
    ),
    Metric("rms_ex_mm", "rms e_x", "mm", "{:.3f}", "root mean square of e_x over the samples after the first 0.5 s"),
    Metric(
        "max_abs_ep_bar",
        "max |e_p|",
        "bar",
        "{:.4f}",
        "largest |e_p| after the first 0.5 s; infinite if the state became non-finite",
    ),
    Metric("ss_abs_ex_mm", "steady |e_x|", "mm", "{:.4f}", "mean |e_x| over the last 1 s of the run"),
    Metric("ss_abs_ep_bar", "steady |e_p|", "bar", "{:.5f}", "mean |e_p| over the last 1 s of the run"),
    Metric(
        "end_stop_hit",
        "end stop hit",
        "",
        "{}",
        "true if the carriage touched either end stop of the truth plant at any time of the run",
    ),
    Metric(
        "supervisor_level_max",
        "supervisor level",
        "",
        "{}",
        "highest level of the supervisor's ladder over the run (0 normal, 1 fallback, 2 measurement fault, 3 safe "
        "state; 0 with the supervisor off); the level of every recorded sample is the array supervisor_level",
    ),
    Metric(
        "safe_state_entered",
        "safe state",
        "",
        "{}",
        "true if the supervisor entered its safe state during the run",
    ),
)

#: What the metric docs mean by e_x and e_p.
ERRORS_DOC = _ERRORS

#: Wall-clock figures of a run (`SimResult.timing`): never part of the metrics, they vary from run to run.
TIMING_DOC: dict[str, str] = {
    "wall_s": "wall-clock time of the whole closed-loop run, s",
    "real_time_factor": "simulated time divided by wall-clock time",
    "step_p50_us": "median wall-clock time of one controller step (every inner sample), us; the percentiles come "
    "from a log histogram with 64 bins per decade (within 1.8 %)",
    "step_p99_us": "99th percentile of the controller step, us",
    "step_max_us": "longest controller step, us",
    "nmpc_step_p50_us": "median controller step at the NMPC samples (where the NMPC iterates), us",
}


def diverged(m: dict[str, Any]) -> bool:
    """True for a run that went unstable: an end stop hit, a non-finite metric or a position error above
    `DIVERGED_MM`."""
    return divergence(m) is not None


def divergence(m: dict[str, Any]) -> str | None:
    """``"diverged (end stop)"`` or ``"diverged"`` for a run that went unstable (see `diverged`), else None.

    A diverged run's errors are chaotic (they move with any change in floating-point order), so tables
    print this instead of its numbers.
    """
    if m["end_stop_hit"]:
        return "diverged (end stop)"
    values = [float(m[k.name]) for k in METRICS if k.name != "end_stop_hit"]
    if not all(math.isfinite(v) for v in values) or m["max_abs_ex_mm"] > DIVERGED_MM:
        return "diverged"
    return None


def mm_text(v: float, fmt: str = "{:.3f}", unit: str = " mm") -> str:
    """A position error in mm as text (``"1.056 mm"``; ``unit=""`` in a table whose header names the unit);
    an infinite or NaN one (a diverged run or start) is ``"diverged"``, as in every table."""
    return f"{fmt.format(v)}{unit}" if math.isfinite(v) else "diverged"


@dataclass
class SimResult:
    """One closed-loop run: arrays recorded every ``record_interval`` (empty with 0), the metrics of
    ``docs/metrics.md`` and wall-clock figures in ``timing``."""

    scenario: Scenario
    t: NDArray[np.float64]
    x: NDArray[np.float64]
    v: NDArray[np.float64]
    p_l: NDArray[np.float64]
    p_r: NDArray[np.float64]
    x_ref: NDArray[np.float64]
    p_mean_ref: NDArray[np.float64]
    f_hat: NDArray[np.float64]
    valve_l: NDArray[np.float64]
    valve_r: NDArray[np.float64]
    metrics: dict[str, float | bool]
    timing: dict[str, float]
    extra: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    #: With ``[controller.learning]`` on: ``{model, values, counts}`` at the end of the run (the model in
    #: use as ``[controller.model]`` members, every learned value by name, what the estimator did); None
    #: without learning.
    learned: dict[str, Any] | None = None

    @property
    def learning(self) -> dict[str, NDArray[np.float64]]:
        """With learning on, the learned values at each recorded sample by name (``fbar_0`` .. ``mass``,
        docs/learning.md); empty without."""
        n = len("learning_")
        return {k[n:]: v for k, v in self.extra.items() if k.startswith("learning_")}

    def learned_model(self) -> dict[str, Any]:
        """The ``[controller.model]`` table the next run starts from: this run's controller model with the
        learned force map, mass, friction and hysteresis (`InvalidInput` without learning). Use it as
        ``scenario.replace(controller={"model": r.learned_model()})``, or write it with
        ``pm-axis simulate ... --save-model``."""
        if self.learned is None:
            raise InvalidInput("learned_model: the run did not learn (set [controller.learning] enabled = true)")
        tree = _core.with_learned_model(self.scenario.resolved(), self.learned["model"])
        return dict(tree["controller"]["model"])

    @property
    def ex_mm(self) -> NDArray[np.float64]:
        """Position error x_S - x_Sd, mm (computed in Rust with the metrics)."""
        return self.extra["ex_mm"]

    @property
    def ep_bar(self) -> NDArray[np.float64]:
        """Mean-pressure error (p_l + p_r)/2 - p_Md, bar (computed in Rust with the metrics)."""
        return self.extra["ep_bar"]

    @property
    def diverged(self) -> bool:
        """True if the run went unstable: an end stop, a non-finite metric or a position error beyond the
        divergence bound (the one rule of `pm_axis.analysis.divergence`, which tables and the CLI use)."""
        return divergence(self.metrics) is not None


def simulate(
    scenario: Scenario | str | dict[str, Any],
    cancel: _core.CancelToken | None = None,
    record: str | Path | None = None,
    force: bool = False,
    arrays: bool = True,
) -> SimResult:
    """Run a scenario's closed loop (truth plant, sensors, controller) in Rust and return its metrics and
    recorded arrays. Ctrl-C (on the main thread) or ``cancel.cancel()`` (from any thread) stops it with
    ``KeyboardInterrupt``.

    ``record``: an MCAP file (docs/recording.md) that gets every sample of ``record_interval`` as the run
    goes, the resolved scenario and, at the end, the metrics; an existing file is replaced only with
    ``force``, and the path is checked before the run starts (`pm_axis.InvalidInput`). With a recording,
    ``arrays=False`` keeps the result's arrays empty: the samples are only written, so memory stays bounded
    whatever the duration."""
    sc = as_scenario(scenario)
    resolved = sc.resolved()
    if record is None:
        out = _core.simulate(resolved, cancel)
    else:
        info = (_core.scenario_toml(resolved), _core.__version__)
        out = _core.simulate(resolved, cancel, str(record), force, info, arrays)
    recorded = {k: out.pop(k) for k in ARRAYS}
    metrics, timing, learned = out.pop("metrics"), out.pop("timing"), out.pop("learned")
    return SimResult(scenario=sc, metrics=metrics, timing=timing, extra=out, learned=learned, **recorded)


class AxisController(_core.AxisController):
    """The embedded-style cascade controller of a scenario.

    Call ``reset(measurement)`` once, then ``step(t, measurement) -> (s_l, s_r)`` every inner sample
    (``t = k * inner_sample_time``, in order, none skipped) with ``measurement = (x_S, v_S, p_l, p_r)``.
    The NMPC runs every ``sample_time`` inside ``step``; ``diagnostics()`` tells what the last step did.
    """

    def __new__(cls, scenario: Scenario | str | dict[str, Any] | None = None) -> AxisController:
        sc = as_scenario(scenario)
        self = cast("AxisController", super().__new__(cls, sc.resolved()))
        self.scenario = sc
        return self

    scenario: Scenario

    def __init__(self, scenario: Scenario | str | dict[str, Any] | None = None) -> None:
        pass
