"""`fit_valve`: the ISO 6358 valve (sonic conductance C, critical ratio b), its spool time constant and the
supply pressure, from fill and vent pressure traces with the carriage held.

Nonlinear least squares (scipy) on the Rust pressure model (3): each trace is simulated from its measured
start with the recorded commands and compared with the measured pressure. The muscle volume comes from
the volume fit before (fill tests alone give only C / V); its uncertainty is carried into the standard errors.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidInput
from . import _model
from .fit_result import FitResult, Trace, covariance, jacobian, propagate, require_points
from .fit_volume import volume_map_of
from .rigdata import RigData

__all__ = ["fit_valve", "valve_of", "VALVE_NAMES"]

VALVE_NAMES = ["sonic_conductance", "critical_ratio", "time_constant", "supply_pressure"]
_SCALE = np.array([1e-8, 0.1, 1e-3, 1e5])
_LOWER = np.array([1e-11, 0.01, 1e-4, 1.2e5])
_UPPER = np.array([1e-5, 0.95, 0.2, 2e6])


def valve_of(fit: FitResult) -> tuple[dict[str, float], float]:
    """``({sonic_conductance, critical_ratio, time_constant}, supply_pressure)`` of a valve fit."""
    d = fit.as_dict()
    sp = d.pop("supply_pressure")
    return d, sp


class _Trace:
    def __init__(self, d: RigData) -> None:
        self.name = d.name
        dt = np.diff(d.t)
        self.dt = float(np.median(dt))
        if np.max(np.abs(dt - self.dt)) > 0.01 * self.dt:
            raise InvalidInput(f"experiment {d.name!r}: column t: a valve test needs a uniform sample interval")
        self.x = float(np.median(d.x_held if d.x_held is not None else d.x))
        self.cmds = np.column_stack([d.s_l, d.s_r])[:-1]
        self.p = np.column_stack([d.p_l, d.p_r])
        self.t = d.t
        self.sides = [k for k in (0, 1) if np.any(self.cmds[:, k] != 0.0)]
        if not self.sides or float(np.max(np.abs(self.cmds))) < 0.05:
            raise InvalidInput(f"experiment {d.name!r}: does not excite the valve (no command opens it by 5 % or more)")
        for k in self.sides:
            if float(np.ptp(self.p[:, k])) < 0.5e5:
                raise InvalidInput(
                    f"experiment {d.name!r}: does not excite the valve (pressure of muscle {'lr'[k]} changes by "
                    f"{np.ptp(self.p[:, k]) / 1e5:.3g} bar; needs 0.5 bar or more)"
                )
        quiet = np.flatnonzero(np.any(self.cmds != 0.0, axis=1))
        n0 = int(quiet[0]) if quiet.size else 1
        self.p0 = (float(np.mean(self.p[: max(n0, 1), 0])), float(np.mean(self.p[: max(n0, 1), 1])))

    def simulate(
        self, vol: dict[str, Any], th: NDArray[np.float64], p0: float, n: float, temp: float
    ) -> NDArray[np.float64]:
        """The pressures from the start pressure ``p0`` of the tested muscle (the other at its measured mean)."""
        valve = {"sonic_conductance": th[0], "critical_ratio": th[1], "time_constant": th[2]}
        start = (p0, self.p0[1]) if self.sides[0] == 0 else (self.p0[0], p0)
        return _model.held_pressures(vol, valve, th[3], self.x, self.dt, self.cmds, start, n, temp)


#: The coarse grid `start_guess` scans: sonic conductances (m^3/(s Pa)) and spool time constants (s).
_C_GRID = np.geomspace(1e-9, 1e-6, 16)
_TAU_GRID = (1e-3, 1e-2)
#: The critical ratio the fit starts from: the middle of its physical range, not any valve's value.
_B_START = 0.5


def start_guess(
    tests: Sequence[_Trace], vol: dict[str, Any], p0s: NDArray[np.float64], n: float, temp: float
) -> NDArray[np.float64]:
    """Where the fit starts, from the data alone: the supply pressure just above the highest measured pressure,
    the critical ratio at `_B_START`, and the sonic conductance and time constant of the coarse grid
    (`_C_GRID` x `_TAU_GRID`) whose simulated traces fit the measured ones best."""
    p_sup = max(max(float(tr.p.max()) for tr in tests) + 5e3, 1.5e5)
    best, th_best = np.inf, np.array([_C_GRID[0], _B_START, _TAU_GRID[0], p_sup])
    for c in _C_GRID:
        for tau in _TAU_GRID:
            th = np.array([c, _B_START, tau, p_sup])
            sse = 0.0
            for tr, p0 in zip(tests, p0s, strict=True):
                sim = tr.simulate(vol, th, float(p0), n, temp)
                sse += sum(float(np.sum((sim[:, k] - tr.p[:, k]) ** 2)) for k in tr.sides)
            if sse < best:
                best, th_best = sse, th
    return np.clip(th_best, _LOWER * 1.01, _UPPER * 0.99)


def fit_valve(
    datasets: Sequence[RigData],
    volume: FitResult | dict[str, Any],
    polytropic_exponent: float = _model.PRESETS["polytropic_exponent"],
    temperature: float = _model.PRESETS["temperature"],
) -> FitResult:
    """Fit C, b, the spool time constant and the supply pressure to the valve tests among ``datasets``.

    ``volume`` is the volume fit (its uncertainty then enters the standard errors) or a ``{a, b0, b1}`` map.
    """
    from scipy.optimize import least_squares

    tests = [_Trace(d) for d in datasets if d.purpose == "valve"]
    for tr in tests:
        if len(tr.sides) != 1:
            raise InvalidInput(f"experiment {tr.name!r}: a valve test commands one muscle at a time (both commanded)")
    if not tests:
        raise InvalidInput("valve: no fill or vent test among the experiments (purpose 'valve')")
    vol_fit = volume if isinstance(volume, FitResult) else None
    vol = volume_map_of(volume) if isinstance(volume, FitResult) else dict(volume)
    n_pts = sum(len(tr.t) * len(tr.sides) for tr in tests)
    require_points(n_pts, 4, "valve")

    # parameters: C, b, tau, supply pressure, then the start pressure of each test (a nuisance parameter:
    # its uncertainty enters the others' standard errors)
    def residuals(th: NDArray[np.float64], vmap: dict[str, Any] = vol) -> NDArray[np.float64]:
        out = []
        for i, tr in enumerate(tests):
            try:
                sim = tr.simulate(vmap, th, th[4 + i], polytropic_exponent, temperature)
            except Exception:  # a trial far outside the physical range: a large residual, not a crash
                return np.full(n_pts, 1e7)
            out += [sim[:, k] - tr.p[:, k] for k in tr.sides]
        return np.concatenate(out)

    p0s = np.array([tr.p0[tr.sides[0]] for tr in tests])
    th0 = start_guess(tests, vol, p0s, polytropic_exponent, temperature)
    k = len(tests)
    lower = np.concatenate([_LOWER, np.full(k, 2e4)])
    upper = np.concatenate([_UPPER, np.full(k, 2e6)])
    scale = np.concatenate([_SCALE, np.full(k, 1e3)])
    res = least_squares(
        residuals, np.concatenate([th0, p0s]), x_scale=scale, bounds=(lower, upper), diff_step=1e-6, method="trf"
    )
    th_all = res.x
    r = residuals(th_all)
    j = res.jac
    cov = covariance(j, r)
    if vol_fit is not None:

        def by_volume(phi: NDArray[np.float64]) -> NDArray[np.float64]:
            vm = {"a": list(phi[:4]), "b0": vol["b0"], "b1": phi[4]}
            return residuals(th_all, vm)

        phi = vol_fit.values
        jp = jacobian(by_volume, phi, np.maximum(np.abs(phi), 1e-12) * 1e-4)
        cov = propagate(j, cov, [jp], [vol_fit.covariance])
    fit = FitResult(
        names=list(VALVE_NAMES),
        values=th_all[:4],
        covariance=cov[:4, :4],
        rms=float(np.sqrt(np.mean(r**2))),
        unit="Pa",
        n_points=n_pts,
        fixed={"polytropic_exponent": float(polytropic_exponent), "temperature": float(temperature)},
        residuals=r,
        segments=[len(tr.t) for tr in tests for _ in tr.sides],
    )
    _add_traces(fit, tests, r)
    return fit


def _add_traces(fit: FitResult, tests: list[_Trace], r: NDArray[np.float64]) -> None:
    """One trace per test and commanded muscle: measured pressure and the model's (data plus residual ``r``)."""
    off = 0
    for tr in tests:
        for k in tr.sides:
            m = len(tr.t)
            data = tr.p[:, k]
            fit.traces.append(
                Trace(
                    f"{tr.name} ({'lr'[k]})",
                    tr.t,
                    data / 1e5,
                    (data + r[off : off + m]) / 1e5,
                    "t (s)",
                    "pressure (bar)",
                )
            )
            off += m
