"""Each fit of `pm_axis.identify` against the known truth of a virtual rig (rig sensor noise)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

pytest.importorskip("scipy")

from identify_common import CUSTOM_PLANT, scenario, short_programs  # noqa: E402

import pm_axis  # noqa: E402
from pm_axis import identify  # noqa: E402

PLANTS = {
    "custom": CUSTOM_PLANT,
    "rig": {"force_map": "martens", "valve": {"time_constant": 3e-3}, "friction": True},
}


@pytest.fixture(scope="module", params=list(PLANTS))
def identified(request: pytest.FixtureRequest) -> tuple[identify.RigModel, dict[str, Any]]:
    sc = scenario(PLANTS[request.param])
    data = identify.virtual_rig(sc, short_programs(), seed=12)
    return identify.identify_rig(data), identify.truth_of(sc)


def test_force_map_within_one_percent_of_the_largest_force(identified: Any) -> None:
    model, truth = identified
    assert identify.force_map_error(model.to_dict()["force_map"], truth["force_map"]) < 0.01
    fit = model.force_map
    true = np.array(truth["force_map"]["fbar"] + truth["force_map"]["f"])
    assert np.all(np.abs(fit.values - true) <= 3 * fit.std_errors)


def test_volume_map_within_two_percent(identified: Any) -> None:
    model, truth = identified
    assert identify.volume_error(model.to_dict()["volume_map"], truth["volume_map"]) < 0.02
    true = np.array(truth["volume_map"]["a"] + [truth["volume_map"]["b1"]])
    fit = model.volume_map
    assert np.all(np.abs(fit.values - true) <= 3 * fit.std_errors)


def test_valve_within_targets_and_three_standard_errors(identified: Any) -> None:
    model, truth = identified
    d, v = model.to_dict(), truth["valve"]
    assert abs(d["valve"]["sonic_conductance"] / v["sonic_conductance"] - 1) < 0.03
    assert abs(d["valve"]["critical_ratio"] - v["critical_ratio"]) < 0.03
    assert abs(d["valve"]["time_constant"] / v["time_constant"] - 1) < 0.15
    se = model.std_errors()["valve"]
    for k in ("sonic_conductance", "critical_ratio", "time_constant"):
        assert abs(d["valve"][k] - v[k]) <= 3 * se[k], k
    assert abs(d["supply_pressure"] - truth["supply_pressure"]) <= 3 * se["supply_pressure"]


def test_friction_and_mass_within_targets_and_three_standard_errors(identified: Any) -> None:
    model, truth = identified
    d, se = model.to_dict(), model.std_errors()
    for k in ("coulomb", "viscous"):
        assert abs(d["friction"][k] / truth["friction"][k] - 1) < 0.15, k
    for k in ("coulomb", "static", "stribeck_velocity", "viscous"):
        assert abs(d["friction"][k] - truth["friction"][k]) <= 3 * se["friction"][k], k
    assert abs(d["mass"] / truth["mass"] - 1) < 0.03
    assert abs(d["mass"] - truth["mass"]) <= 3 * se["mass"]["mass"]


def test_model_dict_has_exactly_the_model_keys(identified: Any) -> None:
    model, _ = identified
    d = model.to_dict()
    assert tuple(d) == identify.MODEL_KEYS
    assert set(d["valve"]) == {"sonic_conductance", "critical_ratio", "time_constant"}
    assert set(d["friction"]) == {"coulomb", "static", "stribeck_velocity", "viscous"}
    assert set(d["volume_map"]) == {"a", "b0", "b1"}


def test_friction_error_includes_the_force_map_uncertainty() -> None:
    sc = scenario(CUSTOM_PLANT)
    progs = [p for p in short_programs() if p.purpose in ("force_map", "friction")]
    data = identify.virtual_rig(sc, progs, seed=5)
    fmap = identify.fit_force_map(data)
    with_map = identify.fit_friction(data, fmap, 34.0)
    without = identify.fit_friction(data, identify.fit_force.force_map_of(fmap), 34.0)
    assert np.all(with_map.std_errors >= without.std_errors)
    assert with_map.std_error("coulomb") > without.std_error("coulomb")


def test_a_volume_map_of_its_own_is_recovered_from_one_stated_volume() -> None:
    vol = {"a": [5.5e-4, 2.2e-3, -2.0e-3, -1.0e-3], "b0": 0.99, "b1": 0.8e-7}
    sc = scenario({**CUSTOM_PLANT, "volume_map": vol})
    try:
        pm_axis.Scenario.from_dict(sc)
    except pm_axis.InvalidInput as e:
        if "plant.volume_map" in str(e):
            pytest.skip(f"the scenario's [plant] does not take volume_map yet ({e})")
        raise
    progs = [p for p in short_programs() if p.purpose in ("volume_map", "valve")]
    data = identify.virtual_rig(sc, progs, seed=2)
    dl_ref = 0.1
    v_ref = float(identify._model.volume(vol["a"], vol["b0"], vol["b1"], "l", [dl_ref], [1e5])[0])
    fit = identify.fit_volume_map(data, reference_volume=(dl_ref, v_ref))
    assert identify.volume_error(identify.fit_volume.volume_map_of(fit), vol) < 0.02
    valve = identify.fit_valve(data, fit)
    assert abs(valve.value("sonic_conductance") / 3.1e-8 - 1) < 0.03
