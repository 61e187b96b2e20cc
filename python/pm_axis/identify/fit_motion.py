"""`fit_friction` and `fit_mass`: the carriage's guideway friction and mass from closed-loop runs, by the
equation of motion (5), m dv/dt = F_l - F_r - F_R(v), integrated over short windows:

    m (v(t1) - v(t0)) = integral (F_l - F_r) dt - integral F_R(v) dt,

with the muscle forces from the fitted force map (4) at the measured positions and pressures (less the
muscles' force hysteresis F_H along the measured path when a hysteresis fit is given) and F_R the
friction model F_R = d_v v + (F_C + (F_S - F_C) exp(-(v/v_s)^2)) tanh(v/1e-3). Integrating avoids
differentiating a noisy velocity. Friction uses the constant-velocity windows (its +v/-v pairs cancel most
of the force map's error), the mass the accelerating ones; the standard errors carry the force map's
uncertainty (and, for the mass, the friction's; and the hysteresis fit's, taken as independent of the map's:
its share of the map's uncertainty is small).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidInput
from . import _model
from .fit_force import force_map_of, force_regressors
from .fit_hysteresis import DEFLECTION_RANGE
from .fit_result import FitResult, Trace, covariance, jacobian, propagate, require_points
from .rigdata import RigData

__all__ = ["fit_friction", "fit_mass", "friction_of", "motion_covariance", "FRICTION_BOUNDS", "FRICTION_NAMES"]

FRICTION_NAMES = ["coulomb", "static", "stribeck_velocity", "viscous"]
_LOWER = np.array([0.0, 0.0, 1e-3, 0.0])
_UPPER = np.array([1e4, 1e4, 1.0, 1e5])
#: (name, lower, upper) of the friction fit's bounds; a value at one is suspect.
FRICTION_BOUNDS = [(n, float(lo), float(hi)) for n, lo, hi in zip(FRICTION_NAMES, _LOWER, _UPPER, strict=True)]


def friction_of(fit: FitResult) -> dict[str, float]:
    """``{coulomb, static, stribeck_velocity, viscous}`` of a friction fit."""
    return fit.as_dict()


@dataclass
class _Windows:
    """Per window: velocity change, net-force integral and its derivative in the force map's coefficients (the
    map is linear in them), duration; per sample: velocity (for F_R)."""

    names: list[str]
    dv: NDArray[np.float64]
    i_net: NDArray[np.float64]
    i_basis: NDArray[np.float64]
    dur: NDArray[np.float64]
    v_mean: NDArray[np.float64]
    v: list[NDArray[np.float64]]
    t: list[NDArray[np.float64]]
    #: Per window: mean measured position and mean pressure (p_l + p_r) / 2.
    x_mean: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    p_mean: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    #: Per window: the derivative of ``i_net`` in the hysteresis' (force, deflection) (none: no hysteresis).
    i_hyst: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)))

    def friction_integral(self, th: NDArray[np.float64]) -> NDArray[np.float64]:
        """The trapezoid integral of the friction force over each window (one kernel call for all)."""
        if not self.v:
            return np.zeros(0)
        v, t = np.concatenate(self.v), np.concatenate(self.t)
        f = _model.friction(th[0], th[1], th[2], th[3], v)
        pairs = 0.5 * (f[1:] + f[:-1]) * np.diff(t)
        starts = np.cumsum([0] + [len(x) for x in self.v[:-1]])
        pairs[starts[1:] - 1] = 0.0  # the pair across two windows
        return np.add.reduceat(np.append(pairs, 0.0), starts)

    def runs(self) -> list[int]:
        """Lengths of the runs of windows of one experiment each, in time order."""
        return [len(list(g)) for _, g in itertools.groupby(self.names)]

    def subset(self, keep: NDArray[np.bool_]) -> _Windows:
        idx = np.flatnonzero(keep)
        return _Windows(
            [self.names[i] for i in idx],
            self.dv[idx],
            self.i_net[idx],
            self.i_basis[idx],
            self.dur[idx],
            self.v_mean[idx],
            [self.v[i] for i in idx],
            [self.t[i] for i in idx],
            self.x_mean[idx],
            self.p_mean[idx],
            self.i_hyst[idx] if len(self.i_hyst) else self.i_hyst,
        )


@dataclass
class _Hysteresis:
    """The muscles' hysteresis the net force subtracts: slip force, deflection, the fixed element count and
    reference pressure, and the fit they come from (for its covariance)."""

    force: float
    deflection: float
    elements: int
    reference_pressure: float
    fit: FitResult | None = None

    def units(
        self, x: NDArray[np.float64], p_l: NDArray[np.float64], p_r: NDArray[np.float64], deflection: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Each muscle's F_H along the measured path at a slip force of 1 N (the Rust kernel, relaxed at the run's
        start; F_H is linear in the slip force)."""
        n, pr = self.elements, self.reference_pressure
        h_l = _model.hysteresis(1.0, deflection, n, pr, x, p_l - _model.P_ATM)
        h_r = _model.hysteresis(1.0, deflection, n, pr, _model.DL_MAX - x, p_r - _model.P_ATM)
        return h_l, h_r


