"""`fit_hysteresis`: the muscles' force hysteresis, the plant's Maxwell-slip model (``plant.hysteresis``,
docs/effects.md), from hysteresis tests: a filled muscle on the force bench, its valve closed, the carriage
driven through contraction reversals of several amplitudes, the load cell reading its tension.

The tension is ``F = Fbar(dl) p - f(dl) - F_H`` with ``F_H = F_s h(dl, p; delta)``: ``h`` is the plant's
model with a slip force of 1 N (the Rust kernel, `_model.hysteresis`, relaxed at the run's start and moved
along its contraction path at its measured gauge pressures), N elements and the reference pressure fixed.
``F_H`` is linear in the slip force ``F_s`` for a fixed deflection ``delta``: the fit is a variable
projection, ``F_s`` by linear least squares inside, ``delta`` by a one-dimensional search outside (a log grid
over 0.1..100 mm, then Brent's method between the grid's neighbours of the best point).

The force map is not fitted here: it is the static force tests' (`fit_force_map`), whose carriage is held, so
that no element moves there and ``F_H = 0`` (each test starts with the muscle relaxed); its covariance is
carried into the standard errors (`propagate`). The slip force is half the distance between the two
branches of a loop at the same contraction and pressure, where the map cancels, so the map's uncertainty
adds little. The samples used are those of the motion (from the sample before the carriage first moves) where
the muscle clearly pulls (``min_force``, by the fitted model: the plant clips a muscle's force at 0).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import schema
from ..errors import InvalidInput
from ..scenario import Scenario
from . import _model
from .fit_force import _neighbours, fit_force_map, force_regressors
from .fit_result import FitResult, Trace, covariance, propagate, require_points
from .programs import experiments
from .rigdata import RigData
from .virtual_rig import virtual_rig

__all__ = [
    "fit_hysteresis",
    "fit_hysteresis_of",
    "hysteresis_of",
    "HYSTERESIS_NAMES",
    "ELEMENTS",
    "REFERENCE_PRESSURE",
    "DEFLECTION_RANGE",
    "MIN_REVERSALS",
    "REVERSAL_STEP",
]

HYSTERESIS_NAMES = ["force", "deflection"]
_DEFAULTS = schema.defaults("plant.hysteresis")
#: The plant's default element count N and reference pressure p_ref (Pa, gauge), the fit's by default.
ELEMENTS = int(_DEFAULTS["elements"])
REFERENCE_PRESSURE = float(_DEFAULTS["reference_pressure"])
_ELEMENTS_RANGE = schema.key("plant.hysteresis.elements")["range"]
_PREF_MAX = float(schema.key("plant.hysteresis.reference_pressure")["range"][2])
#: The deflection's search range, m: from 0.1 mm to the schema's largest.
DEFLECTION_RANGE = (1e-4, float(schema.key("plant.hysteresis.deflection")["range"][2]))
#: The fewest contraction reversals all the tests together must hold.
MIN_REVERSALS = 4
#: A reversal: the contraction turning back by at least this, m.
REVERSAL_STEP = 5e-5
_MIN_GAUGE = 2e4


def hysteresis_of(fit: FitResult) -> dict[str, Any]:
    """``{force, deflection, elements, reference_pressure}`` of a hysteresis fit: the table of
    ``plant.hysteresis`` or ``controller.model.hysteresis`` (a negative slip force, the fit of a rig without
    hysteresis, as 0)."""
    return {
        "force": max(fit.value("force"), 0.0),
        "deflection": fit.value("deflection"),
        "elements": int(fit.fixed["elements"]),
        "reference_pressure": float(fit.fixed["reference_pressure"]),
    }


def _reversals(dl: NDArray[np.float64], step: float = REVERSAL_STEP) -> int:
    """How often the path ``dl`` turns back by ``step`` or more."""
    ext, direction, n = float(dl[0]), 0, 0
    for v in dl.tolist():
        if direction == 0:
            if abs(v - ext) >= step:
                direction, ext = (1 if v > ext else -1), v
        elif (v - ext) * direction > 0:
            ext = v
        elif (ext - v) * direction >= step:
            direction, ext, n = -direction, v, n + 1
    return n


@dataclass
class _Run:
    """A hysteresis test's motion: from the sample before the carriage first moves."""

    name: str
    side: str
    x: NDArray[np.float64]
    dl: NDArray[np.float64]
    p: NDArray[np.float64]
    y: NDArray[np.float64]
    reversals: int

    @property
    def p_gauge(self) -> NDArray[np.float64]:
        return self.p - _model.P_ATM


