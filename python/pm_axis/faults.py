"""The fault matrix: every fault kind of ``[[faults]]`` on the ``rig`` scenario, starting in the middle of a
move at peak speed, with the supervisor on and off (``pm-axis faults``; ``docs/supervisor.md``).

With the supervisor on, every case must give: no non-finite command and commands within [-1, 1]; pressures
within [p_atm, supply in force] (a compressed closed muscle may rise to 1.1x that supply; while the supply
is down, a muscle above 1.1x the dropped supply only with the air it held at the drop, never more); no
end-stop hit; the outcome of its kind (the safe state within its deadline and for its reason, the level-1
fallback for an NMPC failure). Recoverable and tolerated faults bring the position error back within the
rig bound of 1.5 mm within 1 s of the fault's end. For a case that ends in the safe state the table gives
what a rig operator needs: max |e_x| up to the safe state, the time from the fault to rest, the peak speed
after the fault and the distance to the nearer end stop at rest. The same runs without the supervisor show
what it prevents. The same matrix, with the same deadlines and reasons, is
``crates/pm_core/tests/fault_matrix.rs``.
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
from .supervisor import REASONS

__all__ = [
    "CASES",
    "FAULT_START",
    "Case",
    "Rest",
    "Row",
    "matrix_markdown",
    "matrix_scenario",
    "rest_cells",
    "run_case",
    "run_matrix",
]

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
#: The stroke, m: the end stops are at 0 and at this.
DL_MAX = float(_core.model_presets()["dl_max"])
#: At rest: the true speed stays below this from then to the end of the run, m/s (the supervisor's own
#: test of a reached safe state).
REST_SPEED = 5e-3
#: The deadline of the 30 mm position bias, s from its start (caught by the tracking error at once).
BIAS_DEADLINE = 0.05
#: How long the NMPC fails in its case, s.
NMPC_WINDOW = 0.2

_HOLD = float(key("supervisor.hold_time")["default"])
_T0 = FAULT_START


@dataclass(frozen=True)
class Case:
    """One fault of the matrix and the outcome its kind must have: ``recovers`` (level 2, back to 0),
    ``fallback`` (level 1 from the NMPC's failures, back to 0), ``tolerated`` (no safe state) or ``safe``
    (the safe state within ``within`` s of the start, for ``reason``, a name of `REASONS`)."""

    name: str
    fault: dict[str, Any]
    outcome: str
    within: float = 0.0
    reason: str | None = None


def _f(kind: str, channel: str | None, end: float, value: float = 0.0) -> dict[str, Any]:
    d: dict[str, Any] = {"kind": kind, "start": _T0, "end": end, "value": value}
    if channel is not None:
        d["channel"] = channel
    return d


_SHORT, _LONG, _WINDOW, _LATE = _T0 + 0.5 * _HOLD, _T0 + 5 * _HOLD, _T0 + 1.0, _HOLD + 0.05

#: The matrix: each kind at the magnitudes that show its outcomes.
CASES: tuple[Case, ...] = (
    Case("sensor_dropout x, 50 ms", _f("sensor_dropout", "x", _SHORT), "recovers"),
    Case("sensor_dropout x, 0.5 s", _f("sensor_dropout", "x", _LONG), "safe", _LATE, "fault_timeout"),
    Case("sensor_dropout p_l, 50 ms", _f("sensor_dropout", "p_l", _SHORT), "recovers"),
    Case("sensor_dropout p_l, 0.5 s", _f("sensor_dropout", "p_l", _LONG), "safe", _LATE, "fault_timeout"),
    Case("sensor_stuck x, 50 ms", _f("sensor_stuck", "x", _SHORT), "recovers"),
    Case("sensor_stuck x, 0.5 s", _f("sensor_stuck", "x", _LONG), "safe", _LATE, "fault_timeout"),
    Case("sensor_stuck p_r, 0.5 s", _f("sensor_stuck", "p_r", _LONG), "safe", _LATE, "fault_timeout"),
    Case("sensor_spike x, 10 mm", _f("sensor_spike", "x", _T0, 0.01), "recovers"),
    Case("sensor_spike p_l, 1.5 bar", _f("sensor_spike", "p_l", _T0, 1.5e5), "recovers"),
    Case("sensor_bias x, 0.5 mm", _f("sensor_bias", "x", _WINDOW, 5e-4), "tolerated"),
    Case("sensor_bias x, 30 mm", _f("sensor_bias", "x", _WINDOW, 0.03), "safe", BIAS_DEADLINE, "tracking_error"),
    Case("sensor_bias v, 0.02 m/s", _f("sensor_bias", "v", _WINDOW, 0.02), "tolerated"),
    Case("sensor_bias p_l, +0.2 bar", _f("sensor_bias", "p_l", _WINDOW, 0.2e5), "tolerated"),
    Case("sensor_bias p_l, +0.5 bar", _f("sensor_bias", "p_l", _WINDOW, 0.5e5), "recovers"),
    Case("sensor_bias p_r, -0.5 bar", _f("sensor_bias", "p_r", _WINDOW, -0.5e5), "recovers"),
    Case("sensor_delay x, 2 ms", _f("sensor_delay", "x", _WINDOW, 2e-3), "tolerated"),
    Case("supply_drop to 6 bar", _f("supply_drop", None, _WINDOW, 6e5), "tolerated"),
    Case("supply_drop to 2.5 bar", _f("supply_drop", None, _WINDOW, 2.5e5), "safe", 1.0, "tracking_error"),
    Case("valve_stuck l at 0.5", _f("valve_stuck", "l", _WINDOW, 0.5), "safe", 1.0, "tracking_error"),
    Case("leak l, 2e-9 m^3/(s Pa)", _f("leak", "l", _WINDOW, 2e-9), "tolerated"),
    Case("leak l, 5e-8 m^3/(s Pa)", _f("leak", "l", _WINDOW, 5e-8), "safe", 1.0, "tracking_error"),
    Case("payload +10 kg", _f("payload", None, _WINDOW, 10.0), "tolerated"),
    Case("nmpc_failure, 0.2 s", _f("nmpc_failure", None, _T0 + NMPC_WINDOW), "fallback"),
    Case("overrun 3 ms", _f("overrun", None, _WINDOW, 3e-3), "safe", 0.05, "watchdog"),
)


def matrix_scenario(case: Case, supervisor: bool, controller: dict[str, Any] | None = None) -> Scenario:
    """The ``rig`` scenario on the matrix's trajectory with the case's fault, recorded every 1 ms (and the
    ``[controller]`` keys ``controller``, e.g. learning on)."""
    return Scenario.builtin("rig").replace(
        controller=controller or {},
        name=f"rig, {case.name}",
        trajectory=TRAJECTORY,
        duration=DURATION,
        record_interval=1e-3,
        supervisor={"enabled": supervisor},
        faults=[case.fault],
    )


@dataclass(frozen=True)
class Rest:
    """Where a case that ended in the safe state came to rest: the time from the fault to rest (None: still
    moving at the end of the run), the peak speed after the fault and the distance to the nearer end stop
    at rest (or at the end of the run)."""

    after_s: float | None
    peak_speed: float
    end_stop_mm: float


@dataclass(frozen=True)
class Row:
    """The matrix's figures of one case, with the supervisor on and (``off_``) off. ``max_ex_mm`` is the
    run's max |e_x| without a safe state, and up to it with one; ``rest`` is None without a safe state."""

    case: Case
    level: int
    max_ex_mm: float
    ex_after_mm: float
    safe_after_s: float | None
    safe_reason: str | None
    nmpc_failures: int
    rest: Rest | None
    pressure_violation: str | None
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
        if self.pressure_violation is not None:
            out.append(self.pressure_violation)
        bound = RIG_BOUNDS["max_abs_ex_mm"]
        if c.outcome in ("recovers", "tolerated", "fallback"):
            if self.safe_after_s is not None:
                out.append(f"safe state entered ({self.safe_reason})")
            if self.ex_after_mm > bound:
                out.append(f"|e_x| {self.ex_after_mm:.2f} mm 1 s after the fault's end")
        level = {"recovers": 2, "fallback": 1}.get(c.outcome)
        if level is not None and not (self.level == level and self.back_to_zero):
            out.append(f"level {self.level}, not level {level} and back to 0")
        # Every NMPC sample of the window fails (retried at each inner sample until it runs).
        if c.outcome == "fallback" and self.nmpc_failures < round(NMPC_WINDOW / _T_S):
            out.append(f"{self.nmpc_failures} NMPC failures")
        if c.outcome != "fallback" and self.nmpc_failures:
            out.append(f"{self.nmpc_failures} NMPC failures")
        if c.outcome == "safe":
            if self.safe_after_s is None or self.safe_after_s > c.within + 1e-9:
                out.append(f"no safe state within {c.within:g} s")
            elif self.safe_reason != c.reason:
                out.append(f"safe state for {self.safe_reason}, not {c.reason}")
            if self.rest is not None and self.rest.after_s is None:
                out.append("still moving at the end of the run")
        return out

    def outcome_text(self) -> str:
        """Recovered, tolerated, the NMPC's fallback or when the safe state came and why."""
        if self.safe_after_s is not None:
            return f"safe state after {self.safe_after_s * 1e3:.0f} ms ({self.safe_reason})"
        if self.level == 1:
            return "flat-input fallback"
        return "recovered" if self.level >= 1 else "tolerated"


_T_S = float(key("controller.sample_time")["default"])


def _peak(a: Any) -> float:
    return float(np.max(np.abs(a))) if len(a) else math.nan


def _pressure_violation(fault: dict[str, Any], on: SimResult) -> str | None:
    """The first sample whose pressure breaks the rule of the module doc, as a message."""
    t = on.t
    supply = np.full_like(t, P_SUPPLY)
    drop = (t >= fault["start"]) & (t < fault["end"])
    if fault["kind"] == "supply_drop":
        supply[drop] = min(float(fault["value"]), P_SUPPLY)
    dropped = supply < P_SUPPLY
    for name, p in (("p_l", on.p_l), ("p_r", on.p_r)):
        bound = 1.1 * supply
        if dropped.any():
            held = float(p[np.flatnonzero(dropped)[0]])
            bound = np.where(dropped, np.maximum(bound, held), bound)
        bad = np.flatnonzero((p < P_ATM) | (p > bound))
        if len(bad):
            i = int(bad[0])
            return (
                f"{name} = {p[i] * 1e-5:.3f} bar at {t[i]:.3f} s outside "
                f"[{P_ATM * 1e-5:.3f}, {bound[i] * 1e-5:.3f}] bar (supply {supply[i] * 1e-5:.2f} bar)"
            )
    return None


def _rest(start: float, on: SimResult) -> Rest:
    t, x, v = on.t, on.x, on.v
    moving = np.flatnonzero(np.abs(v) >= REST_SPEED)
    i = int(moving[-1]) + 1 if len(moving) else 0
    at = max(i, int(np.searchsorted(t, start)))
    rest = float(t[at] - start) if i < len(t) else None
    xr = float(x[min(at, len(x) - 1)])
    return Rest(
        after_s=rest,
        peak_speed=_peak(v[t >= start]),
        end_stop_mm=min(xr, DL_MAX - xr) * 1e3,
    )


def _row(case: Case, on: SimResult, off: SimResult) -> Row:
    start = float(case.fault["start"])
    end = max(float(case.fault["end"]), start + 1e-3)
    level = on.extra["supervisor_level"]
    after = on.ex_mm[on.t >= end + 1.0]
    safe = np.flatnonzero(level == 3)
    code = on.extra["supervisor_safe_reason"]
    counts = on.extra["supervisor_counts"]
    cmd = np.concatenate([on.valve_l, on.valve_r])
    # The metrics' window (t >= 0.5 s) up to the safe state.
    upto = (on.t >= 0.5) & (on.t <= on.t[safe[0]]) if len(safe) else None
    return Row(
        case=case,
        level=int(on.metrics["supervisor_level_max"]),
        max_ex_mm=float(on.metrics["max_abs_ex_mm"]) if upto is None else _peak(on.ex_mm[upto]),
        ex_after_mm=_peak(after),
        safe_after_s=float(on.t[safe[0]] - start) if len(safe) else None,
        safe_reason=REASONS[int(code[0])] if len(code) else None,
        nmpc_failures=int(counts[REASONS.index("nmpc_failure")]),
        rest=_rest(start, on) if len(safe) else None,
        pressure_violation=_pressure_violation(case.fault, on),
        commands_ok=bool(np.all(np.isfinite(cmd)) and np.all(np.abs(cmd) <= 1.0)),
        end_stop=bool(on.metrics["end_stop_hit"]),
        back_to_zero=bool(level[-1] == 0),
        off_max_ex_mm=_peak(off.ex_mm),
        off_end_stop=bool(off.metrics["end_stop_hit"]),
    )


def run_case(case: Case, controller: dict[str, Any] | None = None) -> Row:
    """One case, with the supervisor on and off (and the ``[controller]`` keys ``controller``)."""
    on, off = (simulate(matrix_scenario(case, s, controller)) for s in (True, False))
    return _row(case, on, off)


def run_matrix(progress: Callable[[str], None] | None = None) -> list[Row]:
    """Every case of `CASES`."""
    rows = []
    for c in CASES:
        if progress is not None:
            progress(f"fault matrix: {c.name}")
        rows.append(run_case(c))
    return rows


def rest_cells(r: Row) -> tuple[str, str, str]:
    """The rest columns of a row as text: time to rest (ms), peak speed after the fault (m/s), distance to
    the nearer end stop at rest (mm); "-" without a safe state."""
    if r.rest is None:
        return ("-", "-", "-")
    after = "still moving" if r.rest.after_s is None else f"{r.rest.after_s * 1e3:.0f}"
    return (after, f"{r.rest.peak_speed:.2f}", f"{r.rest.end_stop_mm:.1f}")


def matrix_markdown(rows: list[Row]) -> str:
    """The fault matrix's table of docs/faults.md (deterministic)."""
    lines = [
        "| fault (from 2.5 s, at 0.42 m/s) | level reached | max \\|e_x\\| (mm), up to the safe state | outcome | "
        "fault to rest (ms) | peak speed after the fault (m/s) | nearer end stop at rest (mm) | "
        "without the supervisor: max \\|e_x\\| (mm) | end stop hit without it |",
        "| --- | ---: | ---: | --- | ---: | ---: | ---: | ---: | --- |",
    ]
    for r in rows:
        rest = " | ".join(rest_cells(r))
        lines.append(
            f"| {r.case.name} | {r.level} | {r.max_ex_mm:.2f} | {r.outcome_text()} | {rest} | "
            f"{r.off_max_ex_mm:.2f} | {'yes' if r.off_end_stop else 'no'} |"
        )
    return "\n".join(lines) + "\n"
