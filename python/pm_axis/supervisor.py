"""The supervisor around the cascade: `Supervisor(scenario)` with the ``reset``/``step`` of
`AxisController`, a fallback ladder, a watchdog and a safe state (``docs/supervisor.md``).

``step(t, measurement)`` never raises for four floats, whatever their values (NaN and inf included), and
always returns finite spool commands within [-1, 1]; only a ``t`` that is not finite or earlier than the
previous step raises `InvalidInput`. The logic runs in the Rust core (`pm_core::supervisor`).
"""

from __future__ import annotations

from typing import Any, cast

from . import _core
from .scenario import Scenario, as_scenario

__all__ = ["REASONS", "Supervisor"]

#: The names of the reason codes of the event log, by code.
REASONS: tuple[str, ...] = tuple(_core.supervisor_reasons())


class Supervisor(_core.Supervisor):
    """The supervised cascade of a scenario (its ``[controller]``, trajectory and ``[supervisor]``).

    Call ``reset(measurement)`` once, then ``step(t, measurement) -> (s_l, s_r)`` every inner sample with
    ``measurement = (x_S, v_S, p_l, p_r)``. ``status()`` gives the level, the active faults, the counts
    per reason and the last event; ``events()`` the bounded log of ``(t, level, reason code)`` (names in
    `REASONS`); ``reset_fault()`` leaves the latched safe state.
    """

    def __new__(cls, scenario: Scenario | str | dict[str, Any] | None = None) -> Supervisor:
        sc = as_scenario(scenario)
        self = cast("Supervisor", super().__new__(cls, sc.resolved()))
        self.scenario = sc
        return self

    scenario: Scenario

    def __init__(self, scenario: Scenario | str | dict[str, Any] | None = None) -> None:
        pass
