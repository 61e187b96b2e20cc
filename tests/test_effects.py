"""The plant and sensor effects from Python: with every effect off the built-in scenarios give the metrics
of the commit before the effects (fixture, to 1e-5 relative: the plant's integrator has changed since),
the effect keys are checked by the schema, and `rig_hard` runs with all of them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import pm_axis
from pm_axis import InvalidInput, Plant, Scenario, simulate

FIXTURE = json.loads((Path(__file__).parent / "fixtures" / "effects_off_fc5e9cb.json").read_text())


def _cases() -> dict[str, Scenario]:
    import importlib.util

    spec = importlib.util.spec_from_file_location("make", Path(__file__).parent / "fixtures" / "make_effects_off.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.CASES  # type: ignore[no-any-return]


@pytest.mark.parametrize("name", sorted(FIXTURE))
def test_effects_off_reproduce_the_commit_before_them(name: str) -> None:
    r = simulate(_cases()[name])
    want = FIXTURE[name]
    # Every metric the commit had (metrics added later, e.g. the supervisor's, are new keys). That commit
    # stepped the spool lag by RK4 at 1e-4 s; the plant now integrates the lag exactly in steps of up to
    # 1e-3 s, cut where a spool passes through 0. Both are converged: they agree to 1e-5 relative, or to
    # 1e-9 (mm, bar) in a metric that is 0 but for rounding (nominal's steady-state errors).
    for k, v in want["metrics"].items():
        if isinstance(v, bool):
            assert r.metrics[k] == v, k
        else:
            assert r.metrics[k] == pytest.approx(v, rel=1e-5, abs=1e-9), k
    assert float(r.x.sum()) == pytest.approx(want["sum_x"], rel=1e-5)
    assert float(r.p_l.sum()) == pytest.approx(want["sum_p_l"], rel=1e-5)
    assert float(r.valve_r.sum()) == pytest.approx(want["sum_valve_r"], rel=1e-5)


def test_effects_are_off_by_default() -> None:
    d = Scenario().to_dict()
    assert d["plant"]["hysteresis"] is False
    assert d["plant"]["supply_reservoir"] is False
    s = d["sensors"]
    keys = ("position_delay", "pressure_delay", "position_resolution", "pressure_resolution")
    assert [s[k] for k in keys] == [0, 0, 0, 0]
    assert s["velocity"] == "measured"
    assert d["controller"]["compute_delay"] == 0


@pytest.mark.parametrize(
    ("section", "key", "value"),
    [
        ("sensors", "position_delay", -1e-3),
        ("sensors", "pressure_resolution", 1e9),
        ("sensors", "velocity", "tachometer"),
        ("controller", "compute_delay", 0.5),
    ],
)
def test_bad_effect_values_name_their_key(section: str, key: str, value: object) -> None:
    with pytest.raises(InvalidInput, match=f"{section}.{key}"):
        Scenario({section: {key: value}})


def test_bad_hysteresis_and_reservoir_values_name_their_key() -> None:
    with pytest.raises(InvalidInput, match="plant.hysteresis.elements"):
        Scenario({"plant": {"hysteresis": {"elements": 100}}})
    with pytest.raises(InvalidInput, match="plant.supply_reservoir.volume"):
        Scenario({"plant": {"supply_reservoir": {"volume": 0.0}}})


def test_plant_extra_state_holds_the_reservoirs_and_the_hysteresis() -> None:
    p = Plant({"plant": {"hysteresis": True, "supply_reservoir": True}})
    assert p.state.shape == (6,)
    x = p.extra_state
    assert np.array_equal(x["supply_pressure"], [7e5, 7e5])
    assert x["hysteresis_sliders"].shape == (2, 8)
    p.step(1.0, 0.0, 0.02)
    x = p.extra_state
    assert x["supply_pressure"][0] < 7e5 and x["supply_pressure"][1] == 7e5
    assert x["hysteresis_force"].shape == (2,)
    off = Plant("rig").extra_state
    assert off["hysteresis_sliders"].shape == (2, 0)
    assert np.array_equal(off["hysteresis_force"], [0.0, 0.0])


def test_rig_hard_has_every_effect_and_a_controller_model_unlike_its_plant() -> None:
    d = Scenario.builtin("rig_hard").to_dict()
    assert d["plant"]["hysteresis"] and d["plant"]["supply_reservoir"]
    s = d["sensors"]
    assert s["position_delay"] > 0 and s["pressure_delay"] > 0
    assert s["position_resolution"] > 0 and s["pressure_resolution"] > 0
    assert s["velocity"] == "encoder"
    assert d["controller"]["compute_delay"] > 0
    m = d["controller"]["model"]
    assert m["volume_map"] != d["plant"]["volume_map"]
    assert m["valve"]["sonic_conductance"] != d["plant"]["valve"]["sonic_conductance"]
    assert Scenario.builtin("rig_hard_no_observer").to_dict()["controller"]["observer"] is False
    assert "rig_hard" in pm_axis.BUILTIN_NAMES


def test_each_effect_changes_the_closed_loop_and_runs_are_deterministic() -> None:
    move = {"start": 0.5, "duration": 1.0, "x": 0.05}
    base = Scenario.builtin("rig").replace(trajectory={"x0": 0.155, "moves": [move]})
    ref = simulate(base).metrics["max_abs_ex_mm"]
    for change in (
        {"plant": {"hysteresis": True}},
        {"plant": {"supply_reservoir": True}},
        {"sensors": {"position_delay": 2e-3}},
        {"sensors": {"pressure_delay": 2e-3}},
        {"sensors": {"position_resolution": 5e-5}},
        {"sensors": {"pressure_resolution": 2000.0}},
        {"sensors": {"velocity": "encoder", "velocity_filter": 2e-3}},
        {"controller": {"compute_delay": 2.5e-3}},
    ):
        s = base.replace(**change)
        a, b = simulate(s).metrics, simulate(s).metrics
        assert a == b, change
        assert a["max_abs_ex_mm"] != ref, change