def _run(d: RigData) -> _Run:
    where = f"experiment {d.name!r}"
    side = d.muscle or "l"
    x = d.x_held if d.x_held is not None else d.x
    p = d.p_l if side == "l" else d.p_r
    assert d.force is not None  # RigData checks a hysteresis test's columns
    cols = {"x_held" if d.x_held is not None else "x": x, f"p_{side}": p, "force": d.force}
    for c, a in cols.items():
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise InvalidInput(f"{where}: column {c}: {a[bad[0]]} at row {int(bad[0])} (every value must be finite)")
    dl = x if side == "l" else _model.DL_MAX - x
    moving = np.flatnonzero(np.abs(dl - dl[0]) > 1e-9)
    k0 = max(int(moving[0]) - 1, 0) if moving.size else len(dl)
    run = _Run(d.name, side, x[k0:], dl[k0:], p[k0:], d.force[k0:], 0)
    if not moving.size:
        return run
    top = float(np.max(run.p_gauge))
    if top < _MIN_GAUGE:
        raise InvalidInput(
            f"{where}: the muscle is vented while the carriage moves (gauge pressure at most {top / 1e5:.3g} bar): "
            "F_H scales with the gauge pressure; a hysteresis test fills the muscle before it moves"
        )
    run.reversals = _reversals(dl[k0:])
    return run


