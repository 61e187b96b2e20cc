"""`virtual_rig`: run test programs on a scenario's simulated rig and record what a real rig records.

Every sample (the program's grid, which must be the controller's inner sample time) records the readings of
the scenario's measurement chain, the one `simulate` uses (`pm_axis._core.SimRig`): the sensors' noise
(seeded per program), sensor delays, quantised readings, the velocity measured or derived from the encoder,
and the computation delay between a command and its effect. It also records the valve commands and, for
force and hysteresis tests, a load cell reading the tension of the muscle under test with its own noise. Closed-loop
programs run the scenario's cascade controller on the program's reference. The plant is the scenario's
`[plant]`; nothing a fit reads comes from elsewhere.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .. import _core
from ..errors import InvalidInput
from ..scenario import Scenario, as_scenario
from ._model import P_ATM
from .programs import Program
from .rigdata import LOAD_CELL_PURPOSES, RigData

__all__ = ["virtual_rig", "closed_loop_setup"]


def virtual_rig(
    scenario: Scenario | str | Mapping[str, Any] | None,
    programs: Sequence[Program],
    seed: int = 0,
    force_noise: float = 2.0,
) -> list[RigData]:
    """One `RigData` per program, recorded through the scenario's measurement chain (noise seeded by ``seed``
    and the program's index; the scenario's own ``sensors.seed`` is not used)."""
    sc = as_scenario(scenario)
    if int(seed) < 0:
        raise InvalidInput(f"seed: must be >= 0, got {seed}")
    out = []
    for i, prog in enumerate(programs):
        cfg = sc.resolved()
        ss = np.random.SeedSequence([int(seed), i])
        cfg["sensors"]["seed"] = int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))
        dt = cfg["controller"]["inner_sample_time"]
        if abs(prog.dt - dt) > 1e-9 * dt:
            raise InvalidInput(
                f"program {prog.name!r}: sampled at {prog.dt} s, the controller's inner sample time is {dt} s"
            )
        rng = np.random.default_rng(ss)
        if prog.kind == "closed_loop":
            out.append(_closed_loop(cfg, prog))
        else:
            out.append(_open_loop(cfg, prog, rng, force_noise))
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


def _open_loop(cfg: dict[str, Any], prog: Program, rng: np.random.Generator, force_noise: float) -> RigData:
    """A bench or valve program: the carriage held (or driven along ``x_held``), the muscles vented at the
    start, the commands applied sample by sample."""
    xh = prog.columns["x_held"]
    start = [float(xh[0]), 0.0, P_ATM, P_ATM, 0.0, 0.0]
    if np.all(xh == xh[0]):
        rig = _core.SimRig(cfg, start, hold=float(xh[0]))
    else:
        rig = _core.SimRig(cfg, start, path=(prog.t, xh, np.gradient(xh, prog.t)))
    cmds = np.column_stack([prog.columns["s_l"], prog.columns["s_r"]])
    y, forces = rig.run(cmds)
    extra = {"x_held": xh}
    if prog.purpose in LOAD_CELL_PURPOSES:
        f = forces[:, 0 if prog.muscle == "l" else 1]
        extra["force"] = f + rng.standard_normal(len(f)) * force_noise
    return _record(prog, y, cmds, **extra)


def _reference(cfg: dict[str, Any], prog: Program) -> tuple[list[float], list[float], list[float], list[float]]:
    """The program's reference padded past its end by the controller's horizon (at rest, the last position and
    mean pressure held), as `_core.AxisController` takes it."""
    c = cfg["controller"]
    pad = int(np.ceil(c["horizon"] * c["sample_time"] / c["inner_sample_time"])) + 2
    ref = {k: prog.columns[k] for k in ("x_ref", "v_ref", "a_ref", "p_mean_ref")}
    x = np.append(ref["x_ref"], np.full(pad, ref["x_ref"][-1]))
    v = np.append(ref["v_ref"], np.zeros(pad))
    a = np.append(ref["a_ref"], np.zeros(pad))
    pm = np.append(ref["p_mean_ref"], np.full(pad, ref["p_mean_ref"][-1]))
    return x.tolist(), v.tolist(), a.tolist(), pm.tolist()


def closed_loop_setup(
    scenario: Scenario | str | Mapping[str, Any] | None, program: Program, seed: int | None = None
) -> tuple[Scenario, _core.AxisController]:
    """What plays the closed-loop ``program`` on ``scenario``'s plant with the runner: the scenario, its trajectory
    starting where the program starts (`SimIO` starts the plant there) and its duration the program's
    (``sensors.seed`` set to ``seed`` if given), and the `pm_axis._core.AxisController` following the program's
    reference. Play and record it with ``Runner(ctrl, SimIO(sc), ctrl.inner_sample_time, record=path,
    record_meta={"program": program.name, "purpose": program.purpose})`` and ``run(program.duration)``."""
    if program.kind != "closed_loop":
        raise InvalidInput(
            f"program {program.name!r}: a {program.kind} program holds or drives the carriage; only closed-loop "
            "programs run on a free carriage"
        )
    c = program.columns
    change: dict[str, Any] = {
        "trajectory": {"x0": float(c["x_ref"][0]), "p_mean0": float(c["p_mean_ref"][0]), "moves": []},
        "duration": program.duration,
    }
    if seed is not None:
        change["sensors"] = {"seed": int(seed)}
    sc = as_scenario(scenario).replace(**change)
    cfg = sc.resolved()
    dt = cfg["controller"]["inner_sample_time"]
    if abs(program.dt - dt) > 1e-9 * dt:
        raise InvalidInput(
            f"program {program.name!r}: sampled at {program.dt} s, the controller's inner sample time is {dt} s"
        )
    return sc, _core.AxisController(cfg, _reference(cfg, program))


def _closed_loop(cfg: dict[str, Any], prog: Program) -> RigData:
    dt = cfg["controller"]["inner_sample_time"]
    ctrl = _core.AxisController(cfg, _reference(cfg, prog))
    rig = _core.SimRig(cfg, list(ctrl.start_state()))
    n = len(prog.t)
    y = np.empty((n, 4))
    cmds = np.empty((n, 2))
    for k in range(n):
        y[k] = rig.measure()
        if k == 0:
            ctrl.reset(y[k])
        cmds[k] = ctrl.step(k * dt, y[k])
        rig.advance(cmds[k, 0], cmds[k, 1])
    return _record(prog, y, cmds)
