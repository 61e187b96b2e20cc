"""Lukes' power-series H2-optimal law (paper §3, eqs. (6)-(15)), computed in Rust (`pm_core::lukes`).

`scalar_law(f, g, q, r, degree)` returns the feedback coefficients ``u[0..degree]`` (``u[0] = 0``) for
``dx/dt = f(x) + g(x) u`` with power-series coefficients ``f[0..]`` (``f[0] = 0``), ``g[0..]``
(``g[0] != 0``) and cost ``1/2 int(q x^2 + r u^2) dt``; ``u[1]`` is the LQR gain. Bad input raises
`pm_axis.InvalidInput`.

`solve(f, g, q, r, degree)` is the multivariable method (6)-(12) (`pm_core::albrekht`): the H2-optimal polynomial
feedback of ``dx/dt = f(x) + g(x) u`` for the cost ``int (l(x) + u^T R u / 2) dt`` as a `PolynomialLaw`.

`pressure_feedback(p, x_s, v_s)` evaluates the gain-scheduled feedback ``u_FB(p; x_S, v_S)`` of one muscle's
pressure loop (W, ``u = R T0 mdot``, absolute pressure in Pa), and its linear part, vectorised.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from numbers import Integral, Real
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._core import PolynomialLaw, scalar_law
from ._core import lukes_solve as _lukes_solve
from ._core import pressure_feedback_law as _pressure_feedback_law
from .errors import InvalidInput

__all__ = ["PolynomialLaw", "pressure_feedback", "scalar_law", "solve"]

#: A polynomial: exponent tuple -> coefficient, e.g. ``{(1, 0): -1.0, (3, 0): -0.5}`` is ``-x1 - 0.5 x1^3``.
Polynomial = Mapping[tuple[int, ...], float]


def _terms(p: Any, name: str, n: int) -> list[tuple[tuple[int, ...], float]]:
    """The terms of one polynomial dict, keys checked to be tuples of n non-negative integers."""
    if not isinstance(p, Mapping):
        raise InvalidInput(f"{name}: must be a dict mapping exponent tuples to coefficients, got {type(p).__name__}")
    out = []
    for key, c in p.items():
        k = (key,) if isinstance(key, Integral) and n == 1 else key
        if not isinstance(k, tuple) or not all(isinstance(a, Integral) and int(a) >= 0 for a in k):
            raise InvalidInput(f"{name}: keys must be tuples of non-negative integers, got {key!r}")
        if len(k) != n:
            raise InvalidInput(f"{name}: exponent tuple {key!r} must have {n} entries (one per state)")
        if not isinstance(c, Real):
            raise InvalidInput(f"{name}: coefficient of {key!r} must be a number, got {c!r}")
        out.append((tuple(int(a) for a in k), float(c)))
    return out


def _matrix(a: Any, name: str, k: int) -> list[list[float]]:
    try:
        m = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"{name}: must be a {k} x {k} matrix of numbers") from e
    if m.ndim == 0 and k == 1:
        m = m.reshape(1, 1)
    if m.shape != (k, k):
        raise InvalidInput(f"{name}: must be a {k} x {k} matrix, got shape {m.shape}")
    return [[float(v) for v in row] for row in m]


def solve(
    f: Sequence[Polynomial],
    g: Sequence[Sequence[Polynomial]],
    q: ArrayLike | Polynomial,
    r: ArrayLike,
    degree: int,
) -> PolynomialLaw:
    """The H2-optimal polynomial feedback of degree `degree` from Lukes' method (paper eqs. (6)-(12)).

    System ``dx/dt = f(x) + g(x) u`` with n states and m inputs: `f` is a list of n polynomial dicts (exponent tuple
    of length n -> coefficient), ``f(0) = 0``; `g` is n lists of m such dicts. Cost ``int (l(x) + u^T R u / 2) dt``:
    `q` is an n x n positive semidefinite matrix Q (``l = x^T Q x / 2``) or ``l(x)`` itself as a polynomial dict
    without terms of degree 0 and 1 whose quadratic part is positive semidefinite; `r` is the m x m positive definite
    R. Limits: n <= 6, m <= 3, 1 <= degree <= 7. Degree 1 is the LQR law from the Riccati equation; each further
    degree solves the linear equation of the next homogeneous part of the value function exactly.

    Raises `pm_axis.InvalidInput` naming the argument: ``f and g`` when ``(df/dx(0), g(0))`` is not stabilisable,
    ``q`` when not detectable or asymmetric/indefinite, ``r`` when asymmetric or not positive definite, and for
    malformed or non-finite input.
    """
    if isinstance(f, Mapping) or not isinstance(f, Sequence) or len(f) == 0:
        raise InvalidInput("f: must be a non-empty list of n dicts (one per state equation)")
    n = len(f)
    f_terms = [_terms(fi, "f", n) for fi in f]
    if isinstance(g, Mapping) or not isinstance(g, Sequence) or len(g) != n:
        raise InvalidInput(f"g: must be a list of n = {n} rows, each a list of m dicts")
    rows = []
    for gi in g:
        if isinstance(gi, Mapping) or not isinstance(gi, Sequence):
            raise InvalidInput("g: every row must be a list of m dicts (one per input)")
        rows.append([_terms(gij, "g", n) for gij in gi])
    m = len(rows[0])
    if m == 0 or any(len(row) != m for row in rows):
        raise InvalidInput("g: every row must have the same number m >= 1 of dicts")
    if isinstance(q, Mapping):
        q_matrix, q_poly = None, _terms(q, "q", n)
    else:
        q_matrix, q_poly = _matrix(q, "q", n), None
    if isinstance(degree, bool) or not isinstance(degree, Integral):
        raise InvalidInput(f"degree: must be an integer, got {degree!r}")
    return _lukes_solve(f_terms, rows, q_matrix, q_poly, _matrix(r, "r", m), int(degree))


def pressure_feedback(
    p: ArrayLike,
    x_s: ArrayLike,
    v_s: float = 0.0,
    *,
    side: str = "left",
    lukes_degree: int = 3,
    pressure_bandwidth: float = 80.0,
    pressure_weights: tuple[float, float] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The scheduled feedback ``u_FB`` (W) and its linear part at pressures `p` (Pa) and positions `x_s` (m).

    `p` and `x_s` broadcast against each other; `v_s` (m/s) is one velocity. The tuning is that of the
    ``[controller]`` keys: `pressure_bandwidth` (1/s), or `pressure_weights` ``(q, r)`` for pressure in bar
    and ``u`` in bar m^3/s when given. Returns ``(u_fb, u_fb_linear)`` with the broadcast shape.
    """
    pb, xb = np.broadcast_arrays(np.asarray(p, dtype=np.float64), np.asarray(x_s, dtype=np.float64))
    shape = pb.shape
    weights = None if pressure_weights is None else (float(pressure_weights[0]), float(pressure_weights[1]))
    u, lin = _pressure_feedback_law(
        np.ascontiguousarray(pb.ravel()),
        np.ascontiguousarray(xb.ravel()),
        float(v_s),
        side,
        int(lukes_degree),
        float(pressure_bandwidth),
        weights,
    )
    return u.reshape(shape), lin.reshape(shape)