def _force_map(
    datasets: Sequence[RigData], force_map: FitResult | Mapping[str, Sequence[float]] | None
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """The map's coefficients ``[fbar0..3, f0..3]`` and their covariance (None: taken as exact)."""
    if force_map is None:
        force_map = fit_force_map(datasets)
    if isinstance(force_map, FitResult):
        coef, cov = np.asarray(force_map.values, dtype=np.float64), force_map.covariance
    else:
        coef, cov = np.array([*force_map["fbar"], *force_map["f"]], dtype=np.float64), None
    if coef.shape != (8,) or not np.all(np.isfinite(coef)):
        raise InvalidInput("force_map: fbar and f must be 4 finite coefficients each (a force-map fit or {fbar, f})")
    return coef, cov


def _search(cost: Callable[[float], float], lo: float, hi: float, n: int = 0) -> float:
    """The minimiser of ``cost`` over ``[lo, hi]``: Brent's method between the neighbours of the best point of an
    ``n``-point log grid (``n = 0``: over the whole interval)."""
    from scipy.optimize import minimize_scalar

    best, a, b = None, lo, hi
    if n:
        grid = np.geomspace(lo, hi, n)
        vals = [cost(float(g)) for g in grid]
        i = int(np.argmin(vals))
        best = (vals[i], float(grid[i]))
        a, b = float(grid[max(i - 1, 0)]), float(grid[min(i + 1, n - 1)])
    res = minimize_scalar(cost, bounds=(a, b), method="bounded", options={"xatol": 1e-6 * a})
    if best is not None and best[0] < float(res.fun):
        return best[1]
    return float(res.x)


def fit_hysteresis(
    datasets: Sequence[RigData],
    elements: int = ELEMENTS,
    reference_pressure: float = REFERENCE_PRESSURE,
    force_map: FitResult | Mapping[str, Sequence[float]] | None = None,
    min_force: float = 10.0,
) -> FitResult:
    """Fit the slip force ``force`` (F_s, N, at ``reference_pressure``) and the deflection ``deflection``
    (delta, m) of the muscles' Maxwell-slip hysteresis with ``elements`` elements to the hysteresis tests
    (purpose ``hysteresis``) among ``datasets``.

    The force map is ``force_map``: a force-map fit (its covariance carried into the standard errors), fixed
    coefficients ``{fbar, f}``, or None: fitted to the force tests among ``datasets`` (`fit_force_map`).
    Samples count where the muscle pulls by at least ``min_force`` (N). The tests together must hold
    `MIN_REVERSALS` contraction reversals or more. `hysteresis_of` gives the scenario table of the result.
    """
    lo_n, hi_n = int(_ELEMENTS_RANGE[0]), int(_ELEMENTS_RANGE[2])
    if isinstance(elements, bool) or not isinstance(elements, int | np.integer) or not lo_n <= elements <= hi_n:
        raise InvalidInput(f"elements: must be an integer in {lo_n}..{hi_n}, got {elements!r}")
    p_ref = float(reference_pressure)
    if not 0.0 < p_ref <= _PREF_MAX:
        raise InvalidInput(
            f"reference_pressure: must be within (0, {_PREF_MAX:g}] Pa (gauge), got {reference_pressure}"
        )
    if not np.isfinite(min_force):
        raise InvalidInput(f"min_force: must be finite, got {min_force}")
    n_el = int(elements)
    tests = [d for d in datasets if d.purpose == "hysteresis"]
    if not tests:
        raise InvalidInput("hysteresis: no hysteresis test among the experiments (purpose 'hysteresis')")
    runs = [_run(d) for d in tests]
    total = sum(r.reversals for r in runs)
    if total == 0:
        raise InvalidInput(
            f"hysteresis: no contraction reversal in the hysteresis tests ({', '.join(r.name for r in runs)}): "
            f"they must move the contraction back and forth (a reversal turns back by {REVERSAL_STEP * 1e3:g} mm "
            "or more)"
        )
    if total < MIN_REVERSALS:
        raise InvalidInput(
            f"hysteresis: {total} contraction reversals in all the hysteresis tests, at least {MIN_REVERSALS} needed "
            "(reversals at several amplitudes, small and large, separate the slip force from the deflection)"
        )
    runs = [r for r in runs if len(r.dl) > 1]
    coef, cov_map = _force_map(datasets, force_map)
    fmap = [_model.force(coef[:4], coef[4:], r.side, r.x, r.p) for r in runs]
    # the map at the neighbours' pressure, without the sample's own noise: what selects the samples
    fmap_sel = [_model.force(coef[:4], coef[4:], r.side, r.x, _neighbours(r.p)) for r in runs]
    e = np.concatenate([r.y - f for r, f in zip(runs, fmap, strict=True)])
    lens = [len(r.y) for r in runs]

    def unit(delta: float) -> NDArray[np.float64]:
        return np.concatenate([_model.hysteresis(1.0, delta, n_el, p_ref, r.dl, r.p_gauge) for r in runs])

    def slip(h: NDArray[np.float64], use: NDArray[np.bool_]) -> float:
        hh = float(h[use] @ h[use])
        return -float(h[use] @ e[use]) / hh if hh > 0 else 0.0

    def cost(delta: float, use: NDArray[np.bool_]) -> float:
        h = unit(delta)
        r = e[use] + slip(h, use) * h[use]
        return float(r @ r)

    use = np.concatenate([r.y for r in runs]) >= min_force
    require_points(int(use.sum()), 2, "hysteresis")
    lo, hi = DEFLECTION_RANGE
    delta = _search(lambda d: cost(d, use), lo, hi, 16)
    # then select on the fitted model, not on the noisy readings (no truncation bias), and fit again
    h = unit(delta)
    use = np.concatenate(fmap_sel) - slip(h, use) * h >= min_force
    require_points(int(use.sum()), 2, "hysteresis")
    delta = _search(lambda d: cost(d, use), max(lo, delta / 1.2), min(hi, delta * 1.2))
    h = unit(delta)
    fs = slip(h, use)
    step = 1e-4 * delta
    up, down = min(delta + step, hi), max(delta - step, lo)
    dh = (unit(up) - unit(down)) / (up - down)
    r = e[use] + fs * h[use]
    jac = np.column_stack([h[use], fs * dh[use]])
    cov = covariance(jac, r)
    if cov_map is not None:
        x_map = np.vstack([force_regressors(run.side, run.x, run.p) for run in runs])[use]
        cov = propagate(jac, cov, [-x_map], [cov_map])
    fit = FitResult(
        names=list(HYSTERESIS_NAMES),
        values=np.array([fs, delta]),
        covariance=cov,
        rms=float(np.sqrt(np.mean(r**2))),
        unit="N",
        n_points=int(use.sum()),
        residuals=r,
        segments=[int(u.sum()) for u in np.split(use, np.cumsum(lens)[:-1])],
        fixed={"elements": float(n_el), "reference_pressure": p_ref},
    )
    off = 0
    for run, f, n in zip(runs, fmap, lens, strict=True):
        model = fs * h[off : off + n]
        fit.traces.append(
            Trace(run.name, run.dl * 1e3, f - run.y, model, "contraction (mm)", "hysteresis force F_H (N)")
        )
        off += n
    return fit


def fit_hysteresis_of(
    scenario: Scenario | str | Mapping[str, Any] | None,
    seed: int = 0,
    elements: int = ELEMENTS,
    reference_pressure: float = REFERENCE_PRESSURE,
) -> dict[str, Any]:
    """The hysteresis of ``scenario``'s plant identified on its virtual rig: the force tests and hysteresis
    tests of `experiments` recorded through its measurement chain (noise seeded by ``seed``), the force map
    and then the hysteresis fitted (`fit_hysteresis`); returns ``{force, deflection, elements,
    reference_pressure}``, the table of ``[controller.model] hysteresis`` (for a plant without hysteresis a force
    near 0, negative ones as 0, and a deflection the tests do not determine). The standard errors:
    `fit_hysteresis` on ``virtual_rig(scenario, programs, seed)`` with the same programs."""
    progs = [p for p in experiments() if p.purpose in ("force_map", "hysteresis")]
    data = virtual_rig(scenario, progs, seed=seed)
    return hysteresis_of(fit_hysteresis(data, elements, reference_pressure))
