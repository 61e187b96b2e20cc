"""Scenarios: every key of the schema with its default, and a named InvalidInput for every mistake."""

import math

import pytest

import pm_axis
from pm_axis import InvalidInput, Scenario


def test_empty_scenario_is_nominal_with_every_default():
    d = Scenario.from_dict({}).to_dict()
    assert d["name"] == "nominal"
    assert math.isclose(d["duration"], 29.4)
    assert d["plant"] == {
        "force_map": "datasheet",
        "volume_map": "nominal",
        "mass": 30.0,
        "supply_pressure": 7e5,
        "polytropic_exponent": 1.26,
        "temperature": 293.15,
        "friction": False,
        "valve": {"sonic_conductance": 2.75e-8, "critical_ratio": 0.3, "time_constant": 0.0},
        "integration_step": 1e-3,
        "hysteresis": False,
        "supply_reservoir": False,
    }
    model = dict(d["plant"])
    for plant_only in ("integration_step", "supply_reservoir"):
        model.pop(plant_only)
    assert d["controller"]["model"] == model, "the controller's model defaults to the datasheet model"
    assert d["record_interval"] == 5e-3
    noise = {"position_noise": 0.0, "velocity_noise": 0.0, "pressure_noise": 0.0, "seed": 0}
    assert {k: d["sensors"][k] for k in noise} == noise
    # every other sensor key (delays, quantisation, velocity channel) is at its schema default: off
    from pm_axis.schema import defaults

    assert d["sensors"] == defaults("sensors")
    c = d["controller"]
    assert c["horizon"] == 15 and c["sample_time"] == 5e-3 and c["inner_sample_time"] == 1e-3
    assert c["discretisation"] == "euler" and c["iterations"] == 1 and c["armijo"] is True
    assert c["pressure_limits"] == [1.2e5, 6.8e5] and c["constraint_penalty"] is False
    assert c["intermediate_points"] == [] and c["initialisation"] == "shift"
    assert c["lukes_degree"] == 3 and c["pressure_bandwidth"] == 80.0
    assert c["observer"] is True and c["observer_bandwidth"] == 60.0
    assert c["observer_estimate"] == "after_update" and c["pressure_reference"] == "ramp"
    assert d["trajectory"] == {"preset": "paper"}


def test_builtins():
    rig = Scenario.builtin("rig").to_dict()
    assert rig["plant"]["force_map"] == "martens"
    assert rig["plant"]["friction"] == {"coulomb": 15.0, "static": 20.0, "stribeck_velocity": 0.02, "viscous": 50.0}
    assert rig["plant"]["valve"]["time_constant"] == 3e-3
    assert rig["sensors"]["position_noise"] == 2e-6 and rig["sensors"]["pressure_noise"] == 500.0
    assert rig["controller"]["observer"] is True
    nob = Scenario.builtin("rig_no_observer").to_dict()
    assert nob["controller"]["observer"] is False
    assert nob["plant"] == rig["plant"] and nob["sensors"] == rig["sensors"]
    assert Scenario.builtin("nominal") == Scenario.from_dict({})
    assert pm_axis.BUILTIN_NAMES == ("nominal", "rig", "rig_no_observer", "rig_hard", "rig_hard_no_observer")


