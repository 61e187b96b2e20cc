"""The fault matrix: every fault kind of ``[[faults]]`` on the ``rig`` scenario, starting in the middle of a
move at peak speed, with the supervisor on and off (``pm-axis faults``; ``docs/supervisor.md``).

The cases, the moves and the rules are the core's (``pm_core::simulation::fault_matrix``, the same that the
Rust tests run): with the supervisor on, no non-finite command and commands within [-1, 1]; pressures within
[p_atm, supply in force] (a compressed closed muscle may rise to 1.1x that supply; while the supply is down, a
muscle above 1.1x the dropped supply only with the air it held at the drop, never more); no end-stop hit; the
outcome of its kind (the safe state within its deadline, for its reason and at rest by the end of the run; the
level-1 fallback for an NMPC failure). Recoverable and tolerated faults bring the position error back within
the rig bound of 1.5 mm within 1 s of the fault's end. For a case that ends in the safe state the table gives
what a rig operator needs: max |e_x| up to the safe state, the time from the fault to rest, the peak speed
after the fault and the distance to the nearer end stop at rest. The same runs without the supervisor show
what it prevents.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _core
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
    "pressure_violation",
    "rest_cells",
    "run_case",
    "run_matrix",
]

_MATRIX = _core.fault_matrix()
#: The fault's start, s: the middle of the move 0.06 -> 0.25 m (0.42 m/s toward the 0.31 m end stop).
FAULT_START = float(_MATRIX["fault_start"])
#: The matrix's trajectory (5.5 s on the rig).
TRAJECTORY: dict[str, Any] = _MATRIX["trajectory"]
DURATION = float(_MATRIX["duration"])
#: Supply pressure of the rig, Pa; atmospheric pressure, Pa (the plant's values).
P_SUPPLY = float(Scenario.builtin("rig").to_dict()["plant"]["supply_pressure"])
P_ATM = float(_core.model_presets()["atmospheric_pressure"])
#: The stroke, m: the end stops are at 0 and at this.
DL_MAX = float(_core.model_presets()["dl_max"])
#: At rest: the true speed stays below this from then to the end of the run, m/s.
REST_SPEED = float(_MATRIX["rest_speed"])
#: The deadline of the 30 mm position bias, s from its start (caught by the tracking error at once).
BIAS_DEADLINE = float(_MATRIX["bias_deadline"])
#: How long the NMPC fails in its case, s.
NMPC_WINDOW = float(_MATRIX["nmpc_window"])
_T_S = float(key("controller.sample_time")["default"])


@dataclass(frozen=True)
class Case:
    """One fault of the matrix and the outcome its kind must have: ``recovers`` (level 2, back to 0),
    ``fallback`` (level 1 from the NMPC's failures, back to 0), ``tolerated`` (no safe state) or ``safe``
    (the safe state within ``within`` s of the start, for ``reason``, a name of `REASONS`); ``index`` is its
    place in the core's matrix."""

    name: str
    fault: dict[str, Any]
    outcome: str
    within: float = 0.0
    reason: str | None = None
    index: int = 0


#: The matrix: each kind at the magnitudes that show its outcomes.
CASES: tuple[Case, ...] = tuple(
    Case(c["name"], c["fault"], c["outcome"], float(c["within"]), c["reason"], i)
    for i, c in enumerate(_MATRIX["cases"])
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
        """What this case breaks of the matrix's rules (empty: it passes): the core's rules."""
        return _core.fault_matrix_violations(
            self.case.index,
            self.level,
            self.back_to_zero,
            self.ex_after_mm,
            self.safe_after_s,
            self.safe_reason,
            self.nmpc_failures,
            self.pressure_violation,
            self.commands_ok,
            self.end_stop,
            None if self.rest is None else self.rest.after_s is not None,
            _T_S,
        )

    def outcome_text(self) -> str:
        """Recovered, tolerated, the NMPC's fallback or when the safe state came and why."""
        if self.safe_after_s is not None:
            return f"safe state after {self.safe_after_s * 1e3:.0f} ms ({self.safe_reason})"
        if self.level == 1:
            return "flat-input fallback"
        return "recovered" if self.level >= 1 else "tolerated"


def _peak(a: Any) -> float:
    return float(np.max(np.abs(a))) if len(a) else math.nan


def _f64(a: Any) -> Any:
    return np.ascontiguousarray(a, dtype=np.float64)


def _summary(case: Case, on: SimResult, fault: dict[str, Any] | None = None) -> dict[str, Any]:
    """The core's figures of the run ``on`` of ``case`` (its pressure rule under ``fault``, if given)."""
    code = on.extra["supervisor_safe_reason"]
    counts = on.extra["supervisor_counts"]
    spec = None
    if fault is not None:
        spec = (fault["kind"], fault.get("channel"), float(fault["start"]), float(fault["end"]), float(fault["value"]))
    return _core.fault_matrix_summary(
        case.index,
        _f64(on.t),
        _f64(on.x),
        _f64(on.v),
        _f64(on.p_l),
        _f64(on.p_r),
        _f64(on.ex_mm),
        _f64(on.valve_l),
        _f64(on.valve_r),
        _f64(on.extra["supervisor_level"]),
        bool(on.metrics["end_stop_hit"]),
        int(code[0]) if len(code) else None,
        int(counts[REASONS.index("nmpc_failure")]),
        P_ATM,
        P_SUPPLY,
        _T_S,
        spec,
    )


def pressure_violation(case: Case, fault: dict[str, Any], on: SimResult) -> str | None:
    """The first sample of the run ``on`` of ``case`` whose pressure breaks the rule under ``fault``."""
    v = _summary(case, on, fault)["pressure_violation"]
    return None if v is None else str(v)


def _row(case: Case, on: SimResult, off: SimResult) -> Row:
    s = _summary(case, on)
    safe = np.flatnonzero(on.extra["supervisor_level"] == 3)
    # The metrics' window (t >= 0.5 s) up to the safe state.
    upto = (on.t >= 0.5) & (on.t <= on.t[safe[0]]) if len(safe) else None
    r = s["rest"]
    return Row(
        case=case,
        level=int(s["level_max"]),
        max_ex_mm=float(on.metrics["max_abs_ex_mm"]) if upto is None else _peak(on.ex_mm[upto]),
        ex_after_mm=float(s["error_after_mm"]),
        safe_after_s=s["safe_after_s"],
        safe_reason=s["safe_reason"],
        nmpc_failures=int(s["nmpc_failures"]),
        rest=None if r is None else Rest(r["after_s"], float(r["peak_speed"]), float(r["end_stop_mm"])),
        pressure_violation=s["pressure_violation"],
        commands_ok=bool(s["commands_ok"]),
        end_stop=bool(s["end_stop_hit"]),
        back_to_zero=bool(s["back_to_zero"]),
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
