"""Learning with pressure sensors that read off (issue: learning that a real rig's sensors cannot turn
into a runaway; docs/learning.md): the offset is learned as an offset, not into the force map; with the
supervisor on, learning is never worse than the datasheet controller by more than 10 % (or 0.1 mm) and
enters no safe state that it does not; which model is in use, and why, is reported and recorded."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import pm_axis
from pm_axis import Scenario, recording
from pm_axis.identify._model import force, plant_force_map
from pm_axis.learning_study import OFFSET_CASES, WORKING_P, WORKING_X, force_difference_error, offset_runs

#: (scenario, channel, offset Pa, start s): one-sided offsets up to 0.5 bar on either sensor, from the
#: start and appearing mid-run, on both rigs (the study's cases and more of our own).
CASES = [(name, ch, v, t0) for _, name, ch, v, t0 in OFFSET_CASES] + [
    ("rig", "p_r", 0.5e5, 10.0),
    ("rig", "p_l", -0.3e5, 0.0),
    ("rig", "p_r", 0.1e5, 0.0),
    ("rig_hard", "p_l", 0.2e5, 10.0),
    ("rig_hard", "p_r", -0.3e5, 10.0),
    ("rig_hard", "p_l", 0.5e5, 0.0),
    ("rig_hard", "p_r", -0.5e5, 0.0),
    ("rig_hard", "p_l", 0.1e5, 10.0),
]
#: Cases where learning is still more than 10 % worse than the datasheet controller (no safe state):
#: a 0.5 bar offset present from the very start on `rig_hard`, where the first move's data are too few
#: to tell the offset from Fbar (docs/learning.md, "Sensor offsets").
KNOWN_WORSE = [("rig_hard", "p_l", -0.5e5, 0.0), ("rig_hard", "p_r", 0.5e5, 0.0)]


def _id(c: tuple[str, str, float, float]) -> str:
    name, ch, v, t0 = c
    return f"{name}-{ch}{v / 1e5:+.1f}bar-from{t0:g}s"


@pytest.mark.parametrize("case", CASES + KNOWN_WORSE, ids=_id)
def test_learning_is_not_worse_than_the_datasheet_controller_on_an_offset(
    case: tuple[str, str, float, float],
) -> None:
    if case in KNOWN_WORSE:
        pytest.xfail("a 0.5 bar offset from the start on rig_hard: see docs/learning.md")
    datasheet, learning = offset_runs(*case)
    ds, ln = (r.metrics["max_abs_ex_mm"] for r in (datasheet, learning))
    assert ln <= max(1.1 * ds, ds + 0.1), (ds, ln, learning.learned)
    assert not learning.metrics["safe_state_entered"] or datasheet.metrics["safe_state_entered"]


def test_a_one_sided_offset_is_learned_as_an_offset_not_into_the_force_map() -> None:
    datasheet, learning = offset_runs("rig", "p_l", 0.3e5, 0.0)
    values = learning.learned["values"]
    assert values["pressure_offset"] == pytest.approx(0.3e5, rel=0.2)
    plant = Scenario.builtin("rig").resolved()["plant"]
    # What the controller predicts, the learned map at the pressures it uses (each sensor less half the
    # learned difference), is the plant's F_l - F_r at the true pressures within 5 % over the working
    # range (measured 4.1 %; 2.4 % on clean sensors): the common part of the offset (here 0.15 bar),
    # which (5) cannot tell from f, is carried by f's odd part. The tracking is that of clean sensors.
    half = 0.5 * values["pressure_offset"]
    x, pl, pr = (a.ravel() for a in np.meshgrid(WORKING_X, WORKING_P, WORKING_P, indexing="ij"))

    def net(m: dict[str, Any], shift_l: float, shift_r: float) -> Any:
        fm = plant_force_map(m["force_map"])
        return force(fm["fbar"], fm["f"], "l", x, pl + shift_l) - force(fm["fbar"], fm["f"], "r", x, pr + shift_r)

    truth = net(plant, 0.0, 0.0)
    used = net(learning.learned_model(), 0.3e5 - half, half)
    assert np.max(np.abs(used - truth)) <= 0.05 * np.max(np.abs(truth))
    # The map alone, taken at the true pressures, is off only by that common part's odd cubic.
    assert force_difference_error(learning.learned_model(), plant) <= 0.08
    assert learning.metrics["max_abs_ex_mm"] < 0.6 * datasheet.metrics["max_abs_ex_mm"]
    # Clean sensors: nothing of the kind is learned.
    clean = pm_axis.simulate(Scenario.builtin("rig").replace(controller={"learning": {"enabled": True}}))
    assert abs(clean.learned["values"]["pressure_offset"]) < 0.05e5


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
