"""The C ABI (libpm_axis, crates/pm_capi) gives Python's numbers: the README's loop (`AxisController` +
`Plant`, 1 ms steps, 29.4 s) through ctypes gives the same commands, every double equal, on `nominal`
and `rig`; the rig loop of `pmx_rig_*` + `pmx_supervisor_*` over `rig` with a sensor dropout gives the
metrics of `pm_axis.simulate` with the supervisor on.

The library is found through ``PMX_LIB`` (the path of libpm_axis.so; `.ci/run` installs it and sets it).
Without it these tests are skipped, except under ``CI=true``, where they fail.
"""

from __future__ import annotations

import ctypes
import os
from pathlib import Path

import numpy as np
import pytest

import pm_axis

RIG_DROPOUT_TOML = """\
base = "rig"
[supervisor]
enabled = true
[[faults]]
kind = "sensor_dropout"
channel = "x"
start = 2.5
end = 2.55
"""


def _library() -> ctypes.CDLL:
    path = os.environ.get("PMX_LIB", "")
    if not path or not Path(path).is_file():
        msg = f"PMX_LIB={path!r}: not the path of libpm_axis.so (crates/pm_capi/install.sh PREFIX)"
        if os.environ.get("CI") == "true":
            pytest.fail(msg)
        pytest.skip(msg)
    lib = ctypes.CDLL(path)
    p, d, sz, i = ctypes.c_void_p, ctypes.c_double, ctypes.c_size_t, ctypes.c_int
    dp, cp = ctypes.POINTER(ctypes.c_double), ctypes.c_char_p
    sigs = {
        "pmx_version": ([], cp),
        "pmx_config_builtin": ([cp, ctypes.POINTER(p), cp, sz], i),
        "pmx_config_from_toml": ([cp, sz, ctypes.POINTER(p), cp, sz], i),
        "pmx_config_inner_sample_time": ([p], d),
        "pmx_config_sample_count": ([p], sz),
        "pmx_config_free": ([p], None),
        "pmx_controller_new": ([p, ctypes.POINTER(p), cp, sz], i),
        "pmx_controller_start_state": ([p, dp, sz], i),
        "pmx_controller_reset": ([p, dp], i),
        "pmx_controller_step": ([p, d, dp, dp], i),
        "pmx_controller_free": ([p], None),
        "pmx_plant_new": ([p, ctypes.POINTER(p), cp, sz], i),
        "pmx_plant_set_state": ([p, dp, sz], i),
        "pmx_plant_state": ([p, dp, sz], i),
        "pmx_plant_step": ([p, d, d, d], i),
        "pmx_plant_free": ([p], None),
        "pmx_supervisor_new": ([p, ctypes.POINTER(p), cp, sz], i),
        "pmx_supervisor_reset": ([p, dp], i),
        "pmx_supervisor_step": ([p, d, dp, dp], i),
        "pmx_supervisor_free": ([p], None),
        "pmx_rig_new": ([p, ctypes.POINTER(p), cp, sz], i),
        "pmx_rig_measure": ([p, dp], i),
        "pmx_rig_advance": ([p, dp], i),
        "pmx_rig_metrics": ([p, ctypes.c_void_p], i),
        "pmx_rig_free": ([p], None),
    }
    for name, (args, res) in sigs.items():
        f = getattr(lib, name)
        f.argtypes, f.restype = args, res
    return lib


class _Metrics(ctypes.Structure):
    _fields_ = [
        ("size", ctypes.c_size_t),
        ("max_abs_ex_mm", ctypes.c_double),
        ("rms_ex_mm", ctypes.c_double),
        ("max_abs_ep_bar", ctypes.c_double),
        ("ss_abs_ex_mm", ctypes.c_double),
        ("ss_abs_ep_bar", ctypes.c_double),
        ("end_stop_hit", ctypes.c_bool),
        ("samples", ctypes.c_uint64),
    ]


def _make(lib: ctypes.CDLL, fn: str, *args: object) -> ctypes.c_void_p:
    out = ctypes.c_void_p()
    err = ctypes.create_string_buffer(512)
    status = getattr(lib, fn)(*args, ctypes.byref(out), err, 512)
    assert status == 0, f"{fn}: {err.value.decode()}"
    return out


