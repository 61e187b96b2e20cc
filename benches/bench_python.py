"""Python-side speed figures of pm-axis (wall clock; medians over repeats).

- `AxisController.step` called from Python: the average over 5,000 consecutive inner samples (NMPC
  samples included, every 5th), the measurement a float tuple or a float64 array of shape (4,), the
  plant stepped alongside but outside the timed region;
- `Nmpc.step` called from Python (default M = 15, one iteration, Armijo on, shift initialisation), the
  arguments as float tuples and as small numpy arrays: mean per call over 20,000 consecutive calls;
- `pm_axis.simulate` of the `rig` scenario (29.4 s simulated), the Scenario built beforehand: wall time
  and real-time factor (and `simulate("rig")` by name beside it);
- a reference: a Python loop calling a builtin, per iteration.

The repeats are interleaved across the figures; each figure is the median over the repeats.

Run: python benches/bench_python.py [--repeats N] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

import pm_axis


def controller_step_us(scenario: str, samples: int = 5000, kind: str = "tuple") -> float:
    """Average wall time of AxisController.step over `samples` consecutive inner samples, microseconds;
    the measurement as a tuple of floats (`kind = "tuple"`) or a float64 array of shape (4,) ("array")."""
    sc = pm_axis.Scenario.builtin(scenario)
    ctrl = pm_axis.AxisController(sc)
    plant = pm_axis.Plant(sc)
    plant.set_state(ctrl.start_state())
    dt = ctrl.inner_sample_time
    meas = [tuple(plant.state[:4])]
    ctrl.reset(meas[0])
    # Record the measurements of a closed loop first, then time the controller alone on them.
    for k in range(samples):
        s = ctrl.step(k * dt, meas[-1])
        plant.step(s[0], s[1], dt)
        meas.append(tuple(plant.state[:4]))
    ctrl.reset(meas[0])
    if kind == "array":
        meas = [np.array(m, dtype=float) for m in meas]
    step = ctrl.step
    t0 = time.perf_counter()
    for k in range(samples):
        step(k * dt, meas[k])
    return (time.perf_counter() - t0) / samples * 1e6


def nmpc_step_us(kind: str, calls: int = 20_000) -> float:
    """Mean wall time of one Nmpc.step call from Python, microseconds; `kind` is "tuple" or "array"."""
    c = pm_axis.Nmpc()
    u0 = np.tile(pm_axis.desired_pressures(0.155, 0.0, 4e5)[0], 15)
    ua = pm_axis.desired_pressures(0.1551, 0.0, 4e5)[0]
    if kind == "tuple":
        args = ((0.155, 0.0), (0.1551, 0.0), (float(ua[0]), float(ua[1])))
    else:
        args = (np.array([0.155, 0.0]), np.array([0.1551, 0.0]), ua)
    c.reset(u0)
    step = c.step
    t0 = time.perf_counter()
    for _ in range(calls):
        step(*args)
    return (time.perf_counter() - t0) / calls * 1e6


def python_loop_us(samples: int = 1000) -> float:
    """A Python loop calling a builtin (`divmod(k * dt, 3.0)`), microseconds per iteration: about what
    the Python side of the controller-step figure costs by itself (that loop also indexes its list of
    measurements), and a gauge of the machine's speed."""
    f, dt = divmod, 1e-3
    t0 = time.perf_counter()
    for k in range(samples):
        f(k * dt, 3.0)
    return (time.perf_counter() - t0) / samples * 1e6


def simulate_rig(prebuilt: bool = True) -> tuple[float, float]:
    """Wall time of `simulate` on `rig` and the simulated duration, s; the Scenario built before the
    clock starts (`prebuilt`), or `simulate("rig")` by name."""
    if prebuilt:
        sc = pm_axis.Scenario.builtin("rig")
        t0 = time.perf_counter()
        r = pm_axis.simulate(sc)
    else:
        t0 = time.perf_counter()
        r = pm_axis.simulate("rig")
    wall = time.perf_counter() - t0
    return wall, r.scenario.duration


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=21)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    # The repeats are interleaved (one of each figure per round), so that a slow spell of the machine
    # touches every figure alike instead of all repeats of one; the medians are over the rounds.
    runs: dict[str, list[float]] = {k: [] for k in ("nt", "na", "st", "sa", "ref")}
    sims: list[float] = []
    by_names: list[float] = []
    duration = 0.0
    for _ in range(a.repeats):
        runs["nt"].append(nmpc_step_us("tuple"))
        runs["na"].append(nmpc_step_us("array"))
        runs["st"].append(controller_step_us("rig"))
        runs["sa"].append(controller_step_us("rig", kind="array"))
        runs["ref"].append(python_loop_us())
        wall_k, duration = simulate_rig()
        sims.append(wall_k)
        by_names.append(simulate_rig(False)[0])
    nmpc_t, nmpc_a, step, step_a, ref = (statistics.median(runs[k]) for k in ("nt", "na", "st", "sa", "ref"))
    wall = statistics.median(sims)
    by_name = statistics.median(by_names)
    out = {
        "nmpc_step_tuples_us": nmpc_t,
        "nmpc_step_arrays_us": nmpc_a,
        "axis_controller_step_from_python_us": step,
        "axis_controller_step_from_python_array_us": step_a,
        "simulate_rig_wall_s": wall,
        "simulate_rig_duration_s": duration,
        "simulate_rig_real_time_factor": duration / wall,
        "simulate_rig_by_name_wall_s": by_name,
        "python_loop_reference_us": ref,
    }
    if a.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"Nmpc.step from Python (M = 15, mean of 20000 calls, median of {a.repeats}):")
        print(f"  float tuples {nmpc_t:.3f} us, numpy arrays {nmpc_a:.3f} us")
        print(f"AxisController.step from Python (rig, mean of 5000 samples, median of {a.repeats}):")
        print(f"  tuple {step:.3f} us, numpy array {step_a:.3f} us")
        print(
            f"simulate(Scenario.builtin('rig')), {duration:.1f} s: {wall * 1e3:.1f} ms wall, "
            f"{duration / wall:.0f}x real time"
        )
        print(f"simulate('rig') (scenario built inside the call): {by_name * 1e3:.1f} ms wall")
        print(f"reference: one iteration of a Python loop calling a builtin, {ref:.3f} us")


if __name__ == "__main__":
    main()
