"""Each fit of `pm_axis.identify` against the known truth of a virtual rig (rig sensor noise): accuracy, and
standard errors that mean what they say over many noise seeds (the coverage test)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

pytest.importorskip("scipy")

from identify_common import CUSTOM_PLANT, scenario, short_programs  # noqa: E402

import pm_axis  # noqa: E402
from pm_axis import identify  # noqa: E402
from pm_axis.identify.fit_valve import _Trace, start_guess  # noqa: E402

PLANTS = {
    "custom": CUSTOM_PLANT,
    "rig": {"force_map": "martens", "valve": {"time_constant": 3e-3}, "friction": True},
}


#: The noise seeds of the coverage test, per plant (fixed: the test is deterministic).
SEEDS = {"custom": range(100, 120), "rig": range(200, 220)}


def _true_values(truth: dict[str, Any]) -> dict[str, np.ndarray]:
    """The true value of every fitted parameter, by fit, in each fit's order of names."""
    v, fr = truth["valve"], truth["friction"]
    return {
        "force_map": np.array(truth["force_map"]["fbar"] + truth["force_map"]["f"]),
        "volume_map": np.array(truth["volume_map"]["a"] + [truth["volume_map"]["b1"]]),
        "valve": np.array([v["sonic_conductance"], v["critical_ratio"], v["time_constant"], truth["supply_pressure"]]),
        "friction": np.array([fr[k] for k in ("coulomb", "static", "stribeck_velocity", "viscous")]),
        "mass": np.array([truth["mass"]]),
    }


@dataclass
class Seeds:
    """The identified models of one plant over `SEEDS`, the truth, and z = (fit - true) / std error by fit."""

    plant: str
    models: list[identify.RigModel]
    truth: dict[str, Any]
    z: dict[str, np.ndarray]


@pytest.fixture(scope="module", params=list(PLANTS))
def seeds(request: pytest.FixtureRequest) -> Seeds:
    sc = scenario(PLANTS[request.param])
    truth = identify.truth_of(sc)
    true = _true_values(truth)
    models = [identify.identify_rig(identify.virtual_rig(sc, short_programs(), seed=s)) for s in SEEDS[request.param]]
    z = {k: np.array([(m.fits[k].values - true[k]) / m.fits[k].std_errors for m in models]) for k in true}
    return Seeds(request.param, models, truth, z)


def test_standard_errors_cover_the_truth_over_many_seeds(seeds: Seeds) -> None:
    """Over the seeds z spreads like a standard normal for every parameter of every fit: its standard
    deviation between 0.7 and 1.4, at least 90 % of |z| below 2 in every fit (95 % expected), and no bias:
    its mean within 3 standard errors of a mean of 0 (the force map's pressure noise read as part of the map
    by ordinary least squares put it at 0.6-0.8 on the custom plant)."""
    for fit, z in seeds.z.items():
        names = seeds.models[0].fits[fit].names
        spread = dict(zip(names, z.std(axis=0).round(2), strict=True))
        mean = dict(zip(names, z.mean(axis=0).round(2), strict=True))
        inside = float(np.mean(np.abs(z) < 2))
        where = f"{seeds.plant} {fit}: z spreads {spread}, means {mean}, |z| < 2 in {inside:.0%}"
        assert all(0.7 <= s <= 1.4 for s in spread.values()) and inside >= 0.9, where
        assert all(abs(m) <= 3 / np.sqrt(len(z)) for m in mean.values()), where


def test_every_seed_within_the_accuracy_targets(seeds: Seeds) -> None:
    truth = seeds.truth
    for m in seeds.models:
        d = m.to_dict()
        assert identify.force_map_error(d["force_map"], truth["force_map"]) < 0.01
        assert identify.volume_error(d["volume_map"], truth["volume_map"]) < 0.02
        v = truth["valve"]
        assert abs(d["valve"]["sonic_conductance"] / v["sonic_conductance"] - 1) < 0.03
        assert abs(d["valve"]["critical_ratio"] - v["critical_ratio"]) < 0.03
        assert abs(d["valve"]["time_constant"] / v["time_constant"] - 1) < 0.15
        for k in ("coulomb", "viscous"):
            assert abs(d["friction"][k] / truth["friction"][k] - 1) < 0.15, k
        assert abs(d["mass"] / truth["mass"] - 1) < 0.03
        assert m.warnings() == []


def test_model_dict_has_exactly_the_model_keys(seeds: Seeds) -> None:
    d = seeds.models[0].to_dict()
    assert tuple(d) == identify.MODEL_KEYS
    assert set(d["valve"]) == {"sonic_conductance", "critical_ratio", "time_constant"}
    assert set(d["friction"]) == {"coulomb", "static", "stribeck_velocity", "viscous"}
    assert set(d["volume_map"]) == {"a", "b0", "b1"}


def test_the_valve_fit_starts_from_the_data_not_from_a_scenario() -> None:
    """rig's valve is the datasheet's (C, b) with a 3 ms spool lag: the fit's start is none of them."""
    sc = scenario(PLANTS["rig"])
    progs = [p for p in short_programs() if p.purpose in ("volume_map", "valve")]
    data = identify.virtual_rig(sc, progs, seed=1)
    vol = identify.fit_volume.volume_map_of(identify.fit_volume_map(data))
    tests = [_Trace(d) for d in data if d.purpose == "valve"]
    p0s = np.array([tr.p0[tr.sides[0]] for tr in tests])
    pre = identify._model.PRESETS
    start = start_guess(tests, vol, p0s, pre["polytropic_exponent"], pre["temperature"])
    true = identify.truth_of(sc)["valve"]
    for k, name in enumerate(("sonic_conductance", "critical_ratio", "time_constant")):
        assert abs(start[k] / true[name] - 1) > 0.05, name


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
    pm_axis.Scenario.from_dict(sc)
    progs = [p for p in short_programs() if p.purpose in ("volume_map", "valve")]
    data = identify.virtual_rig(sc, progs, seed=2)
    dl_ref = 0.1
    v_ref = float(identify._model.volume(vol["a"], vol["b0"], vol["b1"], "l", [dl_ref], [1e5])[0])
    fit = identify.fit_volume_map(data, reference_volume=(dl_ref, v_ref))
    assert identify.volume_error(identify.fit_volume.volume_map_of(fit), vol) < 0.02
    valve = identify.fit_valve(data, fit)
    assert abs(valve.value("sonic_conductance") / 3.1e-8 - 1) < 0.03