def _hysteresis(h: FitResult | Mapping[str, Any] | None) -> _Hysteresis | None:
    """A hysteresis fit or table ``{force, deflection, elements, reference_pressure}`` (None: none)."""
    if h is None:
        return None
    if isinstance(h, FitResult):
        return _Hysteresis(
            h.value("force"), h.value("deflection"), int(h.fixed["elements"]), float(h.fixed["reference_pressure"]), h
        )
    return _Hysteresis(float(h["force"]), float(h["deflection"]), int(h["elements"]), float(h["reference_pressure"]))


def _windows(
    tests: Sequence[RigData],
    force_map: dict[str, list[float]],
    window: float,
    v_min: float,
    min_force: float = 0.0,
    hysteresis: _Hysteresis | None = None,
) -> _Windows:
    """The windows of ``window`` s of ``tests`` whose velocity keeps its sign with ``|v| >= v_min`` and where
    both muscles' forces by ``force_map`` exceed ``min_force`` (N) throughout (the plant clips a force at 0);
    with ``hysteresis`` the muscles' forces are the map's less their F_H along the measured path."""
    names: list[str] = []
    dv, i_net, i_basis, dur, vm, xm, pm, i_hyst = [], [], [], [], [], [], [], []
    vs: list[NDArray[np.float64]] = []
    ts: list[NDArray[np.float64]] = []
    for d in tests:
        v = d.velocity()
        c = np.array(list(force_map["fbar"]) + list(force_map["f"]), dtype=np.float64)
        reg_l, reg_r = force_regressors("l", d.x, d.p_l), force_regressors("r", d.x, d.p_r)
        f_l, f_r = reg_l @ c, reg_r @ c
        if hysteresis is not None:
            hy = hysteresis
            u_l, u_r = hy.units(d.x, d.p_l, d.p_r, hy.deflection)
            f_l, f_r, dh = f_l - hy.force * u_l, f_r - hy.force * u_r, u_l - u_r
            d_up, d_down = min(hy.deflection * (1 + 1e-4), DEFLECTION_RANGE[1]), hy.deflection * (1 - 1e-4)
            up, down = hy.units(d.x, d.p_l, d.p_r, d_up), hy.units(d.x, d.p_l, d.p_r, d_down)
            ddh = ((up[0] - up[1]) - (down[0] - down[1])) / (d_up - d_down)
        ok = (f_l > min_force) & (f_r > min_force)
        reg = reg_l - reg_r
        dt = float(np.median(np.diff(d.t)))
        w = max(int(round(window / dt)), 2)
        # windows of w intervals that share no sample: the velocity noise of a shared end sample would make
        # neighbouring residuals correlated (-1/2), and their covariance too large
        idx = np.arange(0, len(d.t) - w, w + 1)[:, None] + np.arange(w + 1)
        if not len(idx):
            continue
        vv, tt = v[idx], d.t[idx]
        keep = ok[idx].all(axis=1) & (np.abs(vv).min(axis=1) >= v_min) & (np.ptp(np.sign(vv), axis=1) == 0)
        vv, tt, idx = vv[keep], tt[keep], idx[keep]
        names += [d.name] * len(idx)
        dv.append(vv[:, -1] - vv[:, 0])
        basis = np.trapezoid(reg[idx], tt[:, :, None], axis=1)
        i_basis.append(basis)
        if hysteresis is None:
            i_net.append(basis @ c)
        else:
            # F_l - F_r less (F_H,l - F_H,r) = F_s (h_l - h_r): linear in the slip force
            by_force = -np.trapezoid(dh[idx], tt, axis=1)
            by_deflection = -hysteresis.force * np.trapezoid(ddh[idx], tt, axis=1)
            i_net.append(basis @ c + hysteresis.force * by_force)
            i_hyst.append(np.column_stack([by_force, by_deflection]))
        dur.append(tt[:, -1] - tt[:, 0])
        vm.append(vv.mean(axis=1))
        xm.append(d.x[idx].mean(axis=1))
        pm.append(0.5 * (d.p_l[idx] + d.p_r[idx]).mean(axis=1))
        vs += list(vv)
        ts += list(tt)

    def cat(parts: list[NDArray[np.float64]]) -> NDArray[np.float64]:
        return np.concatenate(parts) if parts else np.zeros(0)

    ib = np.concatenate(i_basis) if i_basis else np.zeros((0, 8))
    ih = np.concatenate(i_hyst) if i_hyst else np.zeros((0, 2))
    return _Windows(names, cat(dv), cat(i_net), ib, cat(dur), cat(vm), vs, ts, cat(xm), cat(pm), ih)


