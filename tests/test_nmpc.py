"""Python access to the NMPC (`pm_axis.Nmpc`) and the vectorised flat inverse model (47)."""

import numpy as np
import pytest

from pm_axis import InvalidInput, Nmpc, desired_pressures


def rest_horizon(x: float = 0.155, p_mean: float = 4e5, m: int = 15) -> np.ndarray:
    return np.tile(desired_pressures(x, 0.0, p_mean)[0], m)


def test_defaults_and_config():
    c = Nmpc()
    assert c.horizon == 15 and c.rows == 2 and c.error_points == 1
    cfg = c.config()
    assert cfg["sample_time"] == 5e-3 and cfg["discretisation"] == "euler" and cfg["iterations"] == 1
    assert cfg["pressure_limits"] == (1.2e5, 6.8e5) and cfg["constraint_penalty"] is None
    c = Nmpc(horizon=20, intermediate_points=[5, 10], constraint_penalty=1e-12, mean_pressure_weight=1e-7)
    assert c.rows == 2 * 3 + 2 + 1 and c.error_points == 3


def test_predict_and_jacobian_shapes_and_values():
    c = Nmpc()
    u = rest_horizon()
    x = c.predict([0.155, 0.0], u)
    assert x.shape == (2,) and abs(x[0] - 0.155) < 1e-12 and abs(x[1]) < 1e-10
    j = c.jacobian([0.155, 0.0], u)
    assert j.shape == (2, 30)
    # Central differences of predict (1 Pa).
    fd = np.empty_like(j)
    for k in range(30):
        du = np.zeros(30)
        du[k] = 1.0
        fd[:, k] = (c.predict([0.155, 0.0], u + du) - c.predict([0.155, 0.0], u - du)) / 2.0
    assert np.linalg.norm(j - fd) <= 1e-6 * np.linalg.norm(j)
    # A push from the left muscle accelerates to +x.
    assert j[1, 0] > 0 and j[1, 1] < 0
    # f_hat acts against the motion.
    assert c.predict([0.155, 0.0], u, f_hat=30.0)[1] < 0


def test_step_applies_shifts_and_reports():
    c = Nmpc()
    u0 = rest_horizon()
    c.reset(u0)
    ua = desired_pressures(0.16, 0.0, 4e5)[0]
    u_apply, info = c.step([0.155, 0.0], [0.16, 0.0], ua)
    assert isinstance(u_apply, tuple) and len(u_apply) == 2
    assert info.iterations == 1 and info.step_width == 1.0 and info.mu > 0
    assert info.error_norm_after < 1e-3 * info.error_norm_before
    v = info.u_improved
    assert v.shape == (30,)
    assert u_apply == info.u_apply == (v[0], v[1])
    assert info.u_next == (v[2], v[3])
    np.testing.assert_array_equal(c.u, np.concatenate([v[2:], ua]))
    # The improved vector reaches the target on the model.
    x = c.predict([0.155, 0.0], v)
    assert abs(x[0] - 0.16) < 1e-6 and abs(x[1]) < 1e-5
    # The pressure's mean follows (47): the minimum-norm step moves p_l and p_r in opposite directions.
    assert abs(np.mean(v.reshape(-1, 2).sum(axis=1) / 2) - 4e5) < 2e3
    # The dict form carries the keys of AxisController.diagnostics()["nmpc"] and the improved vector.
    d = info.as_dict()
    for k in ("error_norm_before", "error_norm_after", "step_width", "step_norm", "mu", "iterations", "u_next"):
        assert k in d
    assert d["iterations"] == 1 and d["error_norm_after"] == info.error_norm_after
    np.testing.assert_array_equal(d["u_improved"], v)
    assert "NmpcStepInfo(" in repr(info)


