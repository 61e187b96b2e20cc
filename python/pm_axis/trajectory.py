"""Reference trajectories for position and mean pressure.

A trajectory is a start ``(x0, p_mean0)`` and a list of moves; a move takes one channel (``x`` or
``p_mean``) from its current value to a target with the rest-to-rest polynomial
``35 s^4 - 84 s^5 + 70 s^6 - 20 s^7`` (s = normalised time), so that velocity, acceleration and jerk are
continuous. Moves of one channel may not overlap. This module defines, validates and names the moves;
the polynomial itself is evaluated by the Rust kernel (`pm_core::trajectory`), vectorised over arrays.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from .schema import key, normalise_table

__all__ = [
    "PRESETS",
    "Trajectory",
    "Reference",
    "check_moves",
    "normalise_trajectory",
    "resolve_trajectory",
    "trajectory_end",
    "X_RANGE",
    "PRESSURE_LIMITS",
]

#: Positions a trajectory may visit, m (the schema's range of ``trajectory.moves[].x``).
X_RANGE = (key("trajectory.moves[].x")["range"][0], key("trajectory.moves[].x")["range"][2])
#: The default limits of the desired pressures, Pa (``controller.pressure_limits``).
_lo, _hi = key("controller.pressure_limits")["default"]
PRESSURE_LIMITS: tuple[float, float] = (float(_lo), float(_hi))

PRESETS: dict[str, dict[str, Any]] = _core.trajectory_presets()


def resolve_trajectory(spec: Mapping[str, Any]) -> dict[str, Any]:
    """The trajectory ``{x0, p_mean0, moves}`` of a normalised table (a preset replaced by its moves)."""
    out: dict[str, Any] = _core.resolve_trajectory(spec)
    return out


def trajectory_end(spec: Mapping[str, Any]) -> float:
    """End time of the last move (0 for a trajectory without moves)."""
    return float(_core.trajectory_end(spec))


def check_moves(spec: Mapping[str, Any], key: str = "trajectory") -> None:
    """Raise `InvalidInput` naming the move for a move without exactly one target or overlapping moves of
    one channel (and for keys the schema refuses)."""
    normalise_trajectory(spec, key)


def normalise_trajectory(v: Any, key: str = "trajectory") -> dict[str, Any]:
    """A trajectory table checked key by key by the schema (types, ranges, a known preset, exactly one
    target per move, no overlap), with defaults filled in; raises `InvalidInput` naming the key. A preset
    stays ``{"preset": name}``."""
    out: dict[str, Any] = _core.normalise_trajectory(v, key)
    return out


@dataclass(frozen=True)
class Reference:
    """Sampled reference: time and, per channel, value and its first three derivatives."""

    t: NDArray[np.float64]
    x: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]
    jerk: NDArray[np.float64]
    p_mean: NDArray[np.float64]
    dp_mean: NDArray[np.float64]


class Trajectory:
    """A validated trajectory; sample it with `sample(t)` or `on_grid(dt, duration)`."""

    def __init__(self, spec: Mapping[str, Any] | None = None) -> None:
        spec = normalise_trajectory({"preset": "paper"} if spec is None else spec)
        self.spec = spec
        s = resolve_trajectory(spec)
        self.x0 = float(s["x0"])
        self.p_mean0 = float(s["p_mean0"])
        self.moves = [dict(m) for m in s["moves"]]

    @classmethod
    def preset(cls, name: str) -> Trajectory:
        """A named preset (``paper``: shaped like the paper's Fig. 4)."""
        return cls({"preset": name})

    @property
    def end(self) -> float:
        """End of the last move, s."""
        return trajectory_end({"moves": self.moves})

    def sample(self, t: ArrayLike) -> Reference:
        """The reference at times ``t`` (vectorised, evaluated by the Rust kernel); before the first move the
        start values hold, after a move its target."""
        tt = np.ascontiguousarray(t, dtype=np.float64)
        ms = self.moves
        out = _core.sample_moves(
            self.x0,
            self.p_mean0,
            np.array([0 if "x" in m else 1 for m in ms], dtype=np.int64),
            np.array([m["start"] for m in ms], dtype=np.float64),
            np.array([m["duration"] for m in ms], dtype=np.float64),
            np.array([m["x"] if "x" in m else m["p_mean"] for m in ms], dtype=np.float64),
            tt.ravel(),
        ).reshape(*tt.shape, 8)
        cols = np.ascontiguousarray(np.moveaxis(out, -1, 0))  # each channel contiguous, for the Rust side
        x, v, a, j, p, dp = cols[:6]
        return Reference(t=tt, x=x, v=v, a=a, jerk=j, p_mean=p, dp_mean=dp)

    def desired_pressures(
        self, ref: Reference, f_hat: ArrayLike = 0.0, model_mass: float = 30.0
    ) -> NDArray[np.float64]:
        """The flat feedforward (47): the muscle pressures ``(p_l, p_r)`` that produce ``ref`` on the nominal
        model with the disturbance ``f_hat`` (N), as an (N, 2) array in Pa (the Rust kernel, vectorised)."""
        return _core.desired_pressures(ref.x, ref.a, ref.p_mean, np.atleast_1d(np.asarray(f_hat, float)), model_mass)

    def check_pressures(
        self,
        limits: tuple[float, float] = PRESSURE_LIMITS,
        model: Mapping[str, Any] | None = None,
        dt: float = 1e-3,
        key: str = "trajectory",
    ) -> None:
        """Raise `InvalidInput` naming the move if the pressures (47) it needs (F_U = 0) on the controller's
        ``model`` (a normalised ``[controller.model]`` table; None: the datasheet model) leave ``limits``.
        Checked in Rust on the grid ``dt``, sample by sample."""
        m = normalise_table({} if model is None else model, "controller.model")
        traj = {"x0": self.x0, "p_mean0": self.p_mean0, "moves": self.moves}
        _core.check_pressures(traj, m, (float(limits[0]), float(limits[1])), dt, key)

    def on_grid(self, dt: float, duration: float) -> Reference:
        """The reference on the grid ``0, dt, 2 dt, ...`` up to ``duration`` (the inner grid for Rust)."""
        n = int(round(duration / dt))
        return self.sample(np.arange(n + 1) * dt)