def _force_map(force_map: FitResult | dict[str, list[float]]) -> tuple[dict[str, list[float]], FitResult | None]:
    if isinstance(force_map, FitResult):
        return force_map_of(force_map), force_map
    return {"fbar": list(force_map["fbar"]), "f": list(force_map["f"])}, None


def fit_friction(
    datasets: Sequence[RigData],
    force_map: FitResult | dict[str, list[float]],
    mass: FitResult | float = 30.0,
    window: float = 0.05,
    v_min: float = 0.005,
    max_acceleration: float = 0.3,
    hysteresis: FitResult | Mapping[str, Any] | None = None,
) -> FitResult:
    """Fit Coulomb, static (breakaway) force, Stribeck velocity and viscous coefficient to the constant-velocity
    runs among ``datasets`` (purpose ``friction``), windows of ``window`` s with ``|v| >= v_min`` and mean
    acceleration below ``max_acceleration`` (m/s^2); the inertia uses ``mass`` (kg, or a mass fit), the muscle
    forces the ``hysteresis`` (a fit or ``{force, deflection, elements, reference_pressure}``) if given."""
    from scipy.optimize import least_squares

    tests = [d for d in datasets if d.purpose == "friction"]
    if not tests:
        raise InvalidInput("friction: no constant-velocity run among the experiments (purpose 'friction')")
    fm, fm_fit = _force_map(force_map)
    hy = _hysteresis(hysteresis)
    m = mass.value("mass") if isinstance(mass, FitResult) else float(mass)

    def windows(fmap: dict[str, list[float]]) -> _Windows:
        w = _windows(tests, fmap, window, v_min, hysteresis=hy)
        return w.subset(np.abs(w.dv / np.where(w.dur > 0, w.dur, 1.0)) <= max_acceleration)

    win = windows(fm)
    pos, neg = int(np.sum(win.v_mean > 0)), int(np.sum(win.v_mean < 0))
    speeds = np.abs(win.v_mean)
    if pos < 4 or neg < 4 or float(speeds.max()) < 3 * float(speeds.min()):
        raise InvalidInput(
            f"friction: the runs do not excite the friction ({pos} windows at +v, {neg} at -v, speeds "
            f"{speeds.min() if len(speeds) else 0:.3g}..{speeds.max() if len(speeds) else 0:.3g} m/s; needs +v/-v "
            "pairs at constant speeds spread over a factor 3 or more)"
        )
    require_points(len(win.dv), 4, "friction")

    def resid(th: NDArray[np.float64], w: _Windows = win, mm: float = m) -> NDArray[np.float64]:
        return (w.i_net - mm * w.dv - w.friction_integral(th)) / w.dur

    th0 = np.array([10.0, 15.0, 0.02, 30.0])
    res = least_squares(resid, th0, x_scale=np.array([10.0, 10.0, 0.01, 10.0]), bounds=(_LOWER, _UPPER), method="trf")
    th = res.x
    r = resid(th)
    cov = covariance(res.jac, r)
    deps_j, deps_c = [], []
    if fm_fit is not None:  # the residuals are linear in the force map (the window selection held)
        deps_j.append(win.i_basis / win.dur[:, None])
        deps_c.append(fm_fit.covariance)
    if isinstance(mass, FitResult):
        deps_j.append(jacobian(lambda mv: resid(th, win, float(mv[0])), np.array([m]), np.array([1e-3 * m])))
        deps_c.append(mass.covariance)
    if hy is not None and hy.fit is not None:  # linear in the slip force; the deflection's derivative by differences
        deps_j.append(win.i_hyst / win.dur[:, None])
        deps_c.append(hy.fit.covariance)
    if deps_j:
        cov = propagate(res.jac, cov, deps_j, deps_c)
    fit = FitResult(
        list(FRICTION_NAMES),
        th,
        cov,
        float(np.sqrt(np.mean(r**2))),
        "N",
        len(r),
        fixed={"mass": m},
        residuals=r,
        segments=win.runs(),
    )
    order = np.argsort(win.v_mean)
    fit.traces.append(
        Trace(
            "friction force against velocity (window means)",
            win.v_mean[order],
            ((win.i_net - m * win.dv) / win.dur)[order],
            (win.friction_integral(th) / win.dur)[order],
            "v_S (m/s)",
            "friction force (N)",
        )
    )
    return fit