def test_step_arguments_as_tuples_lists_and_arrays_agree():
    """The fast paths (float tuples, lists, float64 arrays) and the general conversion give one result."""
    ua = desired_pressures(0.16, 0.0, 4e5)[0]
    results = []
    for x0, target, u_append in [
        ((0.155, 0.0), (0.16, 0.0), (float(ua[0]), float(ua[1]))),
        ([0.155, 0.0], [0.16, 0.0], list(ua)),
        (np.array([0.155, 0.0]), np.array([0.16, 0.0]), ua),
        (np.array([0.155, 0.0], dtype=np.float32).astype(np.float64), [[0.16, 0.0]], ua.astype(np.float32)),
        ((0.155, 0), (0.16, 0), tuple(ua)),
        (np.array([[0.155], [0.0]])[:, 0], np.array([[0.16, 0.0]]), ua),
    ]:
        c = Nmpc()
        c.reset(rest_horizon())
        results.append(c.step(x0, target, u_append))
    # Bit-identical, except the float32 u_append (row 3), which rounds the input: close.
    for k in (1, 2, 4, 5):
        assert results[k][0] == results[0][0]
        np.testing.assert_array_equal(results[k][1].u_improved, results[0][1].u_improved)
    np.testing.assert_allclose(results[3][0], results[0][0], rtol=1e-6)
    c = Nmpc()
    c.reset(rest_horizon())
    with pytest.raises(InvalidInput, match="x0"):
        c.step((0.155, 0.0, 1.0), (0.16, 0.0), (4e5, 4e5))
    with pytest.raises(InvalidInput, match="u_append"):
        c.step((0.155, 0.0), (0.16, 0.0), (4e5,))
    with pytest.raises(InvalidInput, match="x0"):
        c.step((float("nan"), 0.0), (0.16, 0.0), (4e5, 4e5))
    # u_init as a float64 vector (read in place), a list, and a strided view agree.
    c = Nmpc()
    u_init = rest_horizon()
    a = c.step((0.155, 0.0), (0.156, 0.0), (4e5, 4e5), u_init=u_init)
    b = c.step((0.155, 0.0), (0.156, 0.0), (4e5, 4e5), u_init=list(u_init))
    wide = np.zeros(60)
    wide[::2] = u_init
    d = c.step((0.155, 0.0), (0.156, 0.0), (4e5, 4e5), u_init=wide[::2])
    assert a[0] == b[0] == d[0]


def test_iterations_converge():
    c = Nmpc(iterations=4)
    c.reset(rest_horizon())
    ua = desired_pressures(0.16, 0.0, 4e5)[0]
    _, info = c.step([0.155, 0.0], [0.16, 0.0], ua)
    assert info.iterations == 4 and info.error_norm_after < 1e-10


def test_intermediate_points_need_one_target_each():
    c = Nmpc(intermediate_points=[5, 10])
    c.reset(rest_horizon())
    t = np.array([[0.155, 0.0], [0.156, 0.0], [0.158, 0.0]])
    u_apply, info = c.step([0.155, 0.0], t, [4e5, 4e5])
    assert np.all(np.isfinite(u_apply))
    with pytest.raises(InvalidInput, match="x_target"):
        c.step([0.155, 0.0], [0.158, 0.0], [4e5, 4e5])
    assert c.jacobian([0.155, 0.0], rest_horizon()).shape == (6, 30)


def test_inverse_model_initialisation():
    c = Nmpc(initialisation="inverse_model")
    u_init = rest_horizon()
    with pytest.raises(InvalidInput, match="u_init"):
        c.step([0.155, 0.0], [0.156, 0.0], [4e5, 4e5])
    u_apply, info = c.step([0.155, 0.0], [0.156, 0.0], [4e5, 4e5], u_init=u_init)
    assert info.error_norm_after < 1e-2 * info.error_norm_before


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"horizon": 0}, "controller.horizon"),
        ({"horizon": -3}, "controller.horizon"),
        ({"sample_time": 0.0}, "controller.sample_time"),
        ({"sample_time": float("nan")}, "controller.sample_time"),
        ({"iterations": 0}, "controller.iterations"),
        ({"mu_relative": -1.0}, "controller.mu_relative"),
        ({"pressure_limits": (6.8e5, 1.2e5)}, "controller.pressure_limits"),
        ({"constraint_penalty": -1.0}, "controller.constraint_penalty"),
        ({"constraint_penalty": True}, "controller.constraint_penalty"),
        ({"intermediate_points": [0]}, "controller.intermediate_points"),
        ({"intermediate_points": [15]}, "controller.intermediate_points"),
        ({"intermediate_points": [5, 5]}, "controller.intermediate_points"),
        ({"intermediate_points": [-1]}, "controller.intermediate_points"),
        ({"mean_pressure_weight": -1.0}, "controller.mean_pressure_weight"),
        ({"model_mass": 0.0}, "controller.model_mass"),
        ({"discretisation": "rk4"}, "controller.discretisation"),
        ({"initialisation": "zero"}, "controller.initialisation"),
    ],
)
def test_invalid_settings_name_their_key(kwargs, key):
    with pytest.raises(InvalidInput, match=key.replace(".", r"\.")):
        Nmpc(**kwargs)


