"""The test programs of a rig identification, as data (`experiments`).

A `Program` is one of three kinds:

- ``valve``: valve commands over time with the carriage held (``x_held`` constant): fill and vent steps;
- ``bench``: a drive bench prescribes the carriage position ``x_held(t)`` while valve commands run; a load
  cell in series with the muscle under test reads its tension (force tests at a held contraction, hysteresis
  tests moving the contraction back and forth), or nothing is measured but the pressures (closed-valve
  motions for the volume map);
- ``closed_loop``: a reference run ``(x_ref, v_ref, a_ref, p_mean_ref)`` for the existing cascade controller.

Valve and bench programs start with both muscles vented (atmospheric pressure), spools closed, the
carriage at rest at ``x_held[0]``; closed-loop programs start at the controller's start state.
Commands are applied from their sample to the next (zero-order hold) on a uniform grid.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .. import _core
from ..errors import InvalidInput
from ..trajectory import X_RANGE
from ._model import DL_MAX
from .rigdata import PURPOSES, read_table, write_table

__all__ = ["Program", "experiments", "KINDS", "HYSTERESIS_AMPLITUDES"]

KINDS = ("valve", "bench", "closed_loop")
_COLUMNS = {"valve": ("s_l", "s_r", "x_held"), "bench": ("s_l", "s_r", "x_held"),
            "closed_loop": ("x_ref", "v_ref", "a_ref", "p_mean_ref")}  # fmt: skip


@dataclass
class Program:
    """One test program: its kind, the fit it serves, a time grid and its input columns."""

    name: str
    purpose: str
    kind: str
    t: NDArray[np.float64]
    columns: dict[str, NDArray[np.float64]]
    muscle: str | None = None
    meta: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        where = f"program {self.name!r}"
        if self.kind not in KINDS:
            raise InvalidInput(f"{where}: kind must be one of {', '.join(KINDS)}, got {self.kind!r}")
        if self.purpose not in PURPOSES:
            raise InvalidInput(f"{where}: purpose must be one of {', '.join(PURPOSES)}, got {self.purpose!r}")
        self.t = np.ascontiguousarray(self.t, dtype=np.float64)
        for c in _COLUMNS[self.kind]:
            if c not in self.columns:
                raise InvalidInput(f"{where}: column {c}: missing")
            a = np.ascontiguousarray(self.columns[c], dtype=np.float64)
            if a.shape != self.t.shape or not np.all(np.isfinite(a)):
                raise InvalidInput(f"{where}: column {c}: must be finite and as long as t")
            self.columns[c] = a
        dt = np.diff(self.t)
        if len(self.t) < 2 or not np.allclose(dt, dt[0], rtol=1e-6, atol=0.0) or dt[0] <= 0:
            raise InvalidInput(f"{where}: column t: must be a uniform, increasing grid")

    @property
    def dt(self) -> float:
        """Sample interval, s."""
        return float(self.t[1] - self.t[0])

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def to_csv(self, path: str | Path) -> None:
        """Write the program as CSV (``# key: value`` metadata, header, rows), the format of `RigData`."""
        meta = {"name": self.name, "purpose": self.purpose, "kind": self.kind, **self.meta}
        if self.muscle is not None:
            meta["muscle"] = self.muscle
        write_table(path, meta, {"t": self.t, **self.columns})

    @classmethod
    def from_csv(cls, path: str | Path) -> Program:
        """Read a program written by `to_csv`."""
        p = Path(path)
        meta, cols = read_table(p)
        try:
            name, purpose, kind = meta.pop("name", p.stem), meta.pop("purpose"), meta.pop("kind")
        except KeyError as e:
            raise InvalidInput(f"{p}: {e.args[0]}: missing metadata line") from None
        if "t" not in cols:
            raise InvalidInput(f"{p}: column t: missing")
        t = cols.pop("t")
        return cls(name, purpose, kind, t, cols, muscle=meta.pop("muscle", None), meta=meta)


# ---- building blocks ---------------------------------------------------------------------------------


def _grid(duration: float, dt: float) -> NDArray[np.float64]:
    return np.arange(int(round(duration / dt)) + 1, dtype=np.float64) * float(dt)


def _steps(phases: Sequence[tuple[float, float]], dt: float) -> NDArray[np.float64]:
    """A piecewise-constant command from (value, duration) phases, one sample per dt (last repeated)."""
    out = np.concatenate([np.full(int(round(d / dt)), v, dtype=np.float64) for v, d in phases])
    return np.append(out, out[-1])


def _moves(x0: float, moves: Sequence[tuple[float, float, float]], t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rest-to-rest moves (start, duration, target) sampled at t by the core: columns value, d/dt, d2/dt2."""
    ms = list(moves)
    out = _core.sample_moves(
        x0,
        4e5,
        np.zeros(len(ms), dtype=np.int64),
        np.array([m[0] for m in ms], dtype=np.float64),
        np.array([m[1] for m in ms], dtype=np.float64),
        np.array([m[2] for m in ms], dtype=np.float64),
        t,
    )
    return np.asarray(out[:, :3], dtype=np.float64)


def _position(muscle: str, contraction: float) -> float:
    return contraction if muscle == "l" else DL_MAX - contraction


def _force_test(muscle: str, contraction: float, fill: float, fill_time: float, vent_time: float, dt: float) -> Program:
    s = _steps([(0.0, 0.05), (fill, fill_time), (0.0, 0.05), (-fill, vent_time)], dt)
    t = _grid((len(s) - 1) * dt, dt)
    zero = np.zeros_like(s)
    cols = {"s_l": s if muscle == "l" else zero, "s_r": s if muscle == "r" else zero}
    cols["x_held"] = np.full_like(s, _position(muscle, contraction))
    return Program(f"force_{muscle}_{contraction * 1e3:03.0f}mm", "force_map", "bench", t, cols, muscle=muscle)


#: Half-amplitudes (m) of the contraction cycles of a hysteresis test, in their order: growing from 0.5 mm
#: (within the break-away deflection of a rig like `rig_hard`'s, 5 mm: partial loops) to 30 mm (saturated loops),
#: then smaller cycles inside the large loop.
HYSTERESIS_AMPLITUDES = (0.5e-3, 1e-3, 2e-3, 3e-3, 5e-3, 8e-3, 12e-3, 20e-3, 30e-3, 10e-3, 4e-3, 1.5e-3)


def _hysteresis_test(
    muscle: str,
    contraction: float,
    fill_time: float,
    fill: float,
    amplitudes: Sequence[float],
    speed: float,
    dt: float,
    rest: float = 0.2,
) -> Program:
    """The muscle filled at ``contraction`` (opening ``fill`` for ``fill_time`` s from vented, then the valve
    closed), then cycles ``contraction + a -> contraction - a`` for each half-amplitude ``a`` and back, rest to
    rest at a mean speed ``speed`` (m/s, each move at least 0.25 s), ``rest`` s at each reversal."""
    t_fill = 0.05 + fill_time
    start = t_fill + 0.3
    moves: list[tuple[float, float, float]] = []
    at = contraction
    for a in amplitudes:
        for target in (contraction + a, contraction - a):
            d = max(0.25, abs(target - at) / speed)
            moves.append((start, d, target))
            start += d + rest
            at = target
    d = max(0.25, abs(contraction - at) / speed)
    moves.append((start, d, contraction))
    t = _grid(start + d + rest, dt)
    dl = _moves(contraction, moves, t)[:, 0]
    s = np.where((t >= 0.05 - 1e-9) & (t < t_fill - 1e-9), fill, 0.0)
    zero = np.zeros_like(s)
    cols = {
        "s_l": s if muscle == "l" else zero,
        "s_r": s if muscle == "r" else zero,
        "x_held": dl if muscle == "l" else DL_MAX - dl,
    }
    name = f"hysteresis_{muscle}_{contraction * 1e3:03.0f}mm"
    return Program(name, "hysteresis", "bench", t, cols, muscle=muscle)


def _valve_test(
    muscle: str, x: float, openings: Sequence[float], fill_time: float, vent_time: float, dt: float
) -> Program:
    phases: list[tuple[float, float]] = [(0.0, 0.05)]
    for o in openings:
        phases += [(o, fill_time / o), (0.0, 0.1), (-o, vent_time / o), (0.0, 0.1)]
    s = _steps(phases, dt)
    t = _grid((len(s) - 1) * dt, dt)
    zero = np.zeros_like(s)
    cols = {"s_l": s if muscle == "l" else zero, "s_r": s if muscle == "r" else zero, "x_held": np.full_like(s, x)}
    return Program(f"valve_{muscle}_x{x * 1e3:03.0f}mm", "valve", "valve", t, cols, muscle=muscle)


def _volume_test(name: str, fill_l: float, fill_r: float, move_time: float, dt: float) -> Program:
    lo, hi = X_RANGE
    t_fill = 0.05 + max(fill_l, fill_r)
    t0 = t_fill + 0.2
    duration = t0 + 2 * move_time + 0.6
    t = _grid(duration, dt)
    n = len(t)
    s_l = np.where((t >= 0.05) & (t < 0.05 + fill_l), 1.0, 0.0)
    s_r = np.where((t >= 0.05) & (t < 0.05 + fill_r), 1.0, 0.0)
    x = _moves(lo, [(t0, move_time, hi), (t0 + move_time + 0.3, move_time, lo)], t)[:, 0]
    return Program(name, "volume_map", "bench", t, {"s_l": s_l[:n], "s_r": s_r[:n], "x_held": x})


def _friction_test(speed: float, ramp: float, dt: float, centre: float = 0.155) -> Program:
    dist = min(0.2, 4.0 * speed)
    cruise = dist / speed - ramp
    rest = 0.5
    t_a = rest
    t_b = t_a + ramp + cruise
    t_c = t_b + ramp + rest
    t_d = t_c + ramp + cruise
    t = _grid(t_d + ramp + rest, dt)
    vel = _moves(0.0, [(t_a, ramp, speed), (t_b, ramp, 0.0), (t_c, ramp, -speed), (t_d, ramp, 0.0)], t)
    v, a = vel[:, 0], vel[:, 1]
    x = centre - dist / 2 + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)])
    cols = {"x_ref": x, "v_ref": v, "a_ref": a, "p_mean_ref": np.full_like(t, 4e5)}
    return Program(f"friction_{speed * 1e3:03.0f}mm_s", "friction", "closed_loop", t, cols)


def _mass_test(durations: Sequence[float], lo: float, hi: float, dt: float) -> Program:
    moves = []
    start = 0.5
    for d in durations:
        moves += [(start, d, hi), (start + d + 0.4, d, lo)]
        start += 2 * d + 0.8
    t = _grid(start + 0.2, dt)
    r = _moves(lo, moves, t)
    cols = {"x_ref": r[:, 0], "v_ref": r[:, 1], "a_ref": r[:, 2], "p_mean_ref": np.full_like(t, 4e5)}
    return Program("mass", "mass", "closed_loop", t, cols)


def _reference(
    x0: float, p_mean0: float, moves: Sequence[dict[str, float]], t: NDArray[np.float64]
) -> dict[str, NDArray[np.float64]]:
    """The closed-loop reference columns of ``moves`` (each with ``start``, ``duration`` and ``x`` or ``p_mean``)."""
    out = _core.sample_moves(
        x0,
        p_mean0,
        np.array([0 if "x" in m else 1 for m in moves], dtype=np.int64),
        np.array([m["start"] for m in moves], dtype=np.float64),
        np.array([m["duration"] for m in moves], dtype=np.float64),
        np.array([m["x"] if "x" in m else m["p_mean"] for m in moves], dtype=np.float64),
        t,
    )
    r = np.asarray(out, dtype=np.float64)
    return {"x_ref": r[:, 0], "v_ref": r[:, 1], "a_ref": r[:, 2], "p_mean_ref": r[:, 4]}


def _sweep_test(
    positions: tuple[float, float], mean_pressures: tuple[float, float], durations: Sequence[float], dt: float
) -> Program:
    """Moves between ``positions`` (m), one per duration of ``durations`` (s), 0.3 s apart, ending at mid-stroke,
    while the mean-pressure reference moves between ``mean_pressures`` (Pa) all along, half a move behind: the
    position, the acceleration and the mean pressure vary independently."""
    lo, hi = positions
    rest = 0.3
    starts = np.concatenate([[0.5], 0.5 + np.cumsum([d + rest for d in durations])])[: len(durations)]
    targets = [(lo, hi)[i % 2] for i in range(len(durations) - 1)] + [0.5 * (X_RANGE[0] + X_RANGE[1])]
    moves: list[dict[str, float]] = [
        {"start": float(s), "duration": float(d), "x": float(x)}
        for s, d, x in zip(starts, durations, targets, strict=True)
    ]
    mids = [float(s + 0.5 * d) for s, d in zip(starts, durations, strict=True)]
    end = float(starts[-1] + durations[-1] + rest)
    for i, m in enumerate(mids):
        stop = mids[i + 1] - 0.05 if i + 1 < len(mids) else end
        moves.append({"start": m, "duration": stop - m, "p_mean": float(mean_pressures[i % 2])})
    t = _grid(end + 0.2, dt)
    p0 = 0.5 * (mean_pressures[0] + mean_pressures[1])
    cols = _reference(0.5 * (X_RANGE[0] + X_RANGE[1]), p0, moves, t)
    return Program(f"sweep_{lo * 1e3:03.0f}_{hi * 1e3:03.0f}mm", "closed_loop", "closed_loop", t, cols)


def experiments(
    *,
    dt: float = 1e-3,
    force_contractions: Sequence[float] = (0.02, 0.06, 0.10, 0.14, 0.18, 0.22, 0.26, 0.29),
    force_fill: float = 0.12,
    force_fill_time: float = 2.5,
    force_vent_time: float = 2.5,
    valve_positions: Sequence[float] = (0.08, 0.23),
    valve_openings: Sequence[float] = (1.0, 0.3),
    valve_fill_time: float = 0.45,
    valve_vent_time: float = 0.6,
    volume_fills: Sequence[tuple[float, float]] = ((0.2, 0.06), (0.07, 0.025)),
    volume_move_time: float = 5.0,
    friction_speeds: Sequence[float] = (0.01, 0.02, 0.04, 0.08, 0.15, 0.3),
    friction_ramp: float = 0.25,
    mass_durations: Sequence[float] = (0.8, 0.6, 0.45),
    mass_stroke: tuple[float, float] = (0.06, 0.25),
    sweeps: Sequence[tuple[tuple[float, float], tuple[float, float]]] = (
        ((0.03, 0.28), (3.75e5, 4.5e5)),
        ((0.08, 0.23), (3.5e5, 5.5e5)),
    ),
    sweep_durations: Sequence[float] = (1.2, 1.0, 0.8, 1.5, 0.7, 1.0),
    hysteresis_tests: Sequence[tuple[float, float]] = ((0.06, 0.55), (0.12, 1.1), (0.18, 1.9)),
    hysteresis_fill: float = 0.12,
    hysteresis_amplitudes: Sequence[float] = HYSTERESIS_AMPLITUDES,
    hysteresis_speed: float = 0.04,
) -> list[Program]:
    """The identification programs for a rig like the paper's (stroke 0.31 m, 7 bar supply, ~30 kg).

    - static force tests of each muscle at each of ``force_contractions`` (m): a slow fill with opening
      ``force_fill`` sweeps the pressure from 1 bar to near the supply and a vent sweeps it back, the load
      cell reading the muscle's tension;
    - fill and vent steps of each muscle at each opening of ``valve_openings``, carriage held at each of
      ``valve_positions`` (step lengths scaled by 1/opening);
    - closed-valve slow motions over the stroke (0.02..0.29 m, ``volume_move_time`` s each way) after
      filling the muscles from the vented state for the times of ``volume_fills`` ((left, right), s at full
      opening), one run per pair: different pressure levels;
    - constant-velocity moves in closed loop, a +v/-v pair at each of ``friction_speeds`` (m/s) over the
      same positions around mid-stroke;
    - acceleration runs in closed loop: moves over ``mass_stroke`` with the ``mass_durations`` (s);
    - sweeps in closed loop (purpose ``closed_loop``, for the fit from motion alone, `fit_force_difference`):
      for each ``((x_lo, x_hi), (p_lo, p_hi))`` of ``sweeps``, moves between the two positions (m) with the
      ``sweep_durations`` (s) while the mean-pressure reference moves between the two levels (Pa), half a move
      behind. The default levels keep both muscles pulling (neither force near the plant's clip at 0) and
      both pressures within the controller's limits on a rig like the paper's: 3.75..4.5 bar over nearly the
      whole stroke, 3.5..5.5 bar around mid-stroke;
    - hysteresis tests of each muscle (purpose ``hysteresis``, for `fit_hysteresis`), one per
      ``(contraction, fill_time)`` of ``hysteresis_tests``: on the force bench, the muscle filled at that
      contraction (m) from vented with opening ``hysteresis_fill`` for ``fill_time`` s (about 3.2, 4.6 and 6 bar
      with the defaults on a rig like the paper's), its valve then closed, and the carriage driven through
      contraction cycles of the half-amplitudes ``hysteresis_amplitudes`` (m) about it, rest to rest at a mean
      speed ``hysteresis_speed`` (m/s), the load cell reading the muscle's tension. Small amplitudes give
      partial loops, large ones saturated loops.
    """
    progs: list[Program] = []
    for m in ("l", "r"):
        for c in force_contractions:
            progs.append(_force_test(m, c, force_fill, force_fill_time, force_vent_time, dt))
    for m in ("l", "r"):
        for x in valve_positions:
            progs.append(_valve_test(m, x, valve_openings, valve_fill_time, valve_vent_time, dt))
    for i, (fl, fr) in enumerate(volume_fills):
        progs.append(_volume_test(f"volume_{i + 1}", fl, fr, volume_move_time, dt))
    for v in friction_speeds:
        progs.append(_friction_test(v, friction_ramp, dt))
    if mass_durations:
        progs.append(_mass_test(mass_durations, *mass_stroke, dt))
    if sweep_durations:
        for xs, ps in sweeps:
            progs.append(_sweep_test(xs, ps, sweep_durations, dt))
    for m in ("l", "r"):
        for c, fill_time in hysteresis_tests:
            progs.append(
                _hysteresis_test(m, c, fill_time, hysteresis_fill, hysteresis_amplitudes, hysteresis_speed, dt)
            )
    return progs
