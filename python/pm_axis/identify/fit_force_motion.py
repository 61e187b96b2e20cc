"""`fit_force_difference`: the part of the force map (4) that closed-loop motion determines, with the friction,
from runs of a free carriage (no load cell, no held carriage): what recordings of the runner give.

The equation of motion (5) integrated over short windows (as `fit_friction` and `fit_mass` do),

    m (v(t1) - v(t0)) = integral (F_l - F_r) dt - integral F_R(v) dt,

is linear in the force map's coefficients. Its force enters only as the difference of the two muscles,

    F_l - F_r = Fbar(x) p_l - Fbar(dl_max - x) p_r - (f(x) - f(dl_max - x)),

the contractions mirrored (dl_l = x, dl_r = dl_max - x). With ``u = dl - dl_max / 2`` the mirror is
``u -> -u``, so the part of ``f`` even in ``u`` cancels: ``f(x) - f(dl_max - x)`` is twice ``f``'s odd part
``g1 u + g3 u^3``. Of ``f``'s four coefficients only these two combinations are seen; the other two (the
even part ``e0 + e2 u^2``: f0 cancels exactly, and f1 and f2 enter only as ``f1 + dl_max f2``) are not
identifiable and are kept at the base model's (the datasheet's). ``Fbar``'s four coefficients are all
seen, each muscle's pressure multiplying its own ``Fbar``, provided the runs vary the mean pressure: with
``p_l + p_r`` constant, ``Fbar``'s odd part and ``f``'s are collinear. And the equation is homogeneous in
mass, force and friction: motion sees only force / mass, so the mass is fixed (the base model's) and the
force map and friction fitted are the rig's scaled by ``m / m_true``, which is what the controller's model
needs (it uses the force map only through F_l - F_r and ``m``).

Fitted: ``fbar0..3``, ``g1``, ``g3`` and the four friction parameters, jointly (the force map's six solved
linearly for each friction, the friction by bounded nonlinear least squares), on windows of a constant
velocity sign with ``|v| >= v_min`` where both muscles pull by at least ``min_force`` by the fitted map (the
plant clips a force at 0; the selection cannot see the even part, so the runs must keep both muscles well
away from slack: `experiments` does). The windows share no sample (independent residuals) and the
covariance is the sandwich. The measured pressures in the regressors are averaged over each window, which
shrinks the errors-in-variables bias by the window's sample count, to far below a standard error: no
instruments are needed here.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from math import comb

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidInput
from . import _model
from .fit_force import FORCE_NAMES
from .fit_motion import _LOWER, _UPPER, FRICTION_NAMES, _Windows, _windows
from .fit_result import FitResult, Trace, covariance, jacobian
from .rigdata import RigData

__all__ = ["MOTION_PURPOSES", "fit_force_difference", "force_difference", "odd_part", "split_motion_fit"]

#: The purposes of the runs of a free carriage in closed loop: what the fit from motion reads.
MOTION_PURPOSES = ("friction", "mass", "closed_loop")
_HALF = 0.5 * _model.DL_MAX
_FRICTION_START = np.array([10.0, 15.0, 0.02, 30.0])
_FRICTION_SCALE = np.array([10.0, 10.0, 0.01, 10.0])
#: Least spread of the windows' mean pressure (Pa) and position (m) that separates the map's parts.
_MIN_PRESSURE_SPREAD = 0.5e5
_MIN_POSITION_SPREAD = 0.1


def odd_part(f: Sequence[float]) -> tuple[float, float]:
    """``(g1, g3)``: the part ``g1 u + g3 u^3`` of the cubic ``f(dl)`` (coefficients ``f0..f3``) odd in
    ``u = dl - dl_max / 2``, the only part of ``f`` the force difference of the two muscles holds."""
    q = [sum(float(f[k]) * comb(k, j) * _HALF ** (k - j) for k in range(j, 4)) for j in range(4)]
    return q[1], q[3]


def _map_matrix() -> NDArray[np.float64]:
    """(8, 6): the force map's ``fbar0..3, f0..3`` from ``fbar0..3, g1, g3`` (besides ``f``'s even part):
    ``u`` and ``u^3`` written in powers of ``dl``."""
    h = _HALF
    t = np.zeros((8, 6))
    t[:4, :4] = np.eye(4)
    t[4:, 4] = [-h, 1.0, 0.0, 0.0]
    t[4:, 5] = [-(h**3), 3 * h**2, -3 * h, 1.0]
    return t


def force_difference(
    force_map: Mapping[str, Sequence[float]], x: ArrayLike, p_l: ArrayLike, p_r: ArrayLike
) -> NDArray[np.float64]:
    """``F_l - F_r`` (N) of the unclipped force map (4) ``{fbar, f}`` at positions ``x`` and pressures
    ``p_l``, ``p_r`` (broadcast): the force the carriage and the controller's model see."""
    fb, f = list(force_map["fbar"]), list(force_map["f"])
    xx, pl, pr = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in (x, p_l, p_r)))
    return _model.force(fb, f, "l", xx, pl) - _model.force(fb, f, "r", xx, pr)


