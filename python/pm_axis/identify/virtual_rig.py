"""`virtual_rig`: run test programs on a scenario's simulated plant and record what a real rig records.

Every sample (the program's grid, 1 kHz by default) records the scenario's noisy sensors (position,
velocity, both pressures), the valve commands, and for force tests a load cell reading the tension of the
muscle under test with its own noise. Closed-loop programs run the scenario's cascade controller on the
program's reference. The plant is the scenario's `[plant]`; nothing a fit reads comes from elsewhere.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .. import _core
from ..errors import InvalidInput
from ..plant import Plant
from ..scenario import Scenario, as_scenario
from ._model import P_ATM
from .programs import Program
from .rigdata import RigData

__all__ = ["virtual_rig"]


def virtual_rig(
    scenario: Scenario | str | Mapping[str, Any] | None,
    programs: Sequence[Program],
    seed: int = 0,
    force_noise: float = 2.0,
) -> list[RigData]:
    """One `RigData` per program, recorded on the scenario's plant with its sensor noise (seeded)."""
    sc = as_scenario(scenario)
    sens = sc["sensors"]
    sd = np.array([sens["position_noise"], sens["velocity_noise"], sens["pressure_noise"], sens["pressure_noise"]])
    out = []
    for i, prog in enumerate(programs):
        rng = np.random.default_rng([seed, i])
        if prog.kind == "closed_loop":
            out.append(_closed_loop(sc, prog, rng, sd))
        else:
            out.append(_open_loop(sc, prog, rng, sd, force_noise))
    return out


def _record(prog: Program, y: np.ndarray, cmds: np.ndarray, **extra: np.ndarray) -> RigData:
    cols = {
        "t": prog.t,
        "x": y[:, 0],
        "v": y[:, 1],
        "p_l": y[:, 2],
        "p_r": y[:, 3],
        "s_l": cmds[:, 0],
        "s_r": cmds[:, 1],
    }
    cols.update(extra)
    meta = {"source": "virtual rig", **prog.meta}
    return RigData.from_arrays(prog.name, prog.purpose, cols, muscle=prog.muscle, meta=meta)


def _open_loop(sc: Scenario, prog: Program, rng: np.random.Generator, sd: np.ndarray, force_noise: float) -> RigData:
    plant = Plant(sc)
    xh = prog.columns["x_held"]
    plant.set_state([xh[0], 0.0, P_ATM, P_ATM, 0.0, 0.0])
    if np.all(xh == xh[0]):
        plant.hold(float(xh[0]))
    else:
        plant.prescribe(prog.t, xh)
    cmds = np.column_stack([prog.columns["s_l"], prog.columns["s_r"]])
    n, dt = len(prog.t), prog.dt
    y = np.empty((n, 4))
    f = np.empty(n)
    k_m = 0 if prog.muscle == "l" else 1
    noise = rng.standard_normal((n, 4)) * sd
    fnoise = rng.standard_normal(n) * force_noise
    for k in range(n):
        y[k] = plant.state[:4]
        f[k] = plant.muscle_forces()[k_m]
        if k + 1 < n:
            plant.step(cmds[k, 0], cmds[k, 1], dt)
    extra = {"x_held": xh}
    if prog.purpose == "force_map":
        extra["force"] = f + fnoise
    return _record(prog, y + noise, cmds, **extra)


def _closed_loop(sc: Scenario, prog: Program, rng: np.random.Generator, sd: np.ndarray) -> RigData:
    c = sc["controller"]
    dt = c["inner_sample_time"]
    if abs(prog.dt - dt) > 1e-12:
        raise InvalidInput(
            f"program {prog.name!r}: sampled at {prog.dt} s, the controller's inner sample time is {dt} s"
        )
    pad = int(np.ceil(c["horizon"] * c["sample_time"] / dt)) + 2
    ref = {k: prog.columns[k] for k in ("x_ref", "v_ref", "a_ref", "p_mean_ref")}
    x = np.append(ref["x_ref"], np.full(pad, ref["x_ref"][-1]))
    v = np.append(ref["v_ref"], np.zeros(pad))
    a = np.append(ref["a_ref"], np.zeros(pad))
    pm = np.append(ref["p_mean_ref"], np.full(pad, ref["p_mean_ref"][-1]))
    ctrl = _core.AxisController(sc.resolved(), (x.tolist(), v.tolist(), a.tolist(), pm.tolist()))
    plant = Plant(sc)
    plant.set_state(ctrl.start_state())
    n = len(prog.t)
    y = np.empty((n, 4))
    cmds = np.empty((n, 2))
    noise = rng.standard_normal((n, 4)) * sd
    for k in range(n):
        meas = plant.state[:4] + noise[k]
        y[k] = meas
        if k == 0:
            ctrl.reset(meas)
        cmds[k] = ctrl.step(k * dt, meas)
        if k + 1 < n:
            plant.step(cmds[k, 0], cmds[k, 1], dt)
    return _record(prog, y, cmds)
