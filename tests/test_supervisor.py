"""The supervisor from Python: step never raises for four floats and gives finite commands in [-1, 1];
only a bad t raises InvalidInput; the scenario keys [supervisor] and [[faults]]; simulate with the
supervisor on; the fault matrix with its rules (every kind, with the supervisor on and off)."""

from __future__ import annotations

import math
import random

import pytest

import pm_axis
from pm_axis import InvalidInput, Scenario, Supervisor, simulate
from pm_axis.faults import CASES, run_case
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
