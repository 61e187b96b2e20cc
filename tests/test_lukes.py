"""pm_axis.lukes: the scalar Lukes law (issue 3 acceptance), its errors, and the scheduled pressure law."""

from __future__ import annotations

import numpy as np
import pytest

import pm_axis
from pm_axis.lukes import pressure_feedback, scalar_law

Q, R = 2.0, 0.5


def _series(n: int) -> tuple[np.ndarray, np.ndarray]:
    g = 1.26 * (-0.4) ** np.arange(n)
    f = np.zeros(n)
    f[1:] = -0.3 * g[:-1]
    f[2:] -= 0.1 * g[:-2]
    return f, g


def _u_exact(x: np.ndarray) -> np.ndarray:
    f = -1.26 * (0.3 * x + 0.1 * x**2) / (1 + 0.4 * x)
    g = 1.26 / (1 + 0.4 * x)
    return -(f + x * np.sqrt((f / x) ** 2 + Q * g**2 / R)) / g


@pytest.mark.parametrize(("degree", "bound"), [(1, 3e-2), (3, 2e-6), (5, 1e-9)])
def test_scalar_law_matches_the_exact_optimal_law(degree: int, bound: float) -> None:
    f, g = _series(12)
    u = scalar_law(f, g, Q, R, degree)
    assert isinstance(u, np.ndarray) and u.shape == (degree + 1,) and u[0] == 0.0
    x = np.linspace(-0.5, 0.5, 2000)  # even count: x = 0 is not a sample
    dev = np.max(np.abs(np.polynomial.polynomial.polyval(x, u) - _u_exact(x)))
    assert dev <= bound


def test_degree_one_is_the_lqr_gain() -> None:
    f, g = _series(4)
    a, b = f[1], g[0]
    p = (a * R + np.sqrt(a**2 * R**2 + Q * R * b**2)) / b**2
    assert abs(scalar_law(f, g, Q, R, 1)[1] + b * p / R) <= 1e-12
    assert abs(scalar_law(list(f), list(g), Q, R, 3)[1] + b * p / R) <= 1e-12


@pytest.mark.parametrize(
    ("f", "g", "q", "r", "degree", "name"),
    [
        ([0, -0.3], [1.0], 1.0, 0.0, 3, "r"),
        ([0, -0.3], [1.0], 1.0, -2.0, 3, "r"),
        ([0, -0.3], [1.0], -1.0, 1.0, 3, "q"),
        ([0, -0.3], [0.0, 1.0], 1.0, 1.0, 3, "g"),
        ([0, 0.0, 1.0], [1.0], 0.0, 1.0, 3, "q"),
        ([0, float("nan")], [1.0], 1.0, 1.0, 3, "f"),
        ([0, -0.3], [float("inf")], 1.0, 1.0, 3, "g"),
        ([0, -0.3], [1.0], float("nan"), 1.0, 3, "q"),
        ([0, -0.3], [1.0], 1.0, 1.0, 0, "degree"),
        ([0, -0.3], [1.0], 1.0, 1.0, -1, "degree"),
        ([0, -0.3], [1.0], 1.0, 1.0, 13, "degree"),
        ([0.5, -0.3], [1.0], 1.0, 1.0, 2, "f"),
        ([[0, -0.3]], [1.0], 1.0, 1.0, 2, "f"),
        ("abc", [1.0], 1.0, 1.0, 2, "f"),
    ],
)
def test_bad_input_raises_invalid_input(f: object, g: object, q: float, r: float, degree: int, name: str) -> None:
    with pytest.raises(pm_axis.InvalidInput, match=f"^{name}") as e:
        scalar_law(f, g, q, r, degree)  # type: ignore[arg-type]
    assert isinstance(e.value, ValueError)


def test_pressure_feedback_is_linear_at_rest_and_nearly_linear_in_motion() -> None:
    p = np.linspace(1.2e5, 6.8e5, 7)
    u, lin = pressure_feedback(p, 0.155, 0.0)
    assert u.shape == p.shape
    np.testing.assert_allclose(u, lin, rtol=1e-12)
    assert np.all(np.diff(u) < 0)  # more pressure, less inflow
    u, lin = pressure_feedback(p[:, None], np.array([0.05, 0.25])[None, :], 0.1)
    assert u.shape == (7, 2)
    share = np.abs(u - lin) / np.abs(u)
    assert 0 < share.max() < 1e-2  # the paper: the linear part dominates


def test_pressure_feedback_bandwidth_scales_the_gain_and_validates() -> None:
    u80, _ = pressure_feedback(4e5, 0.155)
    u40, _ = pressure_feedback(4e5, 0.155, pressure_bandwidth=40.0)
    assert u40 == pytest.approx(u80 / 2, rel=1e-12)
    with pytest.raises(pm_axis.InvalidInput, match="controller.pressure_bandwidth"):
        pressure_feedback(4e5, 0.155, pressure_bandwidth=-1.0)
    with pytest.raises(pm_axis.InvalidInput, match="controller.pressure_weights.r"):
        pressure_feedback(4e5, 0.155, pressure_weights=(1.0, 0.0))
    with pytest.raises(pm_axis.InvalidInput, match="controller.lukes_degree"):
        pressure_feedback(4e5, 0.155, lukes_degree=0)
    with pytest.raises(pm_axis.InvalidInput, match="side"):
        pressure_feedback(4e5, 0.155, side="middle")
    with pytest.raises(pm_axis.InvalidInput, match="x_S"):
        pressure_feedback(4e5, float("nan"))


def test_figure_data_and_plot(tmp_path: object) -> None:
    from pm_axis.figures_lukes import feedback_law_grid, nonlinear_share, plot_feedback_law

    grid = feedback_law_grid(0.1, n_p=9, n_x=7)
    assert grid.u_fb.shape == (7, 9)
    assert np.all(grid.u_fb < 0)
    assert 0 < grid.nonlinear_share.max() < 1e-2
    assert nonlinear_share(np.array([0.0])) < 1e-12
    pytest.importorskip("matplotlib")
    import pathlib

    out = pathlib.Path(str(tmp_path)) / "fig2.png"
    plot_feedback_law(grid, out)
    assert out.stat().st_size > 1000
