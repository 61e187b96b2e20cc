"""The identified model pays in closed loop: on `rig`, with `[controller.model]` identified from `rig`'s own
virtual-rig data and every other setting the paper's, the max position error is at most 0.65 mm (the datasheet
model gets about 1.06 mm); without the observer the identified model helps as well."""

import pytest

pytest.importorskip("scipy")

from pm_axis import identify  # noqa: E402
from pm_axis.identify.compare import closed_loop  # noqa: E402


def test_identified_controller_model_beats_the_datasheet_model_on_rig():
    data = identify.virtual_rig("rig", identify.experiments(), seed=0)
    model = identify.identify_rig(data)
    # rig's muscles have no hysteresis: its tests (among the default programs) see none
    assert model.hysteresis is None and "hysteresis" not in model.to_dict()
    assert any(n.startswith("hysteresis: not seen by the hysteresis tests") for n in model.notes), model.notes
    rows = {name: (before, after) for name, before, after in closed_loop(model)}
    before, after = rows["rig"]
    assert after <= 0.65, f"rig with the identified model: {after:.3f} mm"
    assert before > 1.0, f"rig with the datasheet model: {before:.3f} mm"
    nob_before, nob_after = rows["rig_no_observer"]
    assert nob_after < nob_before, (nob_before, nob_after)


def test_a_rig_with_effects_the_model_lacks_is_flagged_and_checked_on_itself():
    """rig_hard's data come through its measurement chain (delays, quantisers, encoder velocity): its hysteresis
    goes into the friction (Coulomb ~45 N against 15 N) and the load cell's forces, its supply reservoir and
    pressure delay into the valve, its quantised pressures into the volume map: every one of these fits'
    residuals is not white, and the warnings say so; the closed-loop check runs on rig_hard itself (and
    without its observer), not on rig."""
    from identify_common import short_programs

    data = identify.virtual_rig("rig_hard", short_programs(), seed=0)
    model = identify.identify_rig(data)
    warnings = model.warnings()
    for fit in ("force_map", "volume_map", "valve", "friction"):
        assert any(w.startswith(f"{fit}: the residuals are not white") for w in warnings), (fit, warnings)
    rows = closed_loop(model, "rig_hard")
    assert [name for name, _, _ in rows] == ["rig_hard", "rig_hard_no_observer"]
    clean = identify.identify_rig(identify.virtual_rig("rig", short_programs(), seed=0))
    assert clean.warnings() == []