def test_non_finite_input_leaves_the_horizon_unchanged():
    c = Nmpc()
    c.reset(rest_horizon())
    c.step([0.155, 0.0], [0.156, 0.0], [4e5, 4e5])
    before = c.u.copy()
    bad = rest_horizon()
    bad[3] = np.nan
    for call, name in [
        (lambda: c.step([np.nan, 0.0], [0.156, 0.0], [4e5, 4e5]), "x0"),
        (lambda: c.step([0.155, 0.0], [np.inf, 0.0], [4e5, 4e5]), "x_target"),
        (lambda: c.step([0.155, 0.0], [0.156, 0.0], [4e5, np.nan]), "u_append"),
        (lambda: c.step([0.155, 0.0], [0.156, 0.0], [4e5, 4e5], f_hat=np.nan), "f_hat"),
        (lambda: c.step([0.155, 0.0], [0.156, 0.0], [4e5, 4e5], u_init=bad), "u_init"),
        (lambda: c.step([0.155, 0.0], [0.156, 0.0], [4e5, 4e5], u_init=bad[:10]), "u_init"),
        (lambda: c.reset(bad), "u"),
        (lambda: c.predict([0.155, 0.0], bad), "u"),
        (lambda: c.jacobian([0.155, 0.0], rest_horizon(), f_hat=np.inf), "f_hat"),
    ]:
        with pytest.raises(InvalidInput, match=name):
            call()
        np.testing.assert_array_equal(c.u, before)
    assert issubclass(InvalidInput, ValueError)


def test_desired_pressures_vectorised():
    # Holding x = 0.02 m at mean 4 bar needs p_l = 2.177 bar.
    p = desired_pressures(0.02, 0.0, 4e5)
    assert p.shape == (1, 2) and abs(p[0, 0] - 2.177e5) < 100
    x = np.linspace(0.02, 0.29, 50)
    a = np.sin(x * 40)
    pm = np.full(50, 4.5e5)
    p = desired_pressures(x, a, pm, f_hat=np.full(50, 12.0))
    assert p.shape == (50, 2)
    np.testing.assert_allclose(p.sum(axis=1), 2 * pm, rtol=1e-15)
    q = desired_pressures(x, a, 4.5e5, f_hat=12.0)
    np.testing.assert_array_equal(p, q)
    for k in (0, 17, 49):
        np.testing.assert_array_equal(p[k], desired_pressures(x[k], a[k], 4.5e5, 12.0)[0])
    # A disturbance force F_U > 0 (against +x) needs more left pressure.
    assert np.all(desired_pressures(x, a, pm, f_hat=50.0)[:, 0] > p[:, 0])
    # Mass: more acceleration force with a heavier model.
    heavy = desired_pressures(x, np.ones(50), pm, model_mass=60.0)
    light = desired_pressures(x, np.ones(50), pm)
    assert np.all(heavy[:, 0] > light[:, 0])
    with pytest.raises(InvalidInput, match=r"^a: "):
        desired_pressures(x, np.ones(3), pm)
    with pytest.raises(InvalidInput, match=r"^p_mean: "):
        desired_pressures(x, a, np.full(50, np.nan))


def test_pressure_limits_as_a_list_and_within_the_port_pressures():
    assert Nmpc(pressure_limits=[1.5e5, 6.5e5]).config()["pressure_limits"] == (1.5e5, 6.5e5)
    with pytest.raises(InvalidInput, match="^controller.pressure_limits"):
        Nmpc(pressure_limits=[5e4, 6.5e5])
    with pytest.raises(InvalidInput, match="^controller.pressure_limits"):
        Nmpc(pressure_limits=[1.5e5, 9e5])
    with pytest.raises(InvalidInput, match="^controller.pressure_limits"):
        Nmpc(pressure_limits=[1.5e5])


def test_nmpc_takes_the_controller_model_like_a_scenario():
    x0, u = [0.155, 0.0], np.tile([4.2e5, 4e5], 15)
    datasheet = Nmpc().predict(x0, u)
    martens = Nmpc(model={"force_map": "martens"}).predict(x0, u)
    assert not np.allclose(datasheet, martens)
    # Twice the mass: half the velocity gained from rest (Euler, M = 2: both stages at x0).
    u2 = np.tile([4.2e5, 4e5], 2)
    light = Nmpc(horizon=2).predict(x0, u2)
    heavy = Nmpc(horizon=2, model={"mass": 60.0}).predict(x0, u2)
    assert heavy[1] == pytest.approx(light[1] / 2, rel=1e-12)
    assert np.allclose(Nmpc(model={}).predict(x0, u), datasheet, rtol=0, atol=0)
    with pytest.raises(InvalidInput, match=r"^controller\.model\.mass"):
        Nmpc(model={"mass": -1.0})
    with pytest.raises(InvalidInput, match=r"^controller\.model\.integration_step"):
        Nmpc(model={"integration_step": 1e-4})
