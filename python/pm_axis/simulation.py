"""The closed loop of the paper's experiment: `simulate(scenario)` and the embedded-style `AxisController`.

The truth plant, sensors, the cascade controller and the reference (evaluated from the trajectory's moves
at each inner sample) run in Rust in one call, without the GIL; the metrics accumulate as the run goes and
the arrays are recorded every ``record_interval``, so memory grows with what is recorded only. Ctrl-C
stops a run within a few tens of milliseconds (``KeyboardInterrupt``); a `CancelToken` stops it from any
thread.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from . import _core
from .scenario import Scenario, as_scenario

__all__ = ["AxisController", "CancelToken", "SimResult", "simulate"]

CancelToken = _core.CancelToken

ARRAYS = ("t", "x", "v", "p_l", "p_r", "x_ref", "p_mean_ref", "f_hat", "valve_l", "valve_r")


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
        from .analysis import divergence

        return divergence(self.metrics) is not None


def simulate(scenario: Scenario | str | dict[str, Any], cancel: _core.CancelToken | None = None) -> SimResult:
    """Run a scenario's closed loop (truth plant, sensors, controller) in Rust and return its metrics and
    recorded arrays. Ctrl-C (on the main thread) or ``cancel.cancel()`` (from any thread) stops it with
    ``KeyboardInterrupt``."""
    sc = as_scenario(scenario)
    out = _core.simulate(sc.resolved(), cancel)
    arrays = {k: out.pop(k) for k in ARRAYS}
    metrics, timing = out.pop("metrics"), out.pop("timing")
    return SimResult(scenario=sc, metrics=metrics, timing=timing, extra=out, **arrays)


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
