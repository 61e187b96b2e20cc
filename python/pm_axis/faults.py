"""The fault matrix: every fault kind of ``[[faults]]`` on the ``rig`` scenario, starting in the middle of a
move at peak speed, with the supervisor on and off (``pm-axis faults``; ``docs/supervisor.md``).

With the supervisor on, every case must give: no non-finite command and commands within [-1, 1]; pressures
within [p_atm, supply] (a compressed closed muscle may rise to 1.1x supply); no end-stop hit; the outcome
of its kind. Recoverable and tolerated faults bring the position error back within the rig bound of 1.5 mm
within 1 s of the fault's end. The same runs without the supervisor show what it prevents.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _core
from .analysis import RIG_BOUNDS
from .scenario import Scenario
from .schema import key
from .simulation import SimResult, simulate

__all__ = ["CASES", "FAULT_START", "Case", "Row", "matrix_markdown", "matrix_scenario", "run_case", "run_matrix"]

#: The fault's start, s: the middle of the move 0.06 -> 0.25 m (0.42 m/s toward the 0.31 m end stop).
FAULT_START = 2.5
#: The matrix's trajectory (5.5 s on the rig).
TRAJECTORY: dict[str, Any] = {
    "x0": 0.155,
    "p_mean0": 4e5,
    "moves": [
        {"start": 0.5, "duration": 1.0, "x": 0.06},
        {"start": 2.0, "duration": 1.0, "x": 0.25},
        {"start": 3.5, "duration": 1.0, "x": 0.155},
    ],
}
DURATION = 5.5
#: Supply pressure of the rig, Pa; atmospheric pressure, Pa (the plant's values).
P_SUPPLY = float(Scenario.builtin("rig").to_dict()["plant"]["supply_pressure"])
P_ATM = float(_core.model_presets()["atmospheric_pressure"])

_HOLD = float(key("supervisor.hold_time")["default"])
_T0 = FAULT_START


@dataclass(frozen=True)
class Case:
    """One fault of the matrix and the outcome its kind must have: ``recovers`` (level 2, back to 0),
    ``tolerated`` (no safe state) or ``safe`` (the safe state within ``within`` s of the start)."""

    name: str
    fault: dict[str, Any]
    outcome: str
    within: float = 0.0


def _f(kind: str, channel: str | None, end: float, value: float = 0.0) -> dict[str, Any]:
    d: dict[str, Any] = {"kind": kind, "start": _T0, "end": end, "value": value}
    if channel is not None:
        d["channel"] = channel
    return d


_SHORT, _LONG, _WINDOW, _LATE = _T0 + 0.5 * _HOLD, _T0 + 5 * _HOLD, _T0 + 1.0, _HOLD + 0.05

#: The matrix: each kind at the magnitudes that show its outcomes.
CASES: tuple[Case, ...] = (
    Case("sensor_dropout x, 50 ms", _f("sensor_dropout", "x", _SHORT), "recovers"),
    Case("sensor_dropout x, 0.5 s", _f("sensor_dropout", "x", _LONG), "safe", _LATE),
    Case("sensor_dropout p_l, 50 ms", _f("sensor_dropout", "p_l", _SHORT), "recovers"),
    Case("sensor_dropout p_l, 0.5 s", _f("sensor_dropout", "p_l", _LONG), "safe", _LATE),
    Case("sensor_stuck x, 50 ms", _f("sensor_stuck", "x", _SHORT), "recovers"),
    Case("sensor_stuck x, 0.5 s", _f("sensor_stuck", "x", _LONG), "safe", _LATE),
    Case("sensor_stuck p_r, 0.5 s", _f("sensor_stuck", "p_r", _LONG), "safe", _LATE),
    Case("sensor_spike x, 10 mm", _f("sensor_spike", "x", _T0, 0.01), "recovers"),
    Case("sensor_spike p_l, 1.5 bar", _f("sensor_spike", "p_l", _T0, 1.5e5), "recovers"),
    Case("sensor_bias x, 0.5 mm", _f("sensor_bias", "x", _WINDOW, 5e-4), "tolerated"),
    Case("sensor_bias x, 30 mm", _f("sensor_bias", "x", _WINDOW, 0.03), "safe", 0.05),
    Case("sensor_delay x, 2 ms", _f("sensor_delay", "x", _WINDOW, 2e-3), "tolerated"),
    Case("supply_drop to 6 bar", _f("supply_drop", None, _WINDOW, 6e5), "tolerated"),
    Case("supply_drop to 2.5 bar", _f("supply_drop", None, _WINDOW, 2.5e5), "safe", 1.0),
    Case("valve_stuck l at 0.5", _f("valve_stuck", "l", _WINDOW, 0.5), "safe", 1.0),
    Case("leak l, 2e-9 m^3/(s Pa)", _f("leak", "l", _WINDOW, 2e-9), "tolerated"),
    Case("leak l, 5e-8 m^3/(s Pa)", _f("leak", "l", _WINDOW, 5e-8), "safe", 1.0),
    Case("payload +10 kg", _f("payload", None, _WINDOW, 10.0), "tolerated"),
    Case("overrun 3 ms", _f("overrun", None, _WINDOW, 3e-3), "safe", 0.05),
)


def matrix_scenario(case: Case, supervisor: bool) -> Scenario:
    """The ``rig`` scenario on the matrix's trajectory with the case's fault, recorded every 1 ms."""
    return Scenario.builtin("rig").replace(
        name=f"rig, {case.name}",
        trajectory=TRAJECTORY,
        duration=DURATION,
        record_interval=1e-3,
        supervisor={"enabled": supervisor},
        faults=[case.fault],
    )


@dataclass(frozen=True)
class Row:
    """The matrix's figures of one case, with the supervisor on and (``off_``) off."""

    case: Case
    level: int
    max_ex_mm: float
    ex_after_mm: float
    safe_after_s: float | None
    p_min: float
    p_max: float
    commands_ok: bool
    end_stop: bool
    back_to_zero: bool
    off_max_ex_mm: float
    off_end_stop: bool

    def violations(self) -> list[str]:
        """What this case breaks of the matrix's rules (empty: it passes)."""
        c, out = self.case, []
        if not self.commands_ok:
            out.append("a command was non-finite or outside [-1, 1]")
        if self.end_stop:
            out.append("end stop hit")
        if not (self.p_min >= P_ATM and self.p_max <= 1.1 * P_SUPPLY):
            out.append(f"pressures [{self.p_min:.0f}, {self.p_max:.0f}] Pa")
        bound = RIG_BOUNDS["max_abs_ex_mm"]
        if c.outcome in ("recovers", "tolerated"):
            if self.safe_after_s is not None:
                out.append("safe state entered")
            if self.ex_after_mm > bound:
                out.append(f"|e_x| {self.ex_after_mm:.2f} mm 1 s after the fault's end")
        if c.outcome == "recovers" and not (self.level == 2 and self.back_to_zero):
            out.append(f"level {self.level}, not level 2 and back to 0")
        if c.outcome == "safe" and (self.safe_after_s is None or self.safe_after_s > c.within + 1e-9):
            out.append(f"no safe state within {c.within:g} s")
        return out

    def outcome_text(self) -> str:
        """Recovered, tolerated or when the safe state came."""
        if self.safe_after_s is not None:
            return f"safe state after {self.safe_after_s * 1e3:.0f} ms"
        return "recovered" if self.level >= 1 else "tolerated"


