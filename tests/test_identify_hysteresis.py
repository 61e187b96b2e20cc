"""The muscles' force hysteresis identified from the hysteresis tests (`pm_axis.identify.fit_hysteresis`): the
acceptance plant (`rig_hard` with a slip force of 75 N) recovered, standard errors that mean what they say over
noise seeds, the model table accepted by a scenario's ``[plant]`` and ``[controller.model]``, the friction and
mass fits freed of the hysteresis, bad input named."""

from __future__ import annotations

import importlib
import tomllib

import numpy as np
import pytest

pytest.importorskip("scipy")

from identify_common import CUSTOM_PLANT, scenario, short_programs  # noqa: E402

import pm_axis  # noqa: E402
from pm_axis import identify  # noqa: E402

fh = importlib.import_module("pm_axis.identify.fit_hysteresis")

#: The calibration plant: its own force map, valve and friction, and a hysteresis of its own.
HYST = {"force": 40.0, "deflection": 3e-3, "elements": 8, "reference_pressure": 5e5}
#: The noise seeds of the calibration test (fixed: the test is deterministic).
SEEDS = range(100, 116)


def _hysteresis_programs() -> list[identify.Program]:
    """Two hysteresis tests per muscle, fewer cycles and twice the default speed (the plant is rate-independent)."""
    progs = identify.experiments(
        hysteresis_tests=((0.08, 0.75), (0.16, 1.5)),
        hysteresis_amplitudes=(0.5e-3, 1e-3, 2e-3, 4e-3, 8e-3, 16e-3, 30e-3, 6e-3, 1.5e-3),
        hysteresis_speed=0.08,
    )
    return [p for p in progs if p.purpose == "hysteresis"]


def _programs() -> list[identify.Program]:
    """The short force tests and the hysteresis tests: what `fit_hysteresis` reads."""
    return [p for p in short_programs() if p.purpose == "force_map"] + _hysteresis_programs()


def _plant(hyst: dict[str, float] | None = None) -> dict[str, object]:
    return scenario({**CUSTOM_PLANT, "hysteresis": dict(hyst or HYST)})