def fit_mass(
    datasets: Sequence[RigData],
    force_map: FitResult | dict[str, list[float]],
    friction: FitResult | dict[str, float],
    window: float = 0.05,
    v_min: float = 0.005,
    min_acceleration: float = 1.0,
    hysteresis: FitResult | Mapping[str, Any] | None = None,
) -> FitResult:
    """Fit the carriage mass to the acceleration runs among ``datasets`` (purpose ``mass``): linear least
    squares of ``m (v1 - v0)`` on the integrated net force minus friction, windows of ``window`` s; the muscle
    forces less the ``hysteresis`` if given (as `fit_friction`)."""
    tests = [d for d in datasets if d.purpose == "mass"]
    if not tests:
        raise InvalidInput("mass: no acceleration run among the experiments (purpose 'mass')")
    fm, fm_fit = _force_map(force_map)
    fr_fit = friction if isinstance(friction, FitResult) else None
    th_f = friction.values if isinstance(friction, FitResult) else np.array([friction[k] for k in FRICTION_NAMES])
    hy = _hysteresis(hysteresis)
    win = _windows(tests, fm, window, v_min, hysteresis=hy)
    acc = np.abs(win.dv / win.dur) if len(win.dv) else np.zeros(1)
    if float(acc.max()) < min_acceleration:
        raise InvalidInput(
            f"mass: the runs do not excite the mass (largest mean acceleration over a window {acc.max():.3g} m/s^2; "
            f"needs {min_acceleration} m/s^2 or more)"
        )
    require_points(len(win.dv), 1, "mass")

    def solve(w: _Windows, thf: NDArray[np.float64]) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
        y = (w.i_net - w.friction_integral(thf)) / w.dur
        a = w.dv / w.dur
        m = float(a @ y / (a @ a))
        return m, y - m * a, -a[:, None]

    m, r, j = solve(win, th_f)
    cov = covariance(j, r)
    deps_j, deps_c = [], []
    if fm_fit is not None:  # the residuals are linear in the force map (the window selection held)
        deps_j.append(win.i_basis / win.dur[:, None])
        deps_c.append(fm_fit.covariance)
    if fr_fit is not None:

        def by_friction(thf: NDArray[np.float64]) -> NDArray[np.float64]:
            return (win.i_net - win.friction_integral(thf)) / win.dur - m * win.dv / win.dur

        deps_j.append(jacobian(by_friction, th_f, np.maximum(np.abs(th_f), 1e-6) * 1e-4))
        deps_c.append(fr_fit.covariance)
    if hy is not None and hy.fit is not None:
        deps_j.append(win.i_hyst / win.dur[:, None])
        deps_c.append(hy.fit.covariance)
    if deps_j:
        cov = propagate(j, cov, deps_j, deps_c)
    fit = FitResult(
        ["mass"], np.array([m]), cov, float(np.sqrt(np.mean(r**2))), "N", len(r), residuals=r, segments=win.runs()
    )
    a = win.dv / win.dur
    order = np.argsort(a)
    fit.traces.append(
        Trace(
            "m a against net force minus friction (window means)",
            a[order],
            (r + m * a)[order],
            (m * a)[order],
            "acceleration (m/s^2)",
            "force (N)",
        )
    )
    return fit


