"""`FitResult`: values, standard errors (with the uncertainty of the fits a fit depends on) and residuals.

What the standard errors assume: the model is the rig's (the residuals are measurement noise only), the
residuals are independent (their variances may differ from point to point: the covariance is the sandwich
``(J^T J)^-1 J^T diag(r^2) J (J^T J)^-1``, estimated from the residuals; for a fit by instrumental
variables the instrumental sandwich, see `covariance`), and the fit is linear enough near its optimum for
that to be its covariance. Over many noise seeds of a
virtual rig, ``(fit - true) / std error`` then spreads like a standard normal. `FitResult.checks` flags a fit
whose residuals are not white (their lag-1 autocorrelation within an experiment, which a missing effect
such as hysteresis or a delay makes positive): its standard errors are then too small and its values may
be biased.

Propagation: a fit of parameters ``theta`` that uses the result ``phi`` of an earlier fit (covariance
``C_phi``) minimises residuals ``r(theta; phi)``. To first order its optimum moves by
``S dphi`` with ``S = -(J_t^T J_t)^-1 J_t^T J_p`` (``J_t``, ``J_p`` the Jacobians of ``r`` in ``theta`` and
``phi``), so its covariance is ``C_theta + S C_phi S^T``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidInput

__all__ = ["FitResult", "Trace", "WHITENESS_LIMIT", "propagate", "jacobian", "require_points", "whiteness"]


@dataclass
class Trace:
    """Data against fitted model for one experiment (for the report): abscissa, measured, model."""

    label: str
    x: NDArray[np.float64]
    data: NDArray[np.float64]
    model: NDArray[np.float64]
    xlabel: str
    ylabel: str


@dataclass
class FitResult:
    """One fit: parameter names and values, their covariance, the residual RMS and its unit."""

    names: list[str]
    values: NDArray[np.float64]
    covariance: NDArray[np.float64]
    rms: float
    unit: str
    n_points: int
    traces: list[Trace] = field(default_factory=list)
    fixed: dict[str, float] = field(default_factory=dict)
    residuals: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    #: Lengths of the runs of `residuals` in time order (one experiment each), for `checks`.
    segments: list[int] = field(default_factory=list)

    def whiteness(self) -> float:
        """The residuals' lag-1 autocorrelation within their runs (`segments`) times ``sqrt(n)``: about
        standard normal for white residuals, large and positive when the model misses something."""
        return whiteness(self.residuals, self.segments)

    def checks(self, name: str) -> list[str]:
        """Warnings about fit ``name``: residuals that are not white (``whiteness() > WHITENESS_LIMIT``)."""
        z = self.whiteness()
        if z <= WHITENESS_LIMIT:
            return []
        rho = z / np.sqrt(max(len(self.residuals) - len(self.segments), 1))
        return [
            f"{name}: the residuals are not white (lag-1 autocorrelation {rho:.2f}, {z:.0f} standard errors from 0): "
            "the model misses an effect of the rig (hysteresis, a delay, a supply drop ...); the values may be "
            "biased and the standard errors are too small"
        ]

    @property
    def std_errors(self) -> NDArray[np.float64]:
        """Standard errors of the values (the square roots of the covariance's diagonal)."""
        return np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))

    def value(self, name: str) -> float:
        return float(self.values[self.names.index(name)])

    def std_error(self, name: str) -> float:
        return float(self.std_errors[self.names.index(name)])

    def as_dict(self) -> dict[str, float]:
        """Parameter name to value."""
        return {n: float(v) for n, v in zip(self.names, self.values, strict=True)}

    def summary(self) -> str:
        rows = [
            f"  {n:<22} {v: .6g} +- {s:.3g}" for n, v, s in zip(self.names, self.values, self.std_errors, strict=True)
        ]
        return "\n".join(rows + [f"  residual RMS           {self.rms:.4g} {self.unit} ({self.n_points} points)"])


#: `FitResult.checks` flags residuals whose scaled lag-1 autocorrelation exceeds this (white: about N(0, 1)).
WHITENESS_LIMIT = 5.0


def whiteness(r: NDArray[np.float64], segments: Sequence[int]) -> float:
    """``rho_1 sqrt(n)`` of ``r`` pooled over its runs of lengths ``segments`` (one run if none given)."""
    r = np.asarray(r, dtype=np.float64)
    segs = list(segments) or [len(r)]
    num, den, n, off = 0.0, 0.0, 0, 0
    for k in segs:
        x = r[off : off + k]
        x = x - x.mean() if k else x
        num += float(x[1:] @ x[:-1]) if k > 1 else 0.0
        den += float(x @ x)
        n += max(k - 1, 0)
        off += k
    if den <= 0 or n == 0:
        return 0.0
    return num / den * np.sqrt(n)


def require_points(n: int, n_params: int, what: str) -> None:
    """`InvalidInput` if fewer usable points than parameters."""
    if n < n_params + 1:
        raise InvalidInput(f"{what}: {n} usable points for {n_params} parameters; record more samples")


def jacobian(
    fun: Callable[[NDArray[np.float64]], NDArray[np.float64]], x: NDArray[np.float64], step: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Central-difference Jacobian of ``fun`` at ``x`` with per-parameter steps."""
    cols = []
    for i in range(len(x)):
        e = np.zeros_like(x)
        e[i] = step[i]
        cols.append((fun(x + e) - fun(x - e)) / (2 * step[i]))
    return np.column_stack(cols)


def propagate(
    j_theta: NDArray[np.float64],
    cov_theta: NDArray[np.float64],
    j_deps: Sequence[NDArray[np.float64]],
    cov_deps: Sequence[NDArray[np.float64]],
) -> NDArray[np.float64]:
    """``C_theta + sum S C_phi S^T`` over the dependencies (see the module doc)."""
    jtj_inv = _inv_normal(j_theta)
    cov = cov_theta.copy()
    for jp, cp in zip(j_deps, cov_deps, strict=True):
        s = -jtj_inv @ (j_theta.T @ jp)
        cov = cov + s @ cp @ s.T
    return cov


def covariance(
    j: NDArray[np.float64], r: NDArray[np.float64], z: NDArray[np.float64] | None = None
) -> NDArray[np.float64]:
    """The sandwich ``(J^T J)^-1 J^T diag(r^2) J (J^T J)^-1 n / (n - p)``: independent residuals whose variance
    may differ from point to point (a pressure's noise weighs more on a thicker muscle's force); for residuals
    of one variance it is ``s^2 (J^T J)^-1`` with ``s^2 = |r|^2 / (n - p)``. With instruments ``z`` (the
    shape of ``J``; an estimate solving ``Z^T r = 0``) it is ``(Z^T J)^-1 Z^T diag(r^2) Z (J^T Z)^-1 n / (n - p)``."""
    n, p = j.shape
    if z is None:
        inv = _inv_normal(j)
        jr = j * r[:, None]
        return inv @ (jr.T @ jr) @ inv * (n / max(n - p, 1))
    zj = np.asarray(np.linalg.pinv(z.T @ j), dtype=np.float64)
    zr = z * r[:, None]
    return zj @ (zr.T @ zr) @ zj.T * (n / max(n - p, 1))


def _inv_normal(j: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(J^T J)^-1`` computed with the columns normalised (parameters of very different scales)."""
    d = np.linalg.norm(j, axis=0)
    d = np.where(d > 0, d, 1.0)
    js = j / d
    return np.linalg.pinv(js.T @ js) / np.outer(d, d)
