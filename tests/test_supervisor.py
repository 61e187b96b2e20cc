"""The supervisor from Python: step never raises for four floats and gives finite commands in [-1, 1];
only a bad t raises InvalidInput; the scenario keys [supervisor] and [[faults]]; simulate with the
supervisor on; the fault matrix with its rules (every kind, with the supervisor on and off): the NMPC's
level-1 fallback, the safe state's reason, the pressures against the supply in force, how a stopped
carriage came to rest."""

from __future__ import annotations

import math
import random
from dataclasses import replace

import pytest

import pm_axis
from pm_axis import InvalidInput, Scenario, Supervisor, simulate
from pm_axis.analysis import RIG_BOUNDS
from pm_axis.faults import CASES, DL_MAX, Case, matrix_scenario, pressure_violation, rest_cells, run_case
from pm_axis.plant import Plant
from pm_axis.supervisor import REASONS

WILD = [math.nan, math.inf, -math.inf, 1e300, -1e300, 5e-324, -0.0, 1e9, -1.0, 0.5, 4e5]


def _loop() -> tuple[Supervisor, Plant]:
    sup = Supervisor("rig")
    plant = Plant("rig")
    plant.set_state(pm_axis.AxisController("rig").start_state())
    return sup, plant


def test_step_never_raises_for_four_floats_and_commands_stay_bounded() -> None:
    sup, plant = _loop()
    sup.reset(plant.state[:4])
    rng = random.Random(1)
    dt = sup.inner_sample_time
    for k in range(1500):
        y = [float(v) for v in plant.state[:4]]
        if k % 4 == 0:
            y = [rng.choice(WILD) if rng.random() < 0.5 else v for v in y]
        s = sup.step(k * dt, y)
        assert all(math.isfinite(v) and -1.0 <= v <= 1.0 for v in s), s
        plant.step(s[0], s[1], dt)
    st = sup.status()
    assert st["counts"]["non_finite"] > 0
    assert set(st["counts"]) == set(REASONS)
    assert all(0 <= code < len(REASONS) for _, _, code in sup.events())
    assert len(sup.events()) <= 64


def test_only_a_bad_time_raises() -> None:
    sup, plant = _loop()
    sup.reset(plant.state[:4])
    sup.step(0.0, [math.nan] * 4)
    sup.step(1e-3, [math.inf, 1e9, -1.0, 0.0])
    for t in (math.nan, math.inf, 0.0, -1.0):
        with pytest.raises(InvalidInput, match="t"):
            sup.step(t, plant.state[:4])
    with pytest.raises(InvalidInput, match="measurement"):
        sup.step(2e-3, [1.0, 2.0])


def test_scenario_keys_are_checked_by_name() -> None:
    s = Scenario(
        {
            "supervisor": {"enabled": True, "hold_time": 0.2},
            "faults": [{"kind": "payload", "start": 1, "end": 2, "value": 5}],
        }
    )
    assert s["supervisor"]["stop_margin"] == 0.01
    with pytest.raises(InvalidInput, match="supervisor.hold_time"):
        Scenario({"supervisor": {"hold_time": -1}})
    with pytest.raises(InvalidInput, match="supervisor.deadline"):
        Scenario({"supervisor": {"deadline": 1e-4}})
    with pytest.raises(InvalidInput, match=r"faults\[0\].kind"):
        Scenario({"faults": [{"kind": "gremlin", "start": 0, "end": 1}]})
    with pytest.raises(InvalidInput, match=r"faults\[0\].channel"):
        Scenario({"faults": [{"kind": "sensor_dropout", "channel": "l", "start": 0, "end": 1}]})
    with pytest.raises(InvalidInput, match=r"faults\[0\].end"):
        Scenario({"faults": [{"kind": "leak", "channel": "l", "start": 2, "end": 1, "value": 1e-9}]})


