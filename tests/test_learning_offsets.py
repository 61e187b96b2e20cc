"""Learning with pressure sensors that read off (issue: learning that a real rig's sensors cannot turn
into a runaway; docs/learning.md): the offset is learned as an offset, not into the force map; with the
supervisor on, learning is never worse than the datasheet controller by more than 10 % (or 0.1 mm) and
enters no safe state that it does not; which model is in use, and why, is reported and recorded."""

from __future__ import annotations

import numpy as np
import pytest

import pm_axis
from pm_axis import Scenario, recording
from pm_axis.learning_study import OFFSET_SWEEP, force_difference_error, offset_runs


def _id(c: tuple[str, str, float, float]) -> str:
    name, ch, v, t0 = c
    return f"{name}-{ch}{v / 1e5:+.1f}bar-from{t0:g}s"


@pytest.mark.parametrize("case", OFFSET_SWEEP, ids=_id)
def test_learning_is_not_worse_than_the_datasheet_controller_on_an_offset(
    case: tuple[str, str, float, float],
) -> None:
    datasheet, learning = offset_runs(*case)
    ds, ln = (r.metrics["max_abs_ex_mm"] for r in (datasheet, learning))
    assert ln <= max(1.1 * ds, ds + 0.1), (ds, ln, learning.learned)
    assert not learning.metrics["safe_state_entered"] or datasheet.metrics["safe_state_entered"]


def test_a_one_sided_offset_appearing_mid_run_is_learned_as_an_offset() -> None:
    # From 5 s on: the start-up calibration does not see it, learning must.
    datasheet, learning = offset_runs("rig", "p_l", 0.3e5, 5.0)
    assert learning.learned["values"]["pressure_offset"] == pytest.approx(0.3e5, rel=0.1)
    series = learning.learning["pressure_offset"][learning.t >= 8.0]
    # From 3 s after the first move after it (5.5 s): the offset the controller takes off is the
    # sensor's on the median (its memory is 0.5 s of motion: it follows a drift, and it varies).
    assert float(np.median(series)) == pytest.approx(0.3e5, rel=0.1)
    assert float(np.mean(np.abs(series - 0.3e5) < 0.12e5)) > 0.8
    assert learning.metrics["max_abs_ex_mm"] < datasheet.metrics["max_abs_ex_mm"]
    # Clean sensors: nothing of the kind is learned.
    clean = pm_axis.simulate(Scenario.builtin("rig").replace(controller={"learning": {"enabled": True}}))
    assert abs(clean.learned["values"]["pressure_offset"]) < 0.05e5


def test_the_start_up_calibration_takes_an_offset_present_from_the_start_off_both_sensors() -> None:
    _, learning = offset_runs("rig", "p_r", -0.4e5, 0.0)
    clean = pm_axis.simulate(
        Scenario.builtin("rig").replace(supervisor={"enabled": True}, controller={"learning": {"enabled": True}})
    )
    # Both offsets are calibrated (not only their difference): the run is the clean one but for the
    # calibration's noise, nothing is left for learning to take, and the force map is the clean one's.
    assert learning.metrics["max_abs_ex_mm"] == pytest.approx(clean.metrics["max_abs_ex_mm"], rel=0.05)
    assert abs(learning.learned["values"]["pressure_offset"]) < 0.05e5
    plant = Scenario.builtin("rig").resolved()["plant"]
    assert force_difference_error(learning.learned_model(), plant) <= 0.03
    uncalibrated = pm_axis.simulate(
        Scenario.builtin("rig").replace(
            supervisor={"enabled": True},
            faults=[{"kind": "sensor_bias", "channel": "p_r", "start": 0.0, "end": 1e6, "value": -0.4e5}],
            controller={"learning": {"enabled": True, "calibrate": False}},
        )
    )
    assert uncalibrated.learned["values"]["pressure_offset"] == pytest.approx(0.4e5, rel=0.2)


def test_the_model_in_use_and_why_is_reported_while_running_and_recorded(tmp_path) -> None:
    sc = Scenario.builtin("rig").replace(
        duration=4.0, supervisor={"enabled": True}, controller={"learning": {"enabled": True}}
    )
    sup = pm_axis.Supervisor(sc)
    sup.reset(pm_axis.AxisController(sc).start_state()[:4])
    st = sup.status()["learning"]
    assert st["in_use"] == "estimate" and st["state"] == "learning" and st["reason"] is None
    assert set(st["prior"]) == set(st["values"]) == set(st["last_good"]) == set(st["estimate"])
    ctrl = pm_axis.AxisController(sc)
    assert ctrl.learning()["in_use"] == "estimate"
    assert pm_axis.AxisController(Scenario.builtin("rig")).learning() is None
    res = pm_axis.simulate(sc, record=tmp_path / "learn.mcap")
    rec = recording.read(tmp_path / "learn.mcap")
    assert "/pm_axis/learning" in rec.topics
    assert len(rec.column("learning", "t")) == len(res.t)
    assert set(rec.column("learning", "in_use")) <= {"prior", "last_good", "estimate"}
    assert rec.column("learning", "pressure_offset") == pytest.approx(res.learning["pressure_offset"])
    # The result's arrays hold the same: the codes of the model in use (0 prior, 1 last good, 2 estimate).
    names = ("prior", "last_good", "estimate")
    assert [names[c] for c in res.extra["model_in_use"]] == list(rec.column("learning", "in_use"))
    plain = tmp_path / "plain.mcap"
    pm_axis.simulate(Scenario.builtin("rig").replace(duration=1.0), record=plain)
    assert "/pm_axis/learning" not in recording.read(plain).topics
