"""pm_axis.lukes.solve: the multivariable Lukes / Al'brekht solver (paper eqs. (6)-(12)) against scipy's Riccati
solver, an inverse-optimal problem with a known non-quadratic value function, the HJB residual's convergence,
the scalar law, and the input errors."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

import pm_axis
from pm_axis.lukes import PolynomialLaw, scalar_law, solve

Poly = dict[tuple[int, ...], float]


def _linear(a: np.ndarray) -> list[Poly]:
    n = a.shape[0]
    unit = [tuple(int(i == j) for i in range(n)) for j in range(n)]
    return [{unit[j]: float(a[k, j]) for j in range(n) if a[k, j] != 0.0} for k in range(n)]


def _constant(b: np.ndarray) -> list[list[Poly]]:
    n = b.shape[0]
    return [[{(0,) * n: float(b[i, j])} for j in range(b.shape[1])] for i in range(n)]


def test_degree_one_matches_scipy_on_random_stabilisable_systems() -> None:
    rng = np.random.default_rng(20240613)
    q, r = np.eye(4), np.diag([1.0, 2.0])
    worst = 0.0
    for _ in range(20):
        a = rng.normal(size=(4, 4))
        b = rng.normal(size=(4, 2))
        # Generic (A, B) is controllable; make sure (PBH rank on the unstable eigenvalues).
        for lam in np.linalg.eigvals(a):
            if lam.real >= 0:
                assert np.linalg.matrix_rank(np.hstack([a - lam * np.eye(4), b])) == 4
        p = solve_continuous_are(a, b, q, r)
        k_ref = np.linalg.solve(r, b.T @ p)
        law = solve(_linear(a), _constant(b), q, r, 1)
        assert law.gain.shape == (2, 4)
        err = np.max(np.abs(law.gain - k_ref)) / np.max(np.abs(k_ref))
        worst = max(worst, err)
        np.testing.assert_allclose(law.riccati, p, rtol=0, atol=1e-9 * np.max(np.abs(p)))
        # The degree-1 feedback is u = -K x.
        x = rng.normal(size=(5, 4))
        np.testing.assert_allclose(law(x), -x @ k_ref.T, rtol=0, atol=1e-9 * np.max(np.abs(k_ref)) * 5)
    assert worst <= 1e-10


# --- A small polynomial algebra on dicts, independent of the solver, for the inverse-optimal problem. ---


def _mul(a: Poly, b: Poly) -> Poly:
    out: defaultdict[tuple[int, ...], float] = defaultdict(float)
    for ea, ca in a.items():
        for eb, cb in b.items():
            out[tuple(x + y for x, y in zip(ea, eb, strict=True))] += ca * cb
    return dict(out)


def _add(*ps: tuple[float, Poly]) -> Poly:
    out: defaultdict[tuple[int, ...], float] = defaultdict(float)
    for s, p in ps:
        for e, c in p.items():
            out[e] += s * c
    return {e: c for e, c in out.items() if c != 0.0}


def _diff(p: Poly, i: int) -> Poly:
    out: Poly = {}
    for e, c in p.items():
        if e[i] > 0:
            d = list(e)
            d[i] -= 1
            out[tuple(d)] = out.get(tuple(d), 0.0) + c * e[i]
    return out


# Inverse-optimal problem: x1' = x2, x2' = -x1 + 0.3 x1^2 - 0.2 x1^3 + (1 + 0.5 x1) u, R = 1, and the exact value
# function V below (not quadratic). With l = -V_x f + (g^T V_x^T)^2 / 2, V solves the HJB equation exactly and the
# optimal feedback is u = -(1 + 0.5 x1) dV/dx2. The quadratic part of V is |x|^2 / 2, the stabilising Riccati
# solution for Q = diag(0, 1) (which is the quadratic part of l), so the power series solution is V itself.
V_EXACT: Poly = {(2, 0): 0.5, (0, 2): 0.5, (2, 1): 0.1, (4, 0): 0.05, (1, 3): 0.02, (0, 3): -0.07}
F_IO: list[Poly] = [{(0, 1): 1.0}, {(1, 0): -1.0, (2, 0): 0.3, (3, 0): -0.2}]
G_IO: list[list[Poly]] = [[{}], [{(0, 0): 1.0, (1, 0): 0.5}]]


def _inverse_optimal() -> tuple[Poly, Poly]:
    vx = [_diff(V_EXACT, 0), _diff(V_EXACT, 1)]
    w = _mul(G_IO[1][0], vx[1])  # g^T V_x^T
    l_cost = _add((-1.0, _mul(vx[0], F_IO[0])), (-1.0, _mul(vx[1], F_IO[1])), (0.5, _mul(w, w)))
    u_exact = _add((-1.0, w))
    return l_cost, u_exact


@pytest.mark.parametrize("degree", [1, 2, 3, 4, 5])
def test_inverse_optimal_problem_is_recovered_coefficient_by_coefficient(degree: int) -> None:
    l_cost, u_exact = _inverse_optimal()
    assert l_cost[(0, 2)] == pytest.approx(0.5) and (2, 0) not in l_cost  # Q = diag(0, 1)
    law = solve(F_IO, G_IO, l_cost, [[1.0]], degree)
    assert isinstance(law, PolynomialLaw) and law.degree == degree
    # Value function: every monomial of degree 2..degree+1 in the documented basis.
    assert all(2 <= e.sum() <= degree + 1 for e in law.value_exponents)
    assert len(law.value_exponents) == sum(k + 1 for k in range(2, degree + 2))
    for e, c in zip(law.value_exponents, law.value_coefficients, strict=True):
        assert c == pytest.approx(V_EXACT.get(tuple(int(a) for a in e), 0.0), abs=1e-12)
    # Feedback: every monomial of degree 1..degree.
    assert law.coefficients.shape == (sum(k + 1 for k in range(1, degree + 1)), 1)
    for e, c in zip(law.exponents, law.coefficients[:, 0], strict=True):
        assert c == pytest.approx(u_exact.get(tuple(int(a) for a in e), 0.0), abs=1e-12)
    np.testing.assert_allclose(law.gain, [[0.0, 1.0]], atol=1e-13)


def test_exponent_order_is_graded_lexicographic() -> None:
    l_cost, _ = _inverse_optimal()
    law = solve(F_IO, G_IO, l_cost, [[1.0]], 3)
    assert law.exponents.tolist() == [[1, 0], [0, 1], [2, 0], [1, 1], [0, 2], [3, 0], [2, 1], [1, 2], [0, 3]]


def _ball_grid() -> np.ndarray:
    th = np.linspace(0.0, 2.0 * np.pi, 181)[:-1]
    rad = np.linspace(0.05, 0.5, 10)
    return np.array([[r * np.cos(t), r * np.sin(t)] for r in rad for t in th])


def test_hjb_residual_converges_with_the_degree() -> None:
    # Damped oscillator with even (x1^2, x1 x2, x1 u) and odd (x1^3) nonlinear terms, Q = I, R = 1.
    f = [{(0, 1): 1.0}, {(1, 0): -1.0, (0, 1): -0.5, (2, 0): 0.6, (3, 0): -0.4, (1, 1): 0.3}]
    g = [[{}], [{(0, 0): 1.0, (1, 0): 0.3}]]
    x = _ball_grid()
    res = [float(np.max(np.abs(solve(f, g, np.eye(2), [[1.0]], d).hjb_residual(x)))) for d in range(1, 6)]
    for d in range(4):
        assert res[d + 1] <= res[d], res  # does not grow from degree to degree
    for d in range(3):
        assert res[d + 2] < 0.5 * res[d], res  # shrinks over every two degrees


def test_scalar_law_equals_solve_for_one_state_and_one_input() -> None:
    fs = [0.0, 0.7, -0.4, 0.3, 0.1, -0.05]
    gs = [1.5, 0.2, -0.3, 0.05, 0.01]
    for q, r in [(2.0, 0.5), (0.3, 4.0)]:
        for degree in range(1, 6):
            u = scalar_law(fs, gs, q, r, degree)
            law = solve(
                [{(k,): c for k, c in enumerate(fs) if c != 0.0}],
                [[{(k,): c for k, c in enumerate(gs)}]],
                [[q]],
                [[r]],
                degree,
            )
            np.testing.assert_allclose(law.coefficients[:, 0], u[1:], rtol=0, atol=1e-12 * np.max(np.abs(u)))


def test_evaluation_is_vectorised_and_matches_the_coefficients() -> None:
    l_cost, _ = _inverse_optimal()
    law = solve(F_IO, G_IO, l_cost, [[1.0]], 4)
    x = np.random.default_rng(3).uniform(-0.5, 0.5, size=(7, 2))
    u = law(x)
    assert u.shape == (7, 1)
    mono = np.prod(x[:, None, :] ** law.exponents[None, :, :], axis=2)
    np.testing.assert_allclose(u, mono @ law.coefficients, rtol=1e-13, atol=1e-15)
    assert law(x[0]).shape == (1,)
    assert isinstance(law.value(x[0]), float) and law.value(x).shape == (7,)
    assert law.gradient(x).shape == (7, 2) and law.hjb_residual(x).shape == (7,)
    # u = -R^-1 g^T J_x^T with the degree-(K+1) J matches the feedback up to degree K.
    jx = law.gradient(x * 1e-2)
    u_from_j = -(1 + 0.5 * x[:, 0] * 1e-2) * jx[:, 1]
    np.testing.assert_allclose(law(x * 1e-2)[:, 0], u_from_j, rtol=0, atol=1e-11)
    with pytest.raises(pm_axis.InvalidInput, match="x"):
        law(np.zeros(3))
    with pytest.raises(pm_axis.InvalidInput, match="x"):
        law([np.nan, 0.0])


DI_F: list[Poly] = [{(0, 1): 1.0}, {(2, 0): 0.5}]
DI_G: list[list[Poly]] = [[{}], [{(0, 0): 1.0}]]


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"f": [{(1, 0): 1.0}, {(0, 1): -1.0}]}, "f and g"),  # unstable mode the input does not reach
        ({"q": np.diag([0.0, 1.0])}, "q"),  # double integrator, position not weighted: not detectable
        ({"q": [[1.0, 0.5], [0.0, 1.0]]}, "q"),  # asymmetric
        ({"q": np.diag([1.0, -1.0])}, "q"),  # indefinite
        ({"q": {(2, 0): 0.5, (0, 2): -0.5}}, "q"),  # indefinite quadratic part of l
        ({"q": {(1, 0): 1.0, (0, 2): 0.5}}, "q"),  # linear term in l
        ({"r": [[0.0]]}, "r"),
        ({"r": [[-1.0]]}, "r"),
        ({"f": [{(0, 1): 1.0, (0, 0): 0.1}, {}]}, "f"),  # f(0) != 0
        ({"f": [{(0, 1): np.nan}, {}]}, "f"),
        ({"f": [{(0, 1, 0): 1.0}, {}]}, "f"),
        ({"g": [[{}], [{(0, 0): np.inf}]]}, "g"),
        ({"g": [[{}]]}, "g"),
        ({"degree": 0}, "degree"),
        ({"degree": 8}, "degree"),
    ],
)
def test_bad_input_is_invalid_input_naming_the_argument(kwargs: dict, field: str) -> None:
    args = {"f": DI_F, "g": DI_G, "q": np.eye(2), "r": [[1.0]], "degree": 3} | kwargs
    with pytest.raises(pm_axis.InvalidInput, match=f"^{field}:"):
        solve(**args)


def test_asymmetric_r_names_r() -> None:
    g = [[{}, {}], [{(0, 0): 1.0}, {}]]
    with pytest.raises(pm_axis.InvalidInput, match="^r:"):
        solve(DI_F, g, np.eye(2), [[1.0, 0.2], [0.0, 1.0]], 3)


def test_limits() -> None:
    # n = 6, m = 3, degree 5 solves; n = 7 is refused.
    rng = np.random.default_rng(5)
    a = rng.normal(size=(6, 6))
    b = rng.normal(size=(6, 3))
    f = _linear(a)
    f[0][(2, 0, 0, 0, 0, 0)] = 0.1
    law = solve(f, _constant(b), np.eye(6), np.eye(3), 5)
    assert law.coefficients.shape == (461, 3)
    with pytest.raises(pm_axis.InvalidInput, match="^f:"):
        solve(_linear(np.eye(7)), _constant(np.ones((7, 1))), np.eye(7), [[1.0]], 1)