def test_round_trip_and_toml(tmp_path):
    rig = Scenario.builtin("rig")
    assert Scenario.from_dict(rig.to_dict()) == rig
    f = tmp_path / "s.toml"
    f.write_text(
        'name = "custom"\nduration = 3.0\n[plant]\nforce_map = { fbar = [2.5e-3, 0, 0, 0], f = [100, 0, 0, 0] }\n'
        "friction = { coulomb = 10.0 }\n[controller]\nhorizon = 20\nintermediate_points = [5, 10]\n"
        "[trajectory]\nx0 = 0.1\np_mean0 = 4e5\nmoves = [{ start = 0.5, duration = 1.0, x = 0.2 }]\n"
    )
    s = Scenario.from_toml(f)
    d = s.to_dict()
    assert d["name"] == "custom" and d["duration"] == 3.0
    assert d["plant"]["force_map"] == {"fbar": [2.5e-3, 0.0, 0.0, 0.0], "f": [100.0, 0.0, 0.0, 0.0]}
    assert d["plant"]["friction"]["coulomb"] == 10.0 and d["plant"]["friction"]["static"] == 20.0
    assert d["controller"]["horizon"] == 20 and d["controller"]["intermediate_points"] == [5, 10]
    assert d["trajectory"]["moves"] == [{"start": 0.5, "duration": 1.0, "x": 0.2}]
    assert Scenario.from_dict(d) == s
    # Default duration: end of the last move + 2 s.
    d.pop("duration")
    assert Scenario.from_dict(d).duration == pytest.approx(3.5)