def fit_force_difference(
    datasets: Sequence[RigData],
    base_force_map: str | Mapping[str, Sequence[float]] = "datasheet",
    mass: float = 30.0,
    window: float = 0.05,
    v_min: float = 0.005,
    min_force: float = 20.0,
) -> FitResult:
    """Fit ``fbar0..3``, the odd part of ``f`` and the friction to the closed-loop runs among ``datasets``
    (purposes of `MOTION_PURPOSES`), with the mass fixed at ``mass`` (kg) and ``f``'s part even about
    mid-stroke at ``base_force_map``'s (a preset name or ``{fbar, f}``): see the module doc for why.

    Returns one `FitResult` over ``fbar0..3, f0..3`` and the friction's names: the force map's eight
    coefficients (the fitted parts with the base's even part; their covariance has rank 6, the even part
    having none) and ``coulomb, static, stribeck_velocity, viscous``; `split_motion_fit` splits it.
    """
    tests = [d for d in datasets if d.purpose in MOTION_PURPOSES]
    if not tests:
        raise InvalidInput(
            f"force difference: no closed-loop run among the experiments (purposes {', '.join(MOTION_PURPOSES)})"
        )
    m = float(mass)
    if not 0.0 < m < 1e4:
        raise InvalidInput(f"mass: must be a mass in kg (0..1e4), got {mass}")
    base = _model.plant_force_map(base_force_map if isinstance(base_force_map, str) else dict(base_force_map))
    t_map = _map_matrix()
    th_f = np.array(base["fbar"] + list(odd_part(base["f"])))
    c_even = np.array(base["fbar"] + base["f"]) - t_map @ th_f  # f's even part, the rest zero

    def fmap(th_f: NDArray[np.float64]) -> dict[str, list[float]]:
        c = c_even + t_map @ th_f
        return {"fbar": list(c[:4]), "f": list(c[4:])}

    th = np.concatenate([th_f, _FRICTION_START])
    for _ in range(2):  # windows selected on the base map, then on the first fit's (the model, not the readings)
        win = _windows(tests, fmap(th[:6]), window, v_min, min_force)
        _check_excitation(win, len(tests))
        th = _solve(win, c_even, t_map, m, th[6:])
    a = _jacobian(win, t_map, th)
    r = (win.i_basis @ (c_even + t_map @ th[:6]) - m * win.dv - win.friction_integral(th[6:])) / win.dur
    cond = float(np.linalg.cond(a / np.linalg.norm(a, axis=0)))
    if not np.isfinite(cond) or cond > 1e6:
        raise InvalidInput(
            f"force difference: the runs do not excite every part of the force map and the friction (condition "
            f"{cond:.3g}): they need moves over the stroke at several mean pressures (see experiments())"
        )
    big = np.zeros((12, 10))  # (fbar, g, friction) -> (fbar, f, friction)
    big[:8, :6] = t_map
    big[8:, 6:] = np.eye(4)
    c = c_even + t_map @ th[:6]
    fit = FitResult(
        list(FORCE_NAMES) + list(FRICTION_NAMES),
        np.concatenate([c, th[6:]]),
        big @ covariance(a, r) @ big.T,
        float(np.sqrt(np.mean(r**2))),
        "N",
        len(r),
        fixed={"mass": m},
        residuals=r,
        segments=win.runs(),
    )
    fric = win.friction_integral(th[6:]) / win.dur
    net = win.i_basis @ c / win.dur
    acc = m * win.dv / win.dur
    order = np.argsort(net)
    fit.traces.append(
        Trace(
            "m dv/dt + friction against the map's F_l - F_r (window means)",
            net[order],
            (acc + fric)[order],
            net[order],
            "F_l - F_r by the fitted map (N)",
            "force (N)",
        )
    )
    order = np.argsort(win.v_mean)
    fit.traces.append(
        Trace(
            "friction force against velocity (window means)",
            win.v_mean[order],
            (net - acc)[order],
            fric[order],
            "v_S (m/s)",
            "friction force (N)",
        )
    )
    return fit