def motion_covariance(
    datasets: Sequence[RigData],
    force_map: FitResult,
    friction: FitResult,
    mass: FitResult,
    window: float = 0.05,
    v_min: float = 0.005,
    max_acceleration: float = 0.3,
    hysteresis: FitResult | None = None,
) -> NDArray[np.float64]:
    """The joint covariance (5 x 5: friction's four, then the mass) of `fit_friction` and `fit_mass` solved in
    turn to their common point, with the force map's uncertainty (and the ``hysteresis`` fit's, if given, as
    independent of the map's: ``C_h`` beside ``C_c`` below).

    The two fits are one estimator: the friction's normal equations ``A_f^T r_f(theta) = 0`` on the
    constant-velocity windows and the mass's ``A_m^T r_m(theta) = 0`` on the accelerating ones, both
    residuals depending on all of ``theta = (friction, mass)`` and on the force map ``c``. To first order
    ``G dtheta = -g - D dc`` with ``G`` the equations' Jacobian in ``theta`` and ``D`` in ``c``, so
    ``C_theta = G^-1 (S + D C_c D^T) G^-T`` with ``S`` the sandwich of each set of windows (independent data).
    Carrying each fit's standard error into the other instead would count the force map twice and miss that
    the two see its error with opposite signs.
    """
    f_tests = [d for d in datasets if d.purpose == "friction"]
    m_tests = [d for d in datasets if d.purpose == "mass"]
    c0 = np.asarray(force_map.values, dtype=np.float64)
    th0 = np.append(friction.values, mass.value("mass"))

    def fmap(c: NDArray[np.float64]) -> dict[str, list[float]]:
        return {"fbar": list(c[:4]), "f": list(c[4:])}

    hy = _hysteresis(hysteresis)

    def win_f(c: NDArray[np.float64]) -> _Windows:
        w = _windows(f_tests, fmap(c), window, v_min, hysteresis=hy)
        return w.subset(np.abs(w.dv / np.where(w.dur > 0, w.dur, 1.0)) <= max_acceleration)

    wf0, wm0 = win_f(c0), _windows(m_tests, fmap(c0), window, v_min, hysteresis=hy)

    def resid(th: NDArray[np.float64], wf: _Windows, wm: _Windows) -> NDArray[np.float64]:
        rf = (wf.i_net - th[4] * wf.dv - wf.friction_integral(th[:4])) / wf.dur
        rm = (wm.i_net - wm.friction_integral(th[:4]) - th[4] * wm.dv) / wm.dur
        return np.concatenate([rf, rm])

    nf = len(wf0.dv)
    r = resid(th0, wf0, wm0)
    j = jacobian(lambda th: resid(th, wf0, wm0), th0, np.maximum(np.abs(th0), 1e-6) * 1e-4)
    # the residuals are linear in the force map (the window selection held)
    jc = np.vstack([wf0.i_basis / wf0.dur[:, None], wm0.i_basis / wm0.dur[:, None]])
    a = np.zeros_like(j)  # the directions of the two fits' normal equations
    a[:nf, :4] = j[:nf, :4]
    a[nf:, 4] = j[nf:, 4]
    g = a.T @ j
    ar = a * r[:, None]
    s = np.zeros((5, 5))
    for rows, k in ((slice(0, nf), 4), (slice(nf, None), 1)):
        n = len(r[rows])
        s += ar[rows].T @ ar[rows] * (n / max(n - k, 1))
    d = a.T @ jc
    dep = d @ force_map.covariance @ d.T
    if hysteresis is not None:
        dh = a.T @ np.vstack([wf0.i_hyst / wf0.dur[:, None], wm0.i_hyst / wm0.dur[:, None]])
        dep = dep + dh @ hysteresis.covariance @ dh.T
    g_inv = np.linalg.pinv(g)
    return g_inv @ (s + dep) @ g_inv.T