BAD = [
    ({"plnt": {}}, "scenario.plnt"),
    ({"plant": {"mas": 30}}, "plant.mas"),
    ({"plant": {"mass": "30"}}, "plant.mass"),
    ({"plant": {"mass": -1.0}}, "plant.mass"),
    ({"plant": {"mass": True}}, "plant.mass"),
    ({"plant": {"supply_pressure": 0.9e5}}, "plant.supply_pressure"),
    ({"plant": {"force_map": "unknown"}}, "plant.force_map"),
    ({"plant": {"force_map": {"fbar": [1e-3, -1e-2, 0, 0], "f": [0, 0, 0, 0]}}}, "plant.force_map.fbar"),
    ({"plant": {"force_map": {"fbar": [1e-3, 0, 0]}}}, "plant.force_map.f"),
    ({"plant": {"friction": {"coulmb": 1.0}}}, "plant.friction.coulmb"),
    ({"plant": {"friction": {"stribeck_velocity": 0.0}}}, "plant.friction.stribeck_velocity"),
    ({"plant": {"valve": {"time_constant": -1e-3}}}, "plant.valve.time_constant"),
    ({"plant": {"valve": {"critical_ratio": 1.5}}}, "plant.valve.critical_ratio"),
    ({"plant": {"valve": {"sonic_conductance": float("nan")}}}, "plant.valve.sonic_conductance"),
    ({"plant": {"integration_step": 0.0}}, "plant.integration_step"),
    ({"sensors": {"seed": -1}}, "sensors.seed"),
    ({"sensors": {"seed": 1.5}}, "sensors.seed"),
    ({"sensors": {"pressure_noise": -5.0}}, "sensors.pressure_noise"),
    ({"controller": {"horizon": 0}}, "controller.horizon"),
    ({"controller": {"horizon": 15.0}}, "controller.horizon"),
    ({"controller": {"sample_time": -5e-3}}, "controller.sample_time"),
    ({"controller": {"sample_time": 5.5e-3}}, "controller.sample_time"),
    ({"controller": {"discretisation": "rk4"}}, "controller.discretisation"),
    ({"controller": {"armijo": 1}}, "controller.armijo"),
    ({"controller": {"pressure_limits": [6e5, 2e5]}}, "controller.pressure_limits"),
    ({"controller": {"constraint_penalty": True}}, "controller.constraint_penalty"),
    ({"controller": {"intermediate_points": [5, 15]}}, "controller.intermediate_points"),
    ({"controller": {"intermediate_points": [10, 5]}}, "controller.intermediate_points"),
    ({"controller": {"initialisation": "zero"}}, "controller.initialisation"),
    ({"controller": {"lukes_degree": 0}}, "controller.lukes_degree"),
    ({"controller": {"lukes_degree": 40}}, "controller.lukes_degree"),
    ({"controller": {"pressure_weights": {"q": 0.0, "r": 1.0}}}, "controller.pressure_weights.q"),
    ({"controller": {"pressure_bandwidth": -80.0}}, "controller.pressure_bandwidth"),
    ({"controller": {"model_mass": 30.0}}, "controller.model_mass: was replaced by controller.model.mass"),
    ({"controller": {"model": {"mass": 0.0}}}, "controller.model.mass"),
    ({"controller": {"model": {"integration_step": 1e-4}}}, "controller.model.integration_step"),
    ({"controller": {"model": {"valve": {"sonic_conductance": -1.0}}}}, "controller.model.valve.sonic_conductance"),
    (
        {"controller": {"model": {"force_map": {"fbar": [1e-3, -1e-2, 0, 0], "f": [0, 0, 0, 0]}}}},
        "controller.model.force_map.fbar",
    ),
    ({"plant": {"volume_map": {"a": [-1e-4, 0, 0, 0], "b0": 1.0, "b1": 0.0}}}, "plant.volume_map.a"),
    ({"plant": {"volume_map": {"a": [4.9e-4, 0, 0, 0], "b1": -1e-7}}}, "plant.volume_map.b1"),
    ({"plant": {"polytropic_exponent": 1.6}}, "plant.polytropic_exponent"),
    ({"record_interval": 1.5e-3}, "record_interval"),
    ({"duration": 1e5}, "duration: would record more than 5e6 samples"),
    ({"duration": 2e5, "record_interval": 0.0}, "duration: must be within (0, 100000]"),
    (
        {"duration": 1e5, "record_interval": 0.0, "controller": {"inner_sample_time": 5e-4, "sample_time": 5e-3}},
        "duration: needs more than 1e8 inner samples",
    ),
    ({"controller": {"observer_estimate": "late"}}, "controller.observer_estimate"),
    ({"controller": {"pressure_law": "coupled"}}, "controller.pressure_law"),
    ({"controller": {"pressure_law": {"mean_bandwidth": -1.0}}}, "controller.pressure_law.mean_bandwidth"),
    ({"controller": {"pressure_law": {}, "lukes_degree": 9}}, "controller.lukes_degree"),
    ({"controller": {"pressure_weights": {"q": 1.0}}}, "controller.pressure_weights.r"),
    ({"controller": {"observer_bandwidth": 2000.0}}, "controller.observer_bandwidth"),
    ({"controller": {"mu_relative": -1.0}}, "controller.mu_relative"),
    ({"trajectory": {"preset": "paper", "x0": 0.1}}, "trajectory.x0"),
    ({"trajectory": {"preset": "nope"}}, "trajectory.preset"),
    ({"trajectory": {"moves": [{"start": 1.0, "duration": 1.0}]}}, "trajectory.moves[0]"),
    ({"trajectory": {"moves": [{"start": 1.0, "duration": 1.0, "x": 0.5}]}}, "trajectory.moves[0].x"),
    (
        {
            "trajectory": {
                "moves": [{"start": 1.0, "duration": 1.0, "x": 0.1}, {"start": 1.5, "duration": 1.0, "x": 0.2}]
            }
        },
        "trajectory.moves[1]",
    ),
    ({"trajectory": {"moves": [{"start": 1.0, "duraton": 1.0, "x": 0.1}]}}, "trajectory.moves[0].duraton"),
    ({"duration": "long"}, "duration"),
]


@pytest.mark.parametrize(("data", "key"), BAD, ids=[k for _, k in BAD])
def test_every_mistake_is_named(data, key):
    with pytest.raises(InvalidInput) as e:
        Scenario.from_dict(data)
    assert str(e.value).startswith(key), str(e.value)
    assert isinstance(e.value, ValueError) and isinstance(e.value, pm_axis.PmAxisError)


def test_position_and_pressure_moves_may_overlap():
    s = Scenario.from_dict(
        {
            "trajectory": {
                "moves": [{"start": 1.0, "duration": 1.0, "x": 0.1}, {"start": 1.5, "duration": 1.0, "p_mean": 5e5}]
            }
        }
    )
    assert s.duration == pytest.approx(4.5)


