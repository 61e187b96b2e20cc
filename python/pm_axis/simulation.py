"""The closed loop of the paper's experiment: `simulate(scenario)` and the embedded-style `AxisController`.

Python samples the scenario's trajectory once on the inner grid (DESIGN §4); the truth plant, sensors and
the cascade controller then run in Rust in one call, with the GIL released.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from . import _core
from .scenario import Scenario, as_scenario
from .trajectory import Reference, Trajectory

__all__ = ["AxisController", "SimResult", "simulate", "reference_for"]

ARRAYS = ("t", "x", "v", "p_l", "p_r", "x_ref", "p_mean_ref", "f_hat", "valve_l", "valve_r")


def reference_for(scenario: Scenario) -> Reference:
    """The scenario's reference on its inner grid, long enough for the last horizon."""
    c = scenario.to_dict()["controller"]
    horizon_time = c["horizon"] * c["sample_time"]
    return Trajectory(scenario["trajectory"]).on_grid(c["inner_sample_time"], scenario.duration + horizon_time)


@dataclass
class SimResult:
    """One closed-loop run, recorded at the NMPC rate (DESIGN §8)."""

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


def simulate(scenario: Scenario | str | dict[str, Any]) -> SimResult:
    """Run a scenario's closed loop (truth plant, sensors, controller) in Rust; see DESIGN §7 for metrics."""
    sc = as_scenario(scenario)
    ref = reference_for(sc)
    out = _core.simulate(sc.to_dict(), ref.x, ref.v, ref.a, ref.p_mean)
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
        ref = reference_for(sc)
        self = cast("AxisController", super().__new__(cls, sc.to_dict(), ref.x, ref.v, ref.a, ref.p_mean))
        self.scenario = sc
        return self

    scenario: Scenario

    def __init__(self, scenario: Scenario | str | dict[str, Any] | None = None) -> None:
        pass
