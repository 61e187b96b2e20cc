"""The closed loop: the paper's experiment reproduced (issue 5 acceptance), determinism, the embedded
controller from Python, and its errors."""

import json

import numpy as np
import pytest

import pm_axis
from pm_axis import AxisController, InvalidInput, Plant, Scenario, simulate
from pm_axis.analysis import RIG_BOUNDS, meets_rig_bounds
from pm_axis.cli import main


@pytest.fixture(scope="module")
def reproduced():
    return {n: simulate(n) for n in pm_axis.BUILTIN_NAMES}


def test_rig_meets_the_bounds(reproduced):
    m = reproduced["rig"].metrics
    assert m["max_abs_ex_mm"] <= 1.5
    assert m["max_abs_ep_bar"] <= 0.05
    assert m["ss_abs_ex_mm"] <= 0.1
    assert m["ss_abs_ep_bar"] <= 0.02
    assert not m["end_stop_hit"]
    assert meets_rig_bounds(m)


def test_observer_halves_the_position_error_and_nominal_is_tight(reproduced):
    assert reproduced["rig_no_observer"].metrics["max_abs_ex_mm"] >= 2 * reproduced["rig"].metrics["max_abs_ex_mm"]
    assert reproduced["nominal"].metrics["max_abs_ex_mm"] <= 1.0


