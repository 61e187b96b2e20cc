"""`fit_force_map`: the force characteristic (4), F = Fbar(dl) p - f(dl) with cubic Fbar and f, from static
force tests (load-cell tension of one muscle against its pressure, at held contractions).

The map is linear in its eight coefficients; the regressors are the Rust force map evaluated with unit
coefficient vectors. They hold the measured pressure, whose noise ordinary least squares would read as part
of the map (errors in variables: the slope ``Fbar`` shrinks by the ratio of the noise's variance to the
pressure's, a bias of about half a standard error on the paper's rig): the fit uses instrumental variables
instead, each sample's pressure replaced in the instruments by the mean of its two neighbours, whose noise
is independent of its own. The plant clips a muscle's force at 0 (a muscle cannot push), so only samples
where the force is clearly positive (``min_force``) carry information.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidInput
from . import _model
from .fit_result import FitResult, Trace, covariance, require_points
from .rigdata import RigData

__all__ = ["fit_force_map", "force_map_of", "FORCE_NAMES", "force_regressors"]

FORCE_NAMES = [f"fbar{k}" for k in range(4)] + [f"f{k}" for k in range(4)]


def force_regressors(side: str, x: NDArray[np.float64], p: NDArray[np.float64]) -> NDArray[np.float64]:
    """(n, 8) matrix whose product with ``[fbar0..3, f0..3]`` is the force (4): unit-vector evaluations."""
    cols = []
    for k in range(8):
        e = np.zeros(8)
        e[k] = 1.0
        cols.append(_model.force(e[:4], e[4:], side, x, p))
    return np.column_stack(cols)


def _neighbours(p: NDArray[np.float64]) -> NDArray[np.float64]:
    """The mean of each sample's two neighbours (the one neighbour at the ends): the pressure without the
    sample's own noise, the instrument of the fit."""
    q = np.empty_like(p)
    q[1:-1] = 0.5 * (p[:-2] + p[2:])
    q[0], q[-1] = p[1], p[-2]
    return q


def force_map_of(fit: FitResult) -> dict[str, list[float]]:
    """``{fbar, f}`` of a force-map fit."""
    v = [float(c) for c in fit.values]
    return {"fbar": v[:4], "f": v[4:]}


def _tests(datasets: Sequence[RigData]) -> list[RigData]:
    tests = [d for d in datasets if d.purpose == "force_map"]
    if not tests:
        raise InvalidInput("force_map: no force test among the experiments (purpose 'force_map')")
    return tests


def fit_force_map(datasets: Sequence[RigData], min_force: float = 10.0) -> FitResult:
    """Fit the force map (4) to the force tests among ``datasets``; returns coefficients ``fbar0..3, f0..3``.

    Samples count where the force is at least ``min_force`` (N): first by the reading, then by the first
    fit's prediction from the instruments (selecting on the model, not on the noisy readings, avoids a
    truncation bias).
    """
    rows_x, rows_z, rows_y, labels = [], [], [], []
    contractions = []
    for d in _tests(datasets):
        side = d.muscle or "l"
        x = d.x_held if d.x_held is not None else d.x
        p = d.p_l if side == "l" else d.p_r
        assert d.force is not None
        span = float(p.max() - p.min())
        if span < 1e5 or float(d.force.max()) < min_force:
            raise InvalidInput(
                f"experiment {d.name!r}: does not excite the force map (pressure span {span / 1e5:.3g} bar, largest "
                f"force {d.force.max():.3g} N; a force test sweeps at least 1 bar with forces above {min_force} N)"
            )
        rows_x.append(force_regressors(side, x, p))
        rows_z.append(force_regressors(side, x, _neighbours(p)))
        rows_y.append(d.force)
        labels.append((d.name, p, side))
        dl = x if side == "l" else _model.DL_MAX - x
        contractions.append(float(np.median(dl)))
    levels = np.unique(np.round(contractions, 3))
    if len(levels) < 4 or float(np.ptp(levels)) < 0.1:
        raise InvalidInput(
            f"force_map: the force tests do not excite the cubic map: contractions {list(levels)} m (needs at least "
            "4 different contractions spread over 0.1 m or more)"
        )
    xall, zall, yall = np.vstack(rows_x), np.vstack(rows_z), np.concatenate(rows_y)
    scale = np.linalg.norm(xall, axis=0)
    xs, zs = xall / scale, zall / scale
    use = yall >= min_force
    coef = np.zeros(8)
    for _ in range(2):
        require_points(int(use.sum()), 8, "force_map")
        cond = np.linalg.cond(xs[use])
        if not np.isfinite(cond) or cond > 1e10:
            raise InvalidInput(f"force_map: the force tests do not excite all 8 coefficients (condition {cond:.3g})")
        cs = np.linalg.solve(zs[use].T @ xs[use], zs[use].T @ yall[use])
        coef = cs / scale
        use = zall @ coef >= min_force
    r = yall[use] - xall[use] @ coef
    cov_s = covariance(xs[use], r, zs[use])
    cov = cov_s / np.outer(scale, scale)
    fit = FitResult(
        names=list(FORCE_NAMES),
        values=coef,
        covariance=cov,
        rms=float(np.sqrt(np.mean(r**2))),
        unit="N",
        n_points=int(use.sum()),
        residuals=r,
        segments=[int(u.sum()) for u in np.split(use, np.cumsum([len(y) for y in rows_y])[:-1])],
    )
    for (name, p, _side), xm, y in zip(labels, rows_x, rows_y, strict=True):
        fit.traces.append(Trace(name, p / 1e5, y, np.maximum(xm @ coef, 0.0), "pressure (bar)", "force (N)"))
    return fit
