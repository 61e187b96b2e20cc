"""Lukes' power-series H2-optimal law (paper §3, eqs. (6)-(15)), computed in Rust (`pm_core::lukes`).

`scalar_law(f, g, q, r, degree)` returns the feedback coefficients ``u[0..degree]`` (``u[0] = 0``) for
``dx/dt = f(x) + g(x) u`` with power-series coefficients ``f[0..]`` (``f[0] = 0``), ``g[0..]``
(``g[0] != 0``) and cost ``1/2 int(q x^2 + r u^2) dt``; ``u[1]`` is the LQR gain. Bad input raises
`pm_axis.InvalidInput`.

`pressure_feedback(p, x_s, v_s)` evaluates the gain-scheduled feedback ``u_FB(p; x_S, v_S)`` of one muscle's
pressure loop (W, ``u = R T0 mdot``, absolute pressure in Pa), and its linear part, vectorised.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._core import pressure_feedback_law as _pressure_feedback_law
from ._core import scalar_law

__all__ = ["pressure_feedback", "scalar_law"]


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
