"""Property tests (hypothesis) of the public API with arbitrary input: scenario dicts with random keys,
types and values; measurement vectors; `Nmpc` arguments; a driver returning junk to the `Runner`. Only
`InvalidInput` or `SolverError` may come out: never another exception, never a crash.

Deterministic (derandomised, no example database); `PM_FUZZ_EXAMPLES` sets the examples per property
(default 60; `benches/fuzz.py` runs 10^4)."""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pm_axis import AxisController, CallbackIO, InvalidInput, Nmpc, Runner, Scenario, SolverError, _core

EXAMPLES = int(os.environ.get("PM_FUZZ_EXAMPLES", "60"))
FUZZ = settings(
    max_examples=EXAMPLES,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=list(HealthCheck),
)
EXPECTED = (InvalidInput, SolverError)

PATHS = [k["path"] for k in _core.schema()]
FLOATS = st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True)
SCALARS = st.one_of(
    FLOATS,
    st.integers(min_value=-(10**30), max_value=10**30),
    st.booleans(),
    st.text(max_size=8),
    st.none(),
    st.sampled_from([0, 1, -1, 1e-3, 0.5, 4e5, 1e9, "scalar", "euler", "heun", "shift", "rig", "nominal"]),
)
VALUES = st.recursive(
    SCALARS,
    lambda inner: st.one_of(st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=6), inner, max_size=4)),
    max_leaves=8,
)


def _set(d: dict[str, Any], path: str, value: Any) -> None:
    *parents, last = path.replace("[]", "").split(".")
    for p in parents:
        nxt = d.get(p)
        if not isinstance(nxt, dict):
            nxt = d[p] = {}
        d = nxt
    d[last] = value


@st.composite
def scenarios(draw: st.DrawFn) -> dict[str, Any]:
    d: dict[str, Any] = {}
    for path in draw(st.lists(st.sampled_from(PATHS), max_size=6)):
        _set(d, path, draw(VALUES))
    for key in draw(st.lists(st.text(max_size=10), max_size=2)):
        d[key] = draw(VALUES)
    return d


@FUZZ
@given(scenarios())
def test_scenario_dicts_raise_only_invalid_input(d: dict[str, Any]) -> None:
    try:
        sc = Scenario.from_dict(d)
        AxisController(sc)
        _core.normalise_scenario(sc.to_dict())
    except EXPECTED:
        pass


MEASUREMENTS = st.one_of(
    st.lists(FLOATS, min_size=4, max_size=4),
    st.lists(FLOATS, max_size=6),
    st.lists(VALUES, max_size=5),
    VALUES,
    st.lists(st.floats(0.0, 0.3), min_size=4, max_size=4).map(lambda m: (m[0], m[1] - 0.15, 4e5 + m[2], 4e5)),
)
CONTROLLER = AxisController("nominal")


@FUZZ
@given(st.lists(st.tuples(FLOATS, MEASUREMENTS), min_size=1, max_size=8), MEASUREMENTS)
def test_controller_measurements_raise_only_invalid_input(steps: list[tuple[float, Any]], first: Any) -> None:
    c = CONTROLLER
    try:
        c.reset(first)
    except EXPECTED:
        c.reset((0.155, 0.0, 4e5, 4e5))
    for t, m in steps:
        try:
            s = c.step(t if math.isfinite(t) and abs(t) > 1 else c.next_time, m)
            assert all(math.isfinite(x) and abs(x) <= 1.0 for x in s), s
        except EXPECTED:
            pass


NMPC_KW = st.dictionaries(
    st.sampled_from(
        [
            "horizon",
            "sample_time",
            "discretisation",
            "iterations",
            "mu_relative",
            "armijo",
            "pressure_limits",
            "constraint_penalty",
            "intermediate_points",
            "mean_pressure_weight",
            "initialisation",
            "model_mass",
            "mu_min",
            "model",
        ]
    ),
    VALUES,
    max_size=4,
)
ARRAYS = st.one_of(
    VALUES,
    st.lists(FLOATS, max_size=4),
    st.lists(st.floats(-0.1, 7e5), min_size=2, max_size=2),
)


@FUZZ
@given(NMPC_KW, ARRAYS, ARRAYS, ARRAYS, FLOATS, st.one_of(st.none(), ARRAYS))
def test_nmpc_arguments_raise_only_invalid_input_or_solver_error(
    kw: dict[str, Any], x0: Any, target: Any, u_append: Any, f_hat: float, u_init: Any
) -> None:
    try:
        n = Nmpc(**kw)
    except EXPECTED:
        # a keyword of the wrong type or value (an int beyond 64 bits included) is InvalidInput naming it
        n = Nmpc()
    try:
        (u, _info) = n.step(x0, target, u_append, f_hat, u_init)
        assert np.all(np.isfinite(u)), u
    except EXPECTED:
        pass


@settings(FUZZ, max_examples=max(EXAMPLES // 10, 5))
@given(st.lists(MEASUREMENTS, min_size=1, max_size=5))
def test_runner_with_a_driver_returning_junk_raises_only_invalid_input(readings: list[Any]) -> None:
    it = iter([*readings, *([(0.155, 0.0, 4e5, 4e5)] * 50)])
    writes: list[tuple[float, float]] = []
    r = Runner(
        AxisController("nominal"),
        CallbackIO(lambda: next(it), lambda a, b: writes.append((a, b))),
        1e-3,
        priority=0,
        wait="sleep",
    )
    try:
        r.run(0.02)
    except EXPECTED:
        pass
    assert writes[-1] == (0.0, 0.0)
    assert all(math.isfinite(a) and math.isfinite(b) for a, b in writes)
