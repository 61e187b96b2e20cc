"""Python access to the plant: state, stepping, vectorised simulation, prescribed motion, errors."""

import numpy as np
import pytest

import pm_axis
from pm_axis import InvalidInput, Plant, Scenario


def test_state_set_and_step():
    p = Plant(Scenario.builtin("rig"))
    s0 = p.state
    assert s0.shape == (6,) and s0.dtype == np.float64
    p.set_state([0.1, 0.0, 3e5, 5e5, 0.0, 0.0])
    p.step(0.3, -0.3, 0.01)
    s = p.state
    assert s[2] > 3e5 and s[3] < 5e5, "left fills, right vents"
    assert 0 < s[4] < 0.3 and -0.3 < s[5] < 0, "the spools lag behind their commands (tau = 3 ms)"
    assert p.time == pytest.approx(0.01)


def test_simulate_matches_repeated_steps():
    a, b = Plant("rig"), Plant("rig")
    cmds = np.column_stack([np.linspace(-1, 1, 200), np.linspace(1, -1, 200)])
    states = a.simulate(cmds, 1e-3)
    assert states.shape == (201, 6)
    for k, (sl, sr) in enumerate(cmds):
        b.step(sl, sr, 1e-3)
        if k % 50 == 0:
            np.testing.assert_array_equal(states[k + 1], b.state)
    np.testing.assert_array_equal(a.state, b.state)
    np.testing.assert_array_equal(states[-1], a.state)


def test_hold_and_prescribe():
    p = Plant("nominal")
    p.hold(0.2)
    p.step(1.0, -1.0, 0.05)
    assert p.state[0] == 0.2 and p.state[1] == 0.0 and p.motion == "held"
    t = np.linspace(0, 1, 1001)
    x = 0.155 + 0.05 * np.sin(2 * np.pi * t)
    p.set_time(0.0)
    p.prescribe(t, x, 0.05 * 2 * np.pi * np.cos(2 * np.pi * t))
    p.set_state([0.155, 0.0, 4e5, 4e5, 0.0, 0.0])
    p.step(0.0, 0.0, 0.25)
    assert p.state[0] == pytest.approx(0.205, abs=1e-9)
    assert p.state[2] < 4e5 < p.state[3], "the left muscle contracts (its volume grows), the right one stretches"
    p.release()
    assert p.motion == "free"


def test_errors_leave_the_plant_unchanged():
    p = Plant("rig")
    p.step(0.2, 0.1, 0.01)
    before = p.state.copy()
    with pytest.raises(InvalidInput, match="^s_l"):
        p.step(float("nan"), 0.0, 1e-3)
    with pytest.raises(InvalidInput, match="^s_r"):
        p.step(0.0, 2.0, 1e-3)
    with pytest.raises(InvalidInput, match="^dt"):
        p.step(0.0, 0.0, 0.0)
    with pytest.raises(InvalidInput, match="^v_S"):
        p.set_state([0.1, np.inf, 3e5, 3e5, 0, 0])
    with pytest.raises(InvalidInput, match="state"):
        p.set_state([0.1, 0.0])
    bad = np.zeros((10, 2))
    bad[7, 1] = np.nan
    with pytest.raises(InvalidInput, match="commands"):
        p.simulate(bad, 1e-3)
    with pytest.raises(InvalidInput, match="shape"):
        p.simulate(np.zeros((10, 3)), 1e-3)
    np.testing.assert_array_equal(p.state, before)
    assert not isinstance(InvalidInput("x"), pm_axis.SolverError)


def test_end_stop_hit_is_reported():
    p = Plant("nominal")
    p.simulate(np.tile([-1.0, 1.0], (1500, 1)), 1e-3)
    assert p.end_stop_hit
    assert -2e-3 < p.state[0] < 0.0