def _jacobian(w: _Windows, t_map: NDArray[np.float64], th: NDArray[np.float64]) -> NDArray[np.float64]:
    """d residual / d (fbar0..3, g1, g3, friction): linear in the first six, central differences in the rest."""
    th_r = th[6:]
    jr = jacobian(lambda p: -w.friction_integral(p) / w.dur, th_r, np.maximum(np.abs(th_r), 1e-6) * 1e-4)
    return np.hstack([w.i_basis @ t_map / w.dur[:, None], jr])


def _solve(
    w: _Windows, c_even: NDArray[np.float64], t_map: NDArray[np.float64], m: float, th_r0: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The least-squares optimum by variable projection: the force map's six parameters solved linearly for each
    friction (the residuals are linear in them), the friction by bounded nonlinear least squares on the rest."""
    from scipy.optimize import least_squares

    a = w.i_basis @ t_map / w.dur[:, None]
    scale = np.linalg.norm(a, axis=0)
    a_s = a / scale
    y0 = (m * w.dv - w.i_basis @ c_even) / w.dur

    def linear(th_r: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        y = y0 + w.friction_integral(th_r) / w.dur
        sol = np.linalg.lstsq(a_s, y, rcond=None)[0]
        return sol / scale, a_s @ sol - y

    res = least_squares(
        lambda p: linear(p)[1],
        th_r0,
        x_scale=_FRICTION_SCALE,
        bounds=(_LOWER, _UPPER),
        method="trf",
        xtol=1e-12,
        ftol=1e-12,
    )
    return np.concatenate([linear(res.x)[0], res.x])


def _check_excitation(win: _Windows, n_tests: int) -> None:
    n = len(win.dv)
    what = f"force difference: {n} usable windows in {n_tests} closed-loop runs"
    if n < 30:
        raise InvalidInput(f"{what}: needs 30 or more (moves with |v| >= 5 mm/s and both muscles pulling)")
    pos, neg = int(np.sum(win.v_mean > 0)), int(np.sum(win.v_mean < 0))
    speeds = np.abs(win.v_mean)
    if pos < 4 or neg < 4 or float(speeds.max()) < 3 * float(speeds.min()):
        raise InvalidInput(
            f"{what} do not excite the friction ({pos} windows at +v, {neg} at -v, speeds {speeds.min():.3g}.."
            f"{speeds.max():.3g} m/s; needs both directions at speeds spread over a factor 3 or more)"
        )
    dp, dx = float(np.ptp(win.p_mean)), float(np.ptp(win.x_mean))
    if dp < _MIN_PRESSURE_SPREAD or dx < _MIN_POSITION_SPREAD:
        raise InvalidInput(
            f"{what} do not excite the force map: their mean pressures (p_l + p_r) / 2 span {dp / 1e5:.3g} bar and "
            f"their positions {dx:.3g} m (needs {_MIN_PRESSURE_SPREAD / 1e5:g} bar and {_MIN_POSITION_SPREAD:g} m or "
            "more: at one mean pressure Fbar's and f's odd parts are collinear); see experiments()'s sweeps"
        )


def split_motion_fit(fit: FitResult) -> tuple[FitResult, FitResult]:
    """The force map (``fbar0..3, f0..3``) and friction parts of a `fit_force_difference` result, each with its
    block of the joint covariance, the shared residuals and its trace (data against model)."""
    out = []
    for k, names in enumerate((FORCE_NAMES, FRICTION_NAMES)):
        idx = [fit.names.index(n) for n in names]
        out.append(
            FitResult(
                list(names),
                fit.values[idx].copy(),
                fit.covariance[np.ix_(idx, idx)].copy(),
                fit.rms,
                fit.unit,
                fit.n_points,
                traces=fit.traces[k : k + 1],
                fixed=dict(fit.fixed),
                residuals=fit.residuals,
                segments=list(fit.segments),
            )
        )
    return out[0], out[1]