def test_bad_toml_is_invalid_input(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[plant\nmass = 3")
    with pytest.raises(InvalidInput):
        Scenario.from_toml(f)
    with pytest.raises(InvalidInput):
        Scenario.from_toml(tmp_path / "missing.toml")
    with pytest.raises(InvalidInput, match="unknown built-in"):
        Scenario.builtin("rigg")


def test_replace_merges_tables_at_every_depth():
    rig = Scenario.builtin("rig")
    s = rig.replace(plant={"valve": {"sonic_conductance": 3e-8}}, controller={"horizon": 20})
    d = s.to_dict()
    assert d["plant"]["valve"] == {"sonic_conductance": 3e-8, "critical_ratio": 0.3, "time_constant": 3e-3}
    assert d["plant"]["force_map"] == "martens" and d["controller"]["horizon"] == 20
    w = rig.replace(controller={"pressure_weights": {"q": 1.0, "r": 1.0}}).to_dict()["controller"]
    assert "pressure_bandwidth" not in w and w["pressure_weights"] == {"q": 1.0, "r": 1.0}
    assert rig.to_dict()["plant"]["valve"]["sonic_conductance"] == 2.75e-8, "the original is unchanged"


def test_scenario_inputs_of_the_wrong_kind():
    from pm_axis.scenario import as_scenario

    with pytest.raises(InvalidInput, match="scenario"):
        Scenario.from_dict([])  # type: ignore[arg-type]
    with pytest.raises(InvalidInput, match="scenario"):
        as_scenario(3)  # type: ignore[arg-type]
    assert as_scenario({"name": "x"}).name == "x" and as_scenario(None).name == "nominal"
    with pytest.raises(InvalidInput, match="^duration"):
        Scenario.from_dict({"duration": 1e9})
    with pytest.raises(InvalidInput, match=r"trajectory.moves\[0\].duration"):
        pm_axis.Trajectory({"x0": 0.1, "moves": [{"start": 1.0, "duration": -1.0, "x": 0.2}]})
    assert pm_axis.Trajectory({"x0": 0.1}).p_mean0 == 4e5


def test_a_scenario_file_starts_from_a_built_in_in_three_lines(tmp_path):
    (tmp_path / "rig_m8.toml").write_text('base = "rig"\n[controller]\nhorizon = 8\n')
    sc = Scenario.from_toml(tmp_path / "rig_m8.toml")
    assert sc == Scenario.builtin("rig").replace(controller={"horizon": 8})
    assert "base" not in sc.to_dict()
    # a file on a file (relative to it), tables merged key by key, the name of the file given
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "heavier.toml").write_text('base = "../rig_m8.toml"\nname = "h"\n[plant]\nmass = 40.0\n')
    h = Scenario.from_toml(tmp_path / "sub" / "heavier.toml")
    assert h == Scenario.builtin("rig").replace(name="h", controller={"horizon": 8}, plant={"mass": 40.0})
    assert h["plant"]["force_map"] == Scenario.builtin("rig")["plant"]["force_map"]
    assert Scenario.from_dict({"base": "rig_hard", "name": "x"})["sensors"] == Scenario.builtin("rig_hard")["sensors"]


@pytest.mark.parametrize(
    ("base", "message"),
    [("rigg", "base: 'rigg' is neither a built-in scenario"), (3, "base: must be a built-in scenario name")],
)
def test_a_bad_base_is_named(base, message):
    with pytest.raises(InvalidInput) as e:
        Scenario.from_dict({"base": base})
    assert str(e.value).startswith(message), str(e.value)


def test_a_base_that_starts_from_itself_is_named(tmp_path):
    (tmp_path / "a.toml").write_text('base = "b.toml"\n')
    (tmp_path / "b.toml").write_text('base = "a.toml"\n')
    with pytest.raises(InvalidInput, match="starts from itself"):
        Scenario.from_toml(tmp_path / "a.toml")