def test_result_arrays(reproduced):
    r = reproduced["rig"]
    n = len(r.t)
    assert n == round(29.4 / 5e-3)
    for k in ("x", "v", "p_l", "p_r", "x_ref", "p_mean_ref", "f_hat", "valve_l", "valve_r"):
        a = getattr(r, k)
        assert a.shape == (n,) and np.all(np.isfinite(a)), k
    np.testing.assert_allclose(np.diff(r.t), 5e-3, rtol=1e-9)
    assert np.all(np.abs(r.valve_l) <= 1) and np.all(np.abs(r.valve_r) <= 1)
    # The observer sees friction and the martens-vs-datasheet force error: tens of newtons.
    assert 5.0 < np.max(np.abs(r.f_hat)) < 500.0
    assert np.all(reproduced["rig_no_observer"].f_hat == 0.0)
    # The metrics follow from the arrays.
    np.testing.assert_allclose(r.ex_mm, (r.x - r.x_ref) * 1e3, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(r.ep_bar, (0.5 * (r.p_l + r.p_r) - r.p_mean_ref) * 1e-5, rtol=1e-12, atol=1e-12)
    late = r.t >= 0.5
    assert r.metrics["max_abs_ex_mm"] == pytest.approx(np.max(np.abs(r.ex_mm[late])))
    assert r.metrics["rms_ex_mm"] == pytest.approx(np.sqrt(np.mean(r.ex_mm[late] ** 2)))
    assert r.metrics["max_abs_ep_bar"] == pytest.approx(np.max(np.abs(r.ep_bar[late])))
    ss = r.t >= r.t[-1] + 5e-3 - 1.0 - 1e-9
    assert r.metrics["ss_abs_ex_mm"] == pytest.approx(np.mean(np.abs(r.ex_mm[ss])))
    assert r.metrics["ss_abs_ep_bar"] == pytest.approx(np.mean(np.abs(r.ep_bar[ss])))


def test_same_scenario_and_seed_give_identical_results(reproduced):
    again = simulate("rig")
    first = reproduced["rig"]
    assert again.metrics == first.metrics
    for k in ("x", "p_l", "p_r", "f_hat", "valve_l"):
        np.testing.assert_array_equal(getattr(again, k), getattr(first, k))
    other = simulate(Scenario.builtin("rig").replace(sensors={"seed": 1}))
    assert not np.array_equal(other.x, first.x)


def test_horizon_finding_m15_meets_the_bounds_and_m8_does_not():
    rig = Scenario.builtin("rig")
    m8 = simulate(rig.replace(controller={"horizon": 8})).metrics
    assert not meets_rig_bounds(m8)
    assert m8["max_abs_ex_mm"] > 10 * RIG_BOUNDS["max_abs_ex_mm"], "M = 8 goes unstable"


@pytest.mark.parametrize("name", ["rig", "rig_no_observer"])
def test_default_integration_step_is_accurate(reproduced, name):
    # every metric within 1e-4 relative of a run at a 10x finer integration step
    rig = Scenario.builtin(name)
    step = rig.to_dict()["plant"]["integration_step"]
    fine = simulate(rig.replace(plant={"integration_step": step / 10})).metrics
    for k, v in reproduced[name].metrics.items():
        assert fine[k] == pytest.approx(v, rel=1e-4), k


def test_axis_controller_from_python_matches_simulate():
    sc = Scenario.from_dict({"duration": 1.5})
    ctrl = AxisController(sc)
    plant = Plant(sc)
    plant.set_state(ctrl.start_state())
    ctrl.reset(plant.state[:4])
    dt = ctrl.inner_sample_time
    xs = []
    for k in range(1500):
        if k % 5 == 0:
            xs.append(plant.state[0])
        s_l, s_r = ctrl.step(k * dt, plant.state[:4])
        plant.step(s_l, s_r, dt)
    ref = simulate(sc)
    np.testing.assert_array_equal(np.array(xs), ref.x)
    d = ctrl.diagnostics()
    assert d["index"] == 1499 and not d["nmpc_ran"] and d["nmpc"]["error_norm_after"] >= 0.0


def test_axis_controller_rejects_bad_measurements_and_times_without_changing_state():
    sc = Scenario.builtin("rig")
    a, b = AxisController(sc), AxisController(sc)
    meas = (0.155, 0.0, 4e5, 4e5)
    with pytest.raises(InvalidInput, match="reset"):
        a.step(0.0, meas)
    for c in (a, b):
        c.reset(meas)
        c.step(0.0, meas)
    for bad, field in [
        ((np.nan, 0, 4e5, 4e5), "x_S"),
        ((0.155, np.inf, 4e5, 4e5), "v_S"),
        ((0.155, 0, -1.0, 4e5), "p_l"),
        ((0.155, 0, 4e5, np.nan), "p_r"),
        ((5.0, 0, 4e5, 4e5), "x_S"),
    ]:
        with pytest.raises(InvalidInput, match=f"measurement.{field}"):
            a.step(1e-3, bad)
    with pytest.raises(InvalidInput, match="^t"):
        a.step(2e-3, meas)  # skips a sample
    with pytest.raises(InvalidInput, match="^t"):
        a.step(0.0, meas)  # repeats one
    assert a.next_time == pytest.approx(1e-3)
    for k in range(1, 12):
        assert a.step(k * 1e-3, meas) == b.step(k * 1e-3, meas)


def test_cli_reproduce_json_and_figures(tmp_path, capsys):
    assert main(["reproduce", "--json", "--quiet", "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["scenarios"]) == {"nominal", "rig", "rig_no_observer", "rig_hard", "rig_hard_no_observer"}
    assert out["scenarios"]["rig"]["max_abs_ex_mm"] <= 1.5
    for f in (
        "fig4_nominal.png",
        "fig4_rig.png",
        "fig4_rig_no_observer.png",
        "fig5_observer.png",
        "fig2_lukes_law.png",
    ):
        assert (tmp_path / f).stat().st_size > 10_000, f


def test_cli_simulate_table_and_toml(tmp_path, capsys):
    f = tmp_path / "short.toml"
    f.write_text(
        'name = "short"\nduration = 3.0\n[controller]\nhorizon = 20\n'
        "[trajectory]\nx0 = 0.155\np_mean0 = 4e5\nmoves = [{ start = 0.5, duration = 1.0, x = 0.1 }]\n"
    )
    assert main(["simulate", str(f), "--quiet", "--plot", str(tmp_path / "p.png")]) == 0
    text = capsys.readouterr().out
    assert "max |e_x| [mm]" in text and "short" in text
    assert (tmp_path / "p.png").exists()
    assert main(["simulate", "nominal", "--json", "--quiet"]) == 0
    assert json.loads(capsys.readouterr().out)["metrics"]["max_abs_ex_mm"] <= 1.0
    assert main(["simulate", str(tmp_path / "missing.toml"), "--quiet"]) == 2


def test_findings_table_json_and_figures(tmp_path, capsys):
    assert main(["findings", "--json", "--quiet", "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)["findings"]
    by_title = {f["title"]: {r["case"]: r for r in f["runs"]} for f in out}
    hz = by_title["Prediction horizon (t_s = 5 ms)"]
    assert hz["M = 15"]["meets_rig_bounds"] and not hz["M = 8"]["meets_rig_bounds"]
    assert hz["M = 8"]["diverged"]
    obs = by_title["Disturbance observer"]
    assert obs["off"]["max_abs_ex_mm"] >= 2 * obs["on"]["max_abs_ex_mm"]
    beyond = list(by_title["Beyond the paper's tuning"].values())
    assert beyond[-1]["max_abs_ex_mm"] < beyond[0]["max_abs_ex_mm"] and beyond[-1]["meets_rig_bounds"]
    assert len(list(tmp_path.glob("finding_*.png"))) == len(out)


def test_measurement_of_the_wrong_shape_is_invalid_input():
    c = AxisController("nominal")
    with pytest.raises(InvalidInput, match="^measurement"):
        c.reset((0.155, 0.0, 4e5))
    c.reset(np.array([0.155, 0.0, 4e5, 4e5]))
    with pytest.raises(InvalidInput, match="^measurement"):
        c.step(0.0, "abcd")
    assert len(c.step(0.0, [0.155, 0.0, 4e5, 4e5])) == 2


def test_horizon_of_one_is_refused_and_horizon_two_runs():
    # M = 1 cannot control the position (its Euler-predicted position does not depend on the inputs; with
    # heun it runs into an end stop): refused at validation, naming the key, for either discretisation.
    for disc in ("euler", "heun"):
        with pytest.raises(InvalidInput, match=r"^controller\.horizon: must be within \[2, 200\]"):
            Scenario.from_dict({"controller": {"horizon": 1, "discretisation": disc}})
    # Beyond the prediction time the Euler rollout survives (T_P = M t_s <= 1 s), refused naming the key.
    with pytest.raises(InvalidInput, match=r"^controller\.horizon: times controller\.sample_time"):
        Scenario.from_dict({"controller": {"horizon": 150, "sample_time": 1e-2}})
    with pytest.raises(InvalidInput, match=r"^controller\.horizon"):
        Scenario.from_dict({"controller": {"horizon": 10000}})


def test_controller_supply_is_its_model_s():
    # The controller's valve model is controller.model's: a lower plant supply changes the plant only.
    low = simulate(Scenario.from_dict({"duration": 3.0, "plant": {"supply_pressure": 6e5}}))
    assert np.all(np.isfinite(low.x)) and low.metrics["max_abs_ex_mm"] < 5.0
    both = simulate(
        Scenario.from_dict(
            {"duration": 3.0, "plant": {"supply_pressure": 6e5}, "controller": {"model": {"supply_pressure": 6e5}}}
        )
    )
    assert both.metrics["max_abs_ex_mm"] < low.metrics["max_abs_ex_mm"]
