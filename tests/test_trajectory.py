"""Trajectories: the rest-to-rest moves, their derivatives, the preset, validation."""

import numpy as np
import pytest

import pm_axis
from pm_axis import InvalidInput, Scenario, Trajectory


def test_paper_preset_shape():
    tr = Trajectory.preset("paper")
    assert tr.end == pytest.approx(27.4)
    r = tr.sample([0.0, 2.0, 4.5, 7.0, 11.0, 12.3, 17.6, 29.4])
    np.testing.assert_allclose(r.x, [0.155, 0.02, 0.29, 0.02, 0.155, 0.135, 0.155, 0.155])
    np.testing.assert_allclose(r.p_mean, [4e5, 4e5, 4e5, 4e5, 5e5, 5e5, 4e5, 4e5])
    np.testing.assert_array_equal(r.v[[0, -1]], 0.0)


def test_move_is_rest_to_rest_with_continuous_derivatives():
    tr = Trajectory({"x0": 0.1, "p_mean0": 4e5, "moves": [{"start": 1.0, "duration": 2.0, "x": 0.2}]})
    dt = 1e-4
    r = tr.on_grid(dt, 4.0)
    # Midpoint: half the way at the peak velocity 35/16 * h / T.
    mid = int(round(2.0 / dt))
    assert r.x[mid] == pytest.approx(0.15)
    assert r.v[mid] == pytest.approx(35 / 16 * 0.1 / 2.0)
    # Derivatives agree with finite differences of the values (one implementation of the polynomial).
    np.testing.assert_allclose(np.gradient(r.x, dt), r.v, atol=1e-6)
    np.testing.assert_allclose(np.gradient(r.v, dt), r.a, atol=1e-5)
    np.testing.assert_allclose(np.gradient(r.a, dt), r.jerk, atol=1e-3)
    # Velocity, acceleration and jerk are continuous: no jump at the start or the end of the move.
    for arr in (r.v, r.a, r.jerk):
        assert np.max(np.abs(np.diff(arr))) < 50 * dt * np.max(np.abs(arr)) + 1e-12


def test_position_and_pressure_moves_overlap():
    tr = Trajectory(
        {
            "x0": 0.155,
            "p_mean0": 4e5,
            "moves": [{"start": 1.0, "duration": 1.0, "x": 0.1}, {"start": 1.5, "duration": 1.0, "p_mean": 5e5}],
        }
    )
    r = tr.sample([1.5, 1.75, 3.0])
    assert r.x[0] < 0.155 and r.p_mean[0] == 4e5 and 4e5 < r.p_mean[1] < 5e5
    assert r.x[2] == pytest.approx(0.1) and r.p_mean[2] == pytest.approx(5e5)


def test_flat_feedforward_keeps_the_mean_pressure_and_balances_the_force():
    tr = Trajectory.preset("paper")
    r = tr.on_grid(1e-2, 29.4)
    p = tr.desired_pressures(r)
    np.testing.assert_allclose(p.mean(axis=1), r.p_mean, rtol=1e-12)
    # At rest at 0.02 m and 4 bar the left muscle needs 2.177 bar.
    i = int(round(2.5 / 1e-2))
    assert r.x[i] == pytest.approx(0.02) and p[i, 0] == pytest.approx(2.177e5, rel=1e-3)
    assert pm_axis.desired_pressures(np.array([0.02]), np.array([0.0]), np.array([4e5])).shape == (1, 2)


@pytest.mark.parametrize(
    ("spec", "key"),
    [
        ({"x0": 0.155, "p_mean0": 4e5, "moves": [{"start": 0.5, "duration": 0.1, "x": 0.25}]}, "trajectory.moves[0]"),
        ({"x0": 0.155, "p_mean0": 6.5e5, "moves": [{"start": 0.5, "duration": 1.0, "x": 0.03}]}, "trajectory.moves[0]"),
        (
            {
                "x0": 0.155,
                "p_mean0": 4e5,
                "moves": [{"start": 0.5, "duration": 1.0, "x": 0.2}, {"start": 3.0, "duration": 0.05, "x": 0.1}],
            },
            "trajectory.moves[1]",
        ),
        ({"x0": 0.01, "p_mean0": 4e5, "moves": []}, "trajectory.x0"),
        (
            {"x0": 0.155, "p_mean0": 4e5, "moves": [{"start": 0.5, "duration": 1.0, "p_mean": 6.9e5}]},
            "trajectory.moves[0]",
        ),
    ],
)
def test_infeasible_trajectories_name_the_move(spec, key):
    with pytest.raises(InvalidInput) as e:
        Scenario.from_dict({"trajectory": spec})
    assert str(e.value).startswith(key), str(e.value)


def test_pressure_limits_of_the_scenario_apply():
    spec = {"x0": 0.155, "p_mean0": 4e5, "moves": [{"start": 0.5, "duration": 1.0, "x": 0.05}]}
    Scenario.from_dict({"trajectory": spec})
    with pytest.raises(InvalidInput, match="pressure limits"):
        Scenario.from_dict({"trajectory": spec, "controller": {"pressure_limits": [3e5, 5e5]}})