def _config(lib: ctypes.CDLL, name: str | None = None, toml: str | None = None) -> ctypes.c_void_p:
    if toml is not None:
        b = toml.encode()
        return _make(lib, "pmx_config_from_toml", b, len(b))
    return _make(lib, "pmx_config_builtin", (name or "nominal").encode())


def test_version_is_the_package_version() -> None:
    lib = _library()
    assert lib.pmx_version().decode() == pm_axis.__version__


@pytest.mark.parametrize("name", ["nominal", "rig"])
def test_readme_loop_gives_the_same_commands_bit_for_bit(name: str) -> None:
    lib = _library()
    sc = pm_axis.Scenario.builtin(name)
    dt, n = 1e-3, 29400
    ctrl = pm_axis.AxisController(sc)
    plant = pm_axis.Plant(sc)
    plant.set_state(ctrl.start_state())
    ctrl.reset(plant.state[:4])
    py = np.empty((n, 2))
    for k in range(n):
        s_l, s_r = ctrl.step(k * dt, plant.state[:4])
        py[k] = s_l, s_r
        plant.step(s_l, s_r, dt)

    cfg = _config(lib, name)
    h = _make(lib, "pmx_controller_new", cfg)
    p = _make(lib, "pmx_plant_new", cfg)
    state = (ctypes.c_double * 6)()
    cmd = (ctypes.c_double * 2)()
    assert lib.pmx_controller_start_state(h, state, 6) == 0
    assert lib.pmx_plant_set_state(p, state, 6) == 0
    assert lib.pmx_controller_reset(h, state) == 0
    c = np.empty((n, 2))
    for k in range(n):
        assert lib.pmx_plant_state(p, state, 6) == 0
        assert lib.pmx_controller_step(h, k * dt, state, cmd) == 0
        c[k] = cmd[0], cmd[1]
        assert lib.pmx_plant_step(p, cmd[0], cmd[1], dt) == 0
    for f, x in (("pmx_controller_free", h), ("pmx_plant_free", p), ("pmx_config_free", cfg)):
        getattr(lib, f)(x)
    diff = np.flatnonzero((py.view(np.uint64) != c.view(np.uint64)).any(axis=1))
    assert diff.size == 0, f"{name}: first differing sample {diff[:1]}: {py[diff[0]]} vs {c[diff[0]]}"


def test_rig_with_a_sensor_dropout_gives_simulates_metrics(tmp_path: Path) -> None:
    lib = _library()
    f = tmp_path / "dropout.toml"
    f.write_text(RIG_DROPOUT_TOML)
    want = pm_axis.simulate(pm_axis.Scenario.from_toml(f)).metrics

    cfg = _config(lib, toml=RIG_DROPOUT_TOML)
    rig = _make(lib, "pmx_rig_new", cfg)
    sup = _make(lib, "pmx_supervisor_new", cfg)
    dt, n = lib.pmx_config_inner_sample_time(cfg), lib.pmx_config_sample_count(cfg)
    y = (ctypes.c_double * 4)()
    u = (ctypes.c_double * 2)()
    assert lib.pmx_rig_measure(rig, y) == 0
    assert lib.pmx_supervisor_reset(sup, y) == 0
    for k in range(n):
        assert lib.pmx_rig_measure(rig, y) == 0
        assert lib.pmx_supervisor_step(sup, k * dt, y, u) == 0
        assert lib.pmx_rig_advance(rig, u) == 0
    m = _Metrics(size=ctypes.sizeof(_Metrics))
    assert lib.pmx_rig_metrics(rig, ctypes.byref(m)) == 0
    for fn, x in (("pmx_rig_free", rig), ("pmx_supervisor_free", sup), ("pmx_config_free", cfg)):
        getattr(lib, fn)(x)
    assert m.samples == n
    for k in ("max_abs_ex_mm", "rms_ex_mm", "max_abs_ep_bar", "ss_abs_ex_mm", "ss_abs_ep_bar", "end_stop_hit"):
        assert getattr(m, k) == want[k], k