def _peak(a: Any) -> float:
    return float(np.max(np.abs(a))) if len(a) else math.nan


def _row(case: Case, on: SimResult, off: SimResult) -> Row:
    end = max(float(case.fault["end"]), float(case.fault["start"]) + 1e-3)
    level = on.extra["supervisor_level"]
    after = on.ex_mm[on.t >= end + 1.0]
    safe = np.flatnonzero(level == 3)
    p = np.concatenate([on.p_l, on.p_r])
    cmd = np.concatenate([on.valve_l, on.valve_r])
    return Row(
        case=case,
        level=int(on.metrics["supervisor_level_max"]),
        max_ex_mm=float(on.metrics["max_abs_ex_mm"]),
        ex_after_mm=_peak(after),
        safe_after_s=float(on.t[safe[0]] - case.fault["start"]) if len(safe) else None,
        p_min=float(p.min()),
        p_max=float(p.max()),
        commands_ok=bool(np.all(np.isfinite(cmd)) and np.all(np.abs(cmd) <= 1.0)),
        end_stop=bool(on.metrics["end_stop_hit"]),
        back_to_zero=bool(level[-1] == 0),
        off_max_ex_mm=_peak(off.ex_mm),
        off_end_stop=bool(off.metrics["end_stop_hit"]),
    )


def run_case(case: Case) -> Row:
    """One case, with the supervisor on and off."""
    return _row(case, simulate(matrix_scenario(case, True)), simulate(matrix_scenario(case, False)))


def run_matrix(progress: Callable[[str], None] | None = None) -> list[Row]:
    """Every case of `CASES`."""
    rows = []
    for c in CASES:
        if progress is not None:
            progress(f"fault matrix: {c.name}")
        rows.append(run_case(c))
    return rows


def matrix_markdown(rows: list[Row]) -> str:
    """The README's table (deterministic)."""
    lines = [
        "| fault (from 2.5 s, at 0.42 m/s) | level reached | max \\|e_x\\| (mm) | outcome | without the supervisor: "
        "max \\|e_x\\| (mm) | end stop hit without it |",
        "| --- | ---: | ---: | --- | ---: | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r.case.name} | {r.level} | {r.max_ex_mm:.2f} | {r.outcome_text()} | {r.off_max_ex_mm:.2f} | "
            f"{'yes' if r.off_end_stop else 'no'} |"
        )
    return "\n".join(lines) + "\n"
