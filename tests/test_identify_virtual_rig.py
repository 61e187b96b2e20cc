"""`virtual_rig` records through the scenario's measurement chain, the one `simulate` uses (`_core.SimRig`):
on `rig_hard` the readings are quantised and the velocity is the encoder's filtered difference; the noise is
seeded by `seed` and the program; bad input is named."""

from __future__ import annotations

import numpy as np
import pytest

import pm_axis
from pm_axis import identify
from pm_axis.scenario import Scenario

pytest.importorskip("scipy")


def _programs() -> list[identify.Program]:
    progs = identify.experiments(valve_positions=(0.1,), friction_speeds=(0.05,), mass_durations=())
    return [p for p in progs if p.name in ("valve_l_x100mm", "friction_050mm_s")]


def test_rig_hard_is_recorded_through_its_quantisers_and_encoder() -> None:
    sens = Scenario.builtin("rig_hard")["sensors"]
    for d in identify.virtual_rig("rig_hard", _programs(), seed=3):
        gauge = (d.p_l - 1e5) / sens["pressure_resolution"]
        np.testing.assert_allclose(gauge, np.round(gauge), atol=1e-6, err_msg=d.name)
        steps = d.x / sens["position_resolution"]
        np.testing.assert_allclose(steps, np.round(steps), atol=1e-6, err_msg=d.name)
        # the velocity is the encoder's: the backward difference of the position reading, filtered
        dt = float(d.t[1] - d.t[0])
        a = 1.0 - np.exp(-dt / sens["velocity_filter"])
        assert d.v is not None
        np.testing.assert_allclose(d.v[1:], d.v[:-1] + a * (np.diff(d.x) / dt - d.v[:-1]), atol=1e-9)


def test_rig_records_noise_but_no_quantisation_and_seeds_differ() -> None:
    a = identify.virtual_rig("rig", _programs(), seed=3)
    b = identify.virtual_rig("rig", _programs(), seed=3)
    c = identify.virtual_rig("rig", _programs(), seed=4)
    for da, db, dc in zip(a, b, c, strict=True):
        np.testing.assert_array_equal(da.p_l, db.p_l)
        assert not np.array_equal(da.p_l, dc.p_l)
    gauge = (a[0].p_l - 1e5) / (1e6 / 4096)
    assert np.max(np.abs(gauge - np.round(gauge))) > 0.1
    # the programs of one run get noise of their own
    assert not np.allclose(np.diff(a[0].p_l[:40]), np.diff(a[1].p_l[:40]))


def test_bad_seed_and_sample_time_are_named() -> None:
    with pytest.raises(pm_axis.InvalidInput, match="seed: must be >= 0"):
        identify.virtual_rig("rig", _programs(), seed=-1)
    coarse = identify.experiments(dt=2e-3, valve_positions=(0.1,))[:1]
    with pytest.raises(pm_axis.InvalidInput, match="controller's inner sample time"):
        identify.virtual_rig("rig", coarse)


def test_sim_rig_refuses_hold_and_path_together() -> None:
    cfg = Scenario.builtin("rig").resolved()
    t = np.array([0.0, 1.0])
    with pytest.raises(pm_axis.InvalidInput, match="hold and path"):
        pm_axis._core.SimRig(cfg, [0.1, 0.0, 1e5, 1e5, 0.0, 0.0], hold=0.1, path=(t, t * 0 + 0.1, t * 0))
