"""The simulated test rig: muscle pressures (3), ISO 6358 valves, carriage (5) with friction and end stops.

`Plant(scenario)` wraps the Rust plant of `pm_core::plant`; every formula runs in Rust.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from .errors import InvalidInput
from .scenario import Scenario, as_scenario

__all__ = ["Plant"]


class Plant:
    """The truth plant of a scenario, state ``(x_S, v_S, p_l, p_r, s_l, s_r)`` in SI units (Pa absolute).

    It starts at rest at mid-stroke with both muscles at 4 bar and closed spools; `set_state` puts it
    anywhere. `hold(x)` and `prescribe(t, x, v)` move the carriage kinematically (a test bench for the
    pressure side); `release()` returns to Newton's law.
    """

    def __init__(self, scenario: Scenario | str | dict[str, Any] | None = None) -> None:
        scenario = as_scenario(scenario)
        self.scenario = scenario
        self._p = _core.Plant(scenario.to_dict()["plant"])

    @property
    def state(self) -> NDArray[np.float64]:
        """The 6 states ``(x_S, v_S, p_l, p_r, s_l, s_r)``."""
        return self._p.state

    @property
    def time(self) -> float:
        """Simulated time, s."""
        return self._p.time

    @property
    def end_stop_hit(self) -> bool:
        """True once the carriage has touched an end stop."""
        return self._p.end_stop_hit

    @property
    def extra_state(self) -> dict[str, NDArray[np.float64]]:
        """The states of the plant's effects beyond the six of `state`: ``supply_pressure`` (2,) of the
        supply reservoirs in Pa (the constant supply pressure without them), ``hysteresis_force`` (2,) the
        muscles' hysteresis forces F_H in N, and ``hysteresis_sliders`` (2, N) the Maxwell-slip elements'
        slider positions in m ((2, 0) without hysteresis)."""
        return self._p.extra_state

    @property
    def motion(self) -> str:
        """``"free"``, ``"held"`` or ``"path"``."""
        return self._p.motion

    def set_state(self, state: ArrayLike) -> None:
        """Set the 6 states; a non-finite or impossible state raises `InvalidInput` and changes nothing."""
        self._p.set_state(_vector(state, "state"))

    def set_time(self, t: float) -> None:
        """Set the simulated clock (the time a prescribed path is read against)."""
        self._p.set_time(float(t))

    def clear_end_stop(self) -> None:
        """Clear the end-stop flag."""
        self._p.clear_end_stop()

    def mass_flows(self) -> NDArray[np.float64]:
        """True mass flows into both muscles, kg/s."""
        return self._p.mass_flows()

    def muscle_forces(self) -> NDArray[np.float64]:
        """True muscle forces ``(F_l, F_r)``, N (a muscle cannot push)."""
        return self._p.muscle_forces()

    def hold(self, x: float) -> None:
        """Hold the carriage at position ``x`` (m)."""
        self._p.hold(float(x))

    def prescribe(self, t: ArrayLike, x: ArrayLike, v: ArrayLike | None = None) -> None:
        """Move the carriage along samples ``(t, x, v)`` (cubic Hermite between them, C1).

        Without ``v`` the velocity samples are the numerical derivative of ``x`` (``np.gradient``).
        """
        t_ = _vector(t, "t")
        x_ = _vector(x, "x")
        if len(t_) < 2 or len(x_) != len(t_):
            raise InvalidInput(f"x: a path needs at least two samples and x as long as t, got {len(x_)} and {len(t_)}")
        v_ = np.gradient(x_, t_) if v is None else _vector(v, "v")
        self._p.prescribe(t_, x_, v_)

    def release(self) -> None:
        """Let the carriage move under its forces again."""
        self._p.release()

    def step(self, s_l: float, s_r: float, dt: float) -> None:
        """Advance by ``dt`` with the spool commands held: RK4 in steps of at most the scenario's
        ``plant.integration_step``, the spool lag exact, a step ending where a spool passes through 0."""
        self._p.step(float(s_l), float(s_r), float(dt))

    def simulate(self, commands: ArrayLike, dt: float) -> NDArray[np.float64]:
        """Apply an (N, 2) array of spool commands, each for ``dt``; returns the (N+1, 6) states.

        Runs in Rust with the GIL released; on an invalid command nothing is simulated.
        """
        c = np.ascontiguousarray(commands, dtype=np.float64)
        if c.ndim != 2 or c.shape[1] != 2:
            raise InvalidInput(f"commands: must have shape (N, 2), got {c.shape}")
        return self._p.simulate(c, float(dt))


def _vector(a: ArrayLike, name: str) -> NDArray[np.float64]:
    try:
        v = np.ascontiguousarray(a, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"{name}: must be numbers ({e})") from None
    if v.ndim != 1:
        raise InvalidInput(f"{name}: must be one-dimensional, got shape {v.shape}")
    return v