def test_the_default_programs_hold_hysteresis_tests_of_both_muscles_at_three_pressures() -> None:
    progs = [p for p in identify.experiments() if p.purpose == "hysteresis"]
    assert sorted((p.muscle, p.name) for p in progs) == [
        (m, f"hysteresis_{m}_{c:03d}mm") for m in ("l", "r") for c in (60, 120, 180)
    ]
    for p in progs:
        assert p.kind == "bench"
        s = p.columns["s_l" if p.muscle == "l" else "s_r"]
        other = p.columns["s_r" if p.muscle == "l" else "s_l"]
        assert np.all(other == 0) and s.max() > 0 and s.min() == 0.0  # filled, then closed: no vent
        moving = np.flatnonzero(np.diff(p.columns["x_held"]))
        assert np.all(s[moving[0] :] == 0)  # the valve is closed before the carriage moves
        x = p.columns["x_held"]
        dl = x if p.muscle == "l" else identify._model.DL_MAX - x
        assert fh._reversals(dl) == 24
        assert np.ptp(dl) == pytest.approx(0.06)  # +-30 mm: saturated loops; the first cycles +-0.5 mm
    data = identify.virtual_rig("rig", progs[:3], seed=1)
    pressures = [float(np.median(d.p_l[len(d) // 2 :])) for d in data]
    assert pressures == sorted(pressures) and pressures[0] < 3.6e5 and pressures[-1] > 5.5e5, pressures
    for d in data:
        assert d.x_held is not None and d.force is not None
        moving = np.flatnonzero(np.diff(d.x_held))
        assert d.force[moving[0] :].min() > 50.0  # the muscle pulls all along its motion


def test_the_acceptance_plant_is_recovered() -> None:
    """`rig_hard` with a slip force of 75 N, recorded through its measurement chain: the slip force and deflection
    within 0.3 % (its 1.5 ms pressure delay biases both by about 0.1 % against standard errors of 0.02 %: on the
    same plant without the delay they are within 3 standard errors)."""
    sc = pm_axis.Scenario.builtin("rig_hard").replace(plant={"hysteresis": {"force": 75.0}})
    table = identify.fit_hysteresis_of(sc, seed=0)
    assert set(table) == {"force", "deflection", "elements", "reference_pressure"}
    assert (table["elements"], table["reference_pressure"]) == (8, 5e5)
    assert table["force"] == pytest.approx(75.0, rel=3e-3) and table["deflection"] == pytest.approx(5e-3, rel=3e-3)
    progs = [p for p in identify.experiments() if p.purpose in ("force_map", "hysteresis")]
    no_delay = sc.replace(sensors={"pressure_delay": 0.0})
    fit = identify.fit_hysteresis(identify.virtual_rig(no_delay, progs, seed=0))
    z = (fit.values - [75.0, 5e-3]) / fit.std_errors
    assert np.all(np.abs(z) < 3), (fit.summary(), z)
    assert fit.checks("hysteresis") == []


def test_standard_errors_are_calibrated_over_seeds() -> None:
    """z = (fit - true) / std error over 16 seeds, the force map fitted from the seed's own force tests (its
    uncertainty carried): spread within 0.7..1.4, mean within 3 standard errors of 0, |z| < 2 for 90 % or more
    (20 seeds: spreads 1.00 and 0.99, 95 % below 2)."""
    sc = _plant()
    progs = _programs()
    fits = [identify.fit_hysteresis(identify.virtual_rig(sc, progs, seed=s)) for s in SEEDS]
    z = np.array([(f.values - [HYST["force"], HYST["deflection"]]) / f.std_errors for f in fits])
    spread, mean, inside = z.std(axis=0), z.mean(axis=0), float(np.mean(np.abs(z) < 2))
    where = f"z spreads {spread.round(2)}, means {mean.round(2)}, |z| < 2 in {inside:.0%}"
    assert np.all((0.7 <= spread) & (spread <= 1.4)) and inside >= 0.9, where
    assert np.all(np.abs(mean) <= 3 / np.sqrt(len(z))), where
    assert all(f.checks("hysteresis") == [] for f in fits)


def test_the_force_map_uncertainty_is_carried() -> None:
    data = identify.virtual_rig(_plant(), _programs(), seed=3)
    fmap = identify.fit_force_map(data)
    with_map = identify.fit_hysteresis(data, force_map=fmap)
    exact = identify.fit_hysteresis(data, force_map=identify.fit_force.force_map_of(fmap))
    np.testing.assert_allclose(with_map.values, exact.values)
    assert np.all(with_map.std_errors > exact.std_errors)
    assert with_map.fixed == {"elements": 8.0, "reference_pressure": 5e5}
    assert [t.label for t in with_map.traces] == [p.name for p in _hysteresis_programs()]


@pytest.fixture(scope="module")
def model() -> identify.RigModel:
    progs = short_programs() + _hysteresis_programs()
    return identify.identify_rig(identify.virtual_rig(_plant(), progs, seed=1))


def test_identify_rig_carries_it_and_frees_the_friction_of_it(model: identify.RigModel) -> None:
    """With the hysteresis subtracted from the muscle forces the friction and mass fits see the guideway alone
    (without, this plant's friction fit gives a Coulomb force of 70 N, its true 22 N)."""
    assert model.hysteresis is not None and "hysteresis" in model.fits
    d = model.to_dict()
    assert d["hysteresis"]["elements"] == 8 and d["hysteresis"]["reference_pressure"] == 5e5
    truth = identify.truth_of(_plant())
    assert truth["hysteresis"] == HYST
    rows = {r[0]: r for r in identify.comparison(model, truth)}
    for k in ("force", "deflection"):
        _, true, fitted, se, _ = rows[f"hysteresis {k}"]
        assert abs(fitted - true) < 3 * se, rows[f"hysteresis {k}"]
    for k in ("coulomb", "static", "viscous"):
        _, true, fitted, se, _ = rows[f"friction {k}"]
        assert abs(fitted - true) < 4 * se, rows[f"friction {k}"]
    assert abs(d["mass"] - 34.0) < 4 * model.fits["mass"].std_error("mass")
    assert model.warnings() == []
    text = model.summary()
    assert "hysteresis:\n  force" in text and "elements 8, reference_pressure 500000 Pa (fixed)" in text


@pytest.mark.parametrize("section", ["plant", "controller.model"])
def test_the_model_toml_is_a_scenario_table(model: identify.RigModel, section: str) -> None:
    text = model.to_toml(section=section)
    assert "elements = 8\n" in text  # an integer, as the schema wants it
    table = tomllib.loads(text)
    sc = pm_axis.Scenario.from_dict(table)
    got = sc["plant"] if section == "plant" else sc["controller"]["model"]
    assert got["hysteresis"] == pytest.approx(model.to_dict()["hysteresis"])
    inner = table["plant"] if section == "plant" else table["controller"]["model"]
    base = pm_axis.Scenario.builtin("rig")
    if section == "plant":
        back = base.replace(plant=inner)
        assert back["plant"]["hysteresis"] == got["hysteresis"]
    else:
        back = base.replace(controller={"model": inner})
        assert back["controller"]["model"]["hysteresis"] == got["hysteresis"]


def test_a_rig_without_hysteresis_fits_a_slip_force_near_zero() -> None:
    """(`identify_rig` then leaves it out of the model with a note: tests/test_identify_closed_loop.py.)"""
    data = identify.virtual_rig(scenario(CUSTOM_PLANT), _programs(), seed=2)
    fit = identify.fit_hysteresis(data)
    assert abs(fit.value("force")) < 3 * fit.std_error("force")
    assert identify.hysteresis_of(fit)["force"] >= 0.0


def test_bad_input_is_named() -> None:
    sc = _plant()
    with pytest.raises(pm_axis.InvalidInput, match="no hysteresis test among the experiments"):
        identify.fit_hysteresis(identify.virtual_rig(sc, [p for p in short_programs() if p.purpose == "force_map"]))
    forces = [p for p in short_programs() if p.purpose == "force_map"]
    one_cycle = identify.experiments(hysteresis_tests=((0.12, 1.0),), hysteresis_amplitudes=(0.01,))
    few = [p for p in one_cycle if p.purpose == "hysteresis"][:1]
    data = identify.virtual_rig(sc, forces + few)
    with pytest.raises(pm_axis.InvalidInput, match="2 contraction reversals in all the hysteresis tests, at least 4"):
        identify.fit_hysteresis(data)
    # a bench run of the purpose that only holds the contraction: no reversal at all
    held = [p for p in short_programs() if p.purpose == "force_map"][2]
    still = identify.Program("still", "hysteresis", "bench", held.t, dict(held.columns), muscle=held.muscle)
    with pytest.raises(pm_axis.InvalidInput, match="no contraction reversal in the hysteresis tests \\(still\\)"):
        identify.fit_hysteresis(identify.virtual_rig(sc, forces + [still]))
    # non-finite readings (arrays changed after the checks of RigData)
    good = identify.virtual_rig(sc, forces + _hysteresis_programs()[:2])
    bad = good[-1]
    assert bad.force is not None
    bad.force[5000] = np.nan
    with pytest.raises(pm_axis.InvalidInput, match=f"experiment '{bad.name}': column force: nan at row 5000"):
        identify.fit_hysteresis(good)
    with pytest.raises(pm_axis.InvalidInput, match="column force: nan at row 7"):
        arrays = good[0].arrays()
        arrays["force"][7] = np.nan
        identify.RigData.from_arrays("x", "hysteresis", arrays, muscle="l")
    arrays = good[0].arrays()
    del arrays["force"]
    with pytest.raises(pm_axis.InvalidInput, match="column force: missing \\(a hysteresis test needs the load-cell"):
        identify.RigData.from_arrays("x", "hysteresis", arrays, muscle="l")
    # a vented muscle moved
    moved = _hysteresis_programs()[0]
    vented = identify.Program(
        "vented", "hysteresis", "bench", moved.t, {**moved.columns, "s_l": 0 * moved.t}, muscle=moved.muscle
    )
    with pytest.raises(pm_axis.InvalidInput, match="experiment 'vented': the muscle is vented while the carriage"):
        identify.fit_hysteresis(identify.virtual_rig(sc, forces + [vented]))
    good = identify.virtual_rig(sc, forces + _hysteresis_programs()[:2])
    with pytest.raises(pm_axis.InvalidInput, match="elements: must be an integer in 1..64, got 0"):
        identify.fit_hysteresis(good, elements=0)
    with pytest.raises(pm_axis.InvalidInput, match="reference_pressure: must be within"):
        identify.fit_hysteresis(good, reference_pressure=-1.0)
    with pytest.raises(pm_axis.InvalidInput, match="force_map: no force test among the experiments"):
        identify.fit_hysteresis(good[-2:])
    with pytest.raises(pm_axis.InvalidInput, match="force_map: fbar and f must be 4 finite coefficients each"):
        identify.fit_hysteresis(good, force_map={"fbar": [1e-3, 0.0, 0.0], "f": [0.0] * 4})
    # hysteresis tests with closed-loop runs alone (no force test): refused by identify_rig
    motion = [p for p in short_programs() if p.purpose in ("friction", "mass")]
    with pytest.raises(pm_axis.InvalidInput, match="hysteresis tests need the force map of force tests"):
        identify.identify_rig(identify.virtual_rig(sc, motion + _hysteresis_programs()[:1]))
