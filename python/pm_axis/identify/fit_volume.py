"""`fit_volume_map`: the volume characteristic (2), V = A(dl) (b0 + b1 p) with cubic A, from closed-valve motions.

With both valves closed the pressure dynamics (3) keep ``p V^n`` constant along any motion, so a motion gives
only volume ratios: ``ln p + n ln V(dl, p) = const`` per closed-valve segment and muscle. The fit finds the
shape ``A(dl) / a0`` and ``b1`` (nonlinear least squares, each segment's constant eliminated), with ``n`` and
``b0`` fixed at their nominal values (``(k A, b0 / k, b1 / k)`` give the same volume); the scale ``a0`` comes
from one volume the user states: the muscle's volume at one contraction (a datasheet or geometry value).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidInput
from . import _model
from .fit_result import FitResult, Trace, covariance, jacobian, require_points
from .rigdata import RigData

__all__ = ["fit_volume_map", "volume_map_of", "DATASHEET_VOLUME", "VOLUME_NAMES"]

VOLUME_NAMES = ["a0", "a1", "a2", "a3", "b1"]
_NOM = _model.plant_volume_map("nominal")
#: The datasheet muscle's volume at contraction 0 and atmospheric pressure: (contraction m, volume m^3, Pa).
DATASHEET_VOLUME: tuple[float, float, float] = (
    0.0,
    float(_model.volume(_NOM["a"], _NOM["b0"], _NOM["b1"], "l", [0.0], [_model.P_ATM])[0]),
    _model.P_ATM,
)
_B1_UNIT = 1e-5  # b1 is fitted per bar


def volume_map_of(fit: FitResult) -> dict[str, object]:
    """``{a, b0, b1}`` of a volume-map fit."""
    v = fit.values
    return {"a": [float(c) for c in v[:4]], "b0": float(fit.fixed["b0"]), "b1": float(v[4])}


def _segments(d: RigData, settle: float, min_span: float) -> list[tuple[str, NDArray[np.int64]]]:
    """(side, sample indices) of each closed-valve run with enough motion, spools settled for ``settle`` s."""
    closed = (d.s_l == 0.0) & (d.s_r == 0.0)
    # a sample counts once the valves have been closed for `settle` seconds
    last_open = np.maximum.accumulate(np.where(~closed, d.t, -np.inf))
    ok = closed & (d.t - last_open >= settle)
    out = []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(np.int8), [0]])))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        idx = np.arange(a, b)
        x = d.x[idx]
        if len(idx) > 10 and float(np.ptp(x)) >= min_span:
            out += [("l", idx), ("r", idx)]
    return out


#: A closed-valve motion of one muscle: side ("l" or "r"), positions, that muscle's pressures, experiment.
_Segment = tuple[str, NDArray[np.float64], NDArray[np.float64], str]


def _reference(reference_volume: tuple[float, ...]) -> tuple[float, float, float]:
    """``(contraction, volume, pressure)`` of ``reference_volume``, checked (pressure atmospheric if not given)."""
    if len(reference_volume) not in (2, 3):
        raise InvalidInput("reference_volume: must be (contraction, volume) or (contraction, volume, pressure)")
    dl_ref, v_ref = float(reference_volume[0]), float(reference_volume[1])
    p_ref = float(reference_volume[2]) if len(reference_volume) == 3 else _model.P_ATM
    if not (0.0 <= dl_ref <= _model.DL_MAX and 1e-6 < v_ref < 1e-1 and 2e4 < p_ref < 2e6):
        raise InvalidInput(
            f"reference_volume: ({dl_ref}, {v_ref}, {p_ref}) must be a contraction in m within the stroke, a volume in "
            "m^3 (1e-6..1e-1) and an absolute pressure in Pa"
        )
    return dl_ref, v_ref, p_ref


def _closed_valve_segments(tests: Sequence[RigData], settle: float, min_span: float) -> list[_Segment]:
    """Every closed-valve motion of both muscles in ``tests``; each test must have one, and together they
    must span pressure levels 1.5 bar apart."""
    segs: list[_Segment] = []
    for d in tests:
        found = _segments(d, settle, min_span)
        if not found:
            raise InvalidInput(
                f"experiment {d.name!r}: does not excite the volume map (no closed-valve motion of {min_span} m or "
                "more with both valve commands 0)"
            )
        for side, idx in found:
            segs.append((side, d.x[idx], (d.p_l if side == "l" else d.p_r)[idx], d.name))
    p_all = np.concatenate([s[2] for s in segs])
    if float(np.ptp(p_all)) < 1.5e5:
        raise InvalidInput(
            f"volume_map: the closed-valve motions span {np.ptp(p_all) / 1e5:.3g} bar; b1 needs motions at different "
            "pressure levels (1.5 bar or more apart)"
        )
    return segs


def _add_traces(fit: FitResult, segs: list[_Segment], r: NDArray[np.float64]) -> None:
    """One trace per segment: measured pressure and the model's (data minus residual ``r``) against x_S."""
    off = 0
    for side, x, p, name in segs:
        k = len(x)
        fit.traces.append(
            Trace(f"{name} ({side})", x, p / 1e5, (p - r[off : off + k]) / 1e5, "x_S (m)", "pressure (bar)")
        )
        off += k


