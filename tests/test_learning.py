"""Online learning (`[controller.learning]`, docs/learning.md): what a user gets from it on the built-ins and
on a plant it was not tuned on, the learned model carried into the next run, and its bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pm_axis
import pm_axis.faults
from pm_axis import InvalidInput, Scenario
from pm_axis.learning_study import HELD_OUT, force_difference_error, two_runs

LEARN = {"learning": {"enabled": True}}


@pytest.mark.parametrize(("preset", "limit"), [("paper", 0.55), ("tuned", 0.22)])
def test_a_second_run_on_rig_tracks_like_the_plants_force_map(preset: str, limit: float) -> None:
    rig = Scenario.builtin("rig").replace(controller={"preset": preset})
    datasheet = pm_axis.simulate(rig).metrics["max_abs_ex_mm"]
    first, second = two_runs(rig)
    assert second.metrics["max_abs_ex_mm"] <= limit < datasheet
    assert first.metrics["max_abs_ex_mm"] < datasheet
    # F_l - F_r, the part of (4) that the carriage equation determines, within 3 % over the working range.
    assert force_difference_error(second.learned_model(), rig.resolved()["plant"]) <= 0.03


def test_learning_does_no_harm_where_nothing_is_wrong() -> None:
    nominal = Scenario.builtin("nominal")
    off = pm_axis.simulate(nominal).metrics["max_abs_ex_mm"]
    on = pm_axis.simulate(nominal.replace(controller=LEARN))
    assert on.metrics["max_abs_ex_mm"] <= 1.05 * off
    assert force_difference_error(on.learned_model(), nominal.resolved()["plant"]) <= 0.01
    v = on.learned["values"]
    # The plant has neither friction nor hysteresis: what is learned of them is below 1 % of its ~1500 N.
    for name in ("coulomb", "static_excess", "hysteresis"):
        assert abs(v[name]) < 15.0, (name, v[name])
    assert abs(v["viscous"]) * 0.5 < 15.0


def test_on_rig_hard_the_first_run_is_not_worse_by_more_than_five_percent() -> None:
    for preset in ("paper", "tuned"):
        sc = Scenario.builtin("rig_hard").replace(controller={"preset": preset})
        off = pm_axis.simulate(sc).metrics["max_abs_ex_mm"]
        on = pm_axis.simulate(sc.replace(controller=LEARN)).metrics["max_abs_ex_mm"]
        assert on <= 1.05 * off, (preset, on, off)


@pytest.mark.parametrize("name", list(HELD_OUT))
def test_a_held_out_plant_after_two_runs(name: str) -> None:
    sc = Scenario.builtin("rig").replace(plant=HELD_OUT[name])
    datasheet = pm_axis.simulate(sc).metrics["max_abs_ex_mm"]
    _, second = two_runs(sc)
    assert second.metrics["max_abs_ex_mm"] <= 0.55 * datasheet


def test_the_estimates_over_time_and_within_their_bounds() -> None:
    sc = Scenario.builtin("rig").replace(controller=LEARN)
    r = pm_axis.simulate(sc)
    assert set(r.learning) == set(r.learned["values"])
    for name, series in r.learning.items():
        assert series.shape == r.t.shape and np.isfinite(series).all(), name
        assert series[-1] == pytest.approx(r.learned["values"][name])
    counts = r.learned["counts"]
    assert counts["updates"] > 1000 and counts["rejected"] == 0 and counts["unexcited"] > 0
    # Nothing is learned while the carriage holds still: once it has rested for 0.2 s (the filters' five
    # time constants), no value moves.
    rest = np.convolve((np.abs(r.v) < 1e-3).astype(float), np.ones(40), mode="full")[: r.v.size] == 40
    assert rest.sum() > 1000
    for name, series in r.learning.items():
        assert np.all(np.diff(series)[rest[1:]] == 0.0), name
    ctrl = pm_axis.AxisController(sc)
    ctrl.reset(ctrl.start_state()[:4])
    status = ctrl.learning()
    assert status is not None
    assert "mass" not in status["learns"] and "fbar_0" in status["learns"]
    for name in status["learns"]:
        lo, hi = status["bounds"][name]
        assert lo <= r.learned["values"][name] <= hi, name
    assert pm_axis.AxisController(Scenario.builtin("rig")).learning() is None


def test_the_learned_model_is_a_controller_model_table_the_next_run_starts_from() -> None:
    sc = Scenario.builtin("rig").replace(controller=LEARN)
    r = pm_axis.simulate(sc)
    model = r.learned_model()
    assert model["volume_map"] == "nominal" and model["friction"]["coulomb"] > 0
    nxt = sc.replace(controller={"model": model})
    assert nxt.resolved()["controller"]["model"]["force_map"] == model["force_map"]
    with pytest.raises(InvalidInput, match="did not learn"):
        pm_axis.simulate(Scenario.builtin("rig")).learned_model()


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "pm_axis.cli", *args], cwd=cwd, capture_output=True, text=True, check=False
    )


def test_simulate_save_model_writes_a_scenario_that_runs_from_the_learned_model(tmp_path: Path) -> None:
    (tmp_path / "learn.toml").write_text('base = "rig"\n[controller.learning]\nenabled = true\n')
    p = _cli("simulate", "learn.toml", "--quiet", "--json", "--save-model", "learned.toml", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["learned"]["counts"]["updates"] > 0
    text = (tmp_path / "learned.toml").read_text()
    assert "base =" not in text and "[controller.model.force_map]" in text
    # Self-contained: it runs from anywhere, without the scenario file it was learned on.
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "learned.toml").write_text(text)
    (tmp_path / "learn.toml").rename(tmp_path / "moved.toml")
    second = _cli("simulate", "learned.toml", "--quiet", "--json", cwd=elsewhere)
    assert second.returncode == 0, second.stderr
    again = json.loads(second.stdout)
    # The second run starts where the first ended: it learns on from the saved model.
    assert again["learned"]["values"]["coulomb"] == pytest.approx(out["learned"]["values"]["coulomb"], rel=0.05)
    table = _cli("simulate", "moved.toml", "--quiet", cwd=tmp_path)
    assert "learned" in table.stdout and "coulomb" in table.stdout


def test_save_model_without_learning_is_one_error_line(tmp_path: Path) -> None:
    p = _cli("simulate", "rig", "--quiet", "--save-model", "m.toml", cwd=tmp_path)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [
        "pm-axis: error: --save-model: rig does not learn: set [controller.learning] enabled = true"
    ]
    assert not (tmp_path / "m.toml").exists()


@pytest.mark.parametrize(
    ("controller", "key"),
    [
        ({"learning": {"enabled": True, "bounds": {"fbar": [1.5, 2.0]}}}, "controller.learning.bounds.fbar"),
        (
            {"learning": {"enabled": True, "bounds": {"mass": [35.0, 40.0]}, "force_map": False, "mass": True}},
            "controller.learning.bounds.mass",
        ),
        ({"learning": {"enabled": True, "bounds": {"coulomb": [20.0, 30.0]}}}, "controller.learning.bounds.coulomb"),
        ({"learning": {"enabled": True, "forgetting_factor": 0.0}}, "controller.learning.forgetting_factor"),
        ({"learning": {"enabled": True, "forgetting_factor": 1.5}}, "controller.learning.forgetting_factor"),
        ({"learning": {"enabled": True, "mass": True}}, "controller.learning.mass"),
        ({"learning": {"enabled": True, "update_interval": 0.0025}}, "controller.learning.update_interval"),
        ({"learning": {"enabled": True, "speed": 1.0}}, "controller.learning.speed"),
        ({"model": {"hysteresis": {"force": -1.0}}}, "controller.model.hysteresis.force"),
        ({"model": {"hysteresis": {"elements": 0}}}, "controller.model.hysteresis.elements"),
        ({"model": {"hysteresis": {"deflection": 0.0}}}, "controller.model.hysteresis.deflection"),
    ],
)
def test_bad_learning_and_hysteresis_keys_name_the_key(controller: dict[str, object], key: str) -> None:
    with pytest.raises(InvalidInput) as e:
        pm_axis.simulate(Scenario.builtin("rig").replace(controller=controller))
    assert key in str(e.value)


@pytest.mark.parametrize("case", pm_axis.faults.CASES, ids=lambda c: c.name)
def test_the_fault_matrix_holds_every_rule_with_learning_on(case: pm_axis.faults.Case) -> None:
    row = pm_axis.faults.run_case(case, controller=LEARN)
    assert row.violations() == [], row