def test_simulate_without_faults_is_the_same_with_the_supervisor() -> None:
    base = Scenario.builtin("rig").replace(
        trajectory={"x0": 0.155, "p_mean0": 4e5, "moves": [{"start": 0.5, "duration": 1.0, "x": 0.1}]}
    )
    off = simulate(base)
    on = simulate(base.replace(supervisor={"enabled": True}))
    assert on.metrics["supervisor_level_max"] == 0 and not on.metrics["safe_state_entered"]
    assert on.metrics["max_abs_ex_mm"] == off.metrics["max_abs_ex_mm"]
    assert float(on.extra["supervisor_level"].max()) == 0.0


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_fault_matrix(case) -> None:  # type: ignore[no-untyped-def]
    row = run_case(case)
    assert row.violations() == [], row


def _case(name: str) -> Case:
    return next(c for c in CASES if c.name == name)


def test_an_nmpc_failure_gives_the_level_one_fallback_and_the_nmpc_runs_again() -> None:
    case = _case("nmpc_failure, 0.2 s")
    out = simulate(matrix_scenario(case, True))
    level = out.extra["supervisor_level"]
    window = (out.t >= case.fault["start"]) & (out.t < case.fault["end"])
    assert set(level[window]) == {1.0}
    assert set(level[~window]) == {0.0}
    counts = dict(zip(REASONS, out.extra["supervisor_counts"], strict=True))
    # The NMPC is due again after each failure: it fails at every inner sample of the window.
    assert counts["nmpc_failure"] == int(window.sum())
    assert len(out.extra["supervisor_safe_reason"]) == 0
    assert out.metrics["supervisor_level_max"] == 1 and not out.metrics["safe_state_entered"]
    with pytest.raises(InvalidInput, match=r"faults\[0\].channel"):
        Scenario({"faults": [{"kind": "nmpc_failure", "channel": "x", "start": 0, "end": 1}]})


def test_the_matrix_checks_the_reason_and_the_supply_in_force() -> None:
    case = _case("supply_drop to 2.5 bar")
    row = run_case(case)
    assert row.violations() == []
    assert replace(row, safe_reason="watchdog").violations() == ["safe state for watchdog, not tracking_error"]
    # The same run held to a supply of 1.2 bar from t = 0: the muscles hold more than 1.1 x 1.2 bar, which the
    # rule of 1.1 x the nominal supply would not see.
    on = simulate(matrix_scenario(case, True))
    assert pressure_violation(case, {**case.fault, "start": 0.0, "value": 1.2e5}, on) is not None
    assert pressure_violation(case, case.fault, on) is None


def test_a_safe_state_case_reports_how_the_carriage_came_to_rest() -> None:
    row = run_case(_case("sensor_dropout x, 0.5 s"))
    assert row.safe_reason == "fault_timeout" and row.rest is not None
    # Up to the safe state the error is the tracking error; after it the trajectory moves on without the carriage.
    on = simulate(matrix_scenario(row.case, True))
    assert row.max_ex_mm <= RIG_BOUNDS["max_abs_ex_mm"] < on.metrics["max_abs_ex_mm"]
    assert row.rest.after_s is not None and 0.0 < row.rest.after_s < 1.5
    assert row.rest.peak_speed >= 0.4
    assert 10.0 < row.rest.end_stop_mm < 0.5 * DL_MAX * 1e3
    assert rest_cells(row)[0] == f"{row.rest.after_s * 1e3:.0f}"


def test_the_reproduce_table_shows_the_supervisors_rows_only_for_supervised_runs() -> None:
    from pm_axis.cli.reproduce import reproduce_markdown

    short = Scenario.builtin("nominal").replace(duration=1.0, record_interval=0.0)
    plain = reproduce_markdown({"nominal": simulate(short)})
    assert "supervisor level" not in plain and "safe state" not in plain
    assert "without the supervisor" in plain
    supervised = reproduce_markdown({"nominal": simulate(short.replace(supervisor={"enabled": True}))})
    assert "| supervisor level | 0 |" in supervised and "| safe state | no |" in supervised