def fit_volume_map(
    datasets: Sequence[RigData],
    reference_volume: tuple[float, ...] = DATASHEET_VOLUME,
    polytropic_exponent: float = _model.PRESETS["polytropic_exponent"],
    b0: float = _NOM["b0"],
    settle: float = 0.05,
    min_span: float = 0.05,
) -> FitResult:
    """Fit the volume map (2) to the closed-valve motions among ``datasets`` (purpose ``volume_map``).

    ``reference_volume`` is ``(contraction m, volume m^3)`` or ``(contraction, volume, pressure Pa)``: the
    muscle's volume at one contraction (at atmospheric pressure unless a pressure is given). Returns
    ``a0..a3, b1`` (b0 fixed).
    """
    tests = [d for d in datasets if d.purpose == "volume_map"]
    if not tests:
        raise InvalidInput("volume_map: no closed-valve motion among the experiments (purpose 'volume_map')")
    dl_ref, v_ref, p_ref = _reference(reference_volume)
    segs = _closed_valve_segments(tests, settle, min_span)
    n = float(polytropic_exponent)
    n_pts = sum(len(s[1]) for s in segs)
    require_points(n_pts - len(segs), 4, "volume_map")

    def residuals(th: NDArray[np.float64]) -> NDArray[np.float64]:
        a = [1.0, th[0], th[1], th[2]]
        b1 = th[3] * _B1_UNIT
        out = []
        for side, x, p, _ in segs:
            vol = _model.volume(a, b0, b1, side, x, p)
            if np.any(vol <= 0):
                return np.full(n_pts, 1e9)
            g = np.log(p) + n * np.log(vol)
            # dg/dp by a central difference of the kernel: residuals in Pa with a variance that does not
            # depend on the parameters (weighting by p alone biases b1 low by the noise it amplifies).
            h = 1e-4 * p
            dlnv = np.log(_model.volume(a, b0, b1, side, x, p + h) / _model.volume(a, b0, b1, side, x, p - h)) / (2 * h)
            out.append((g - g.mean()) / (1.0 / p + n * dlnv))
        return np.concatenate(out)

    from scipy.optimize import least_squares

    a_nom = np.asarray(_NOM["a"])
    th0 = np.array([*(a_nom[1:] / a_nom[0]), _NOM["b1"] / _B1_UNIT])
    res = least_squares(residuals, th0, x_scale=np.array([1.0, 1.0, 1.0, 0.01]), method="trf")
    th = res.x
    r = residuals(th)
    cov_th = covariance(res.jac, r)

    def physical(t: NDArray[np.float64]) -> NDArray[np.float64]:
        shape = [1.0, t[0], t[1], t[2]]
        b1 = t[3] * _B1_UNIT
        a0 = v_ref / _model.volume(shape, b0, b1, "l", [dl_ref], [p_ref])[0]
        return np.array([a0, a0 * t[0], a0 * t[1], a0 * t[2], b1])

    jac = jacobian(physical, th, np.maximum(np.abs(th), 1e-3) * 1e-6)
    fit = FitResult(
        names=list(VOLUME_NAMES),
        values=physical(th),
        covariance=jac @ cov_th @ jac.T,
        rms=float(np.sqrt(np.mean(r**2))),
        unit="Pa",
        n_points=n_pts,
        fixed={"b0": float(b0), "polytropic_exponent": n},
        residuals=r,
        segments=[len(s[1]) for s in segs],
    )
    _add_traces(fit, segs, r)
    return fit
