"""Friction feedforward (`[controller.model] friction`): the flat inputs (47) add the friction of the reference
velocity, the NMPC predicts with the friction of the predicted velocity and the observer estimates what remains,
all with the model's friction smoothed at zero velocity (tanh(v/0.01)).

Measured on the built-in scenarios (paper settings, sensor seed 0; docs/effects.md has the whole table):

- holding the position through the two mean-pressure moves (10-11.9 s and 16.6-18.5 s, carriage at rest): on
  `rig` max |e_x| 0.126 mm without, 0.041 mm with the model's friction; on `rig_hard` 0.095 against 0.036 mm;
  with twice the true friction in the model still 0.027 mm on `rig`;
- max |e_x| over the run: `rig_hard` 1.630 against 1.418 mm; on `rig` 1.056 against 1.073 mm: its largest
  error comes in the first deceleration from the force-map mismatch, which the feedforward does not touch, and
  the friction the observer no longer sees partly offset it there;
- twice the true friction in the model (a wrong one) stays stable and close: `rig` 1.089 mm.

Deterministic (seeded sensor noise, no wall clock)."""

import numpy as np
import pytest

from pm_axis import InvalidInput, Scenario, simulate

RIG_FRICTION = {"coulomb": 15.0, "static": 20.0, "stribeck_velocity": 0.02, "viscous": 50.0}
DOUBLED = {"coulomb": 30.0, "static": 40.0, "stribeck_velocity": 0.02, "viscous": 100.0}


def run(name: str, friction: object = False, preset: str = "paper"):
    return simulate(Scenario.builtin(name).replace(controller={"preset": preset, "model": {"friction": friction}}))


def hold_error_mm(r) -> float:
    """max |e_x| (mm) while the carriage is held through the paper trajectory's two mean-pressure moves."""
    e = np.abs(r.x - r.x_ref) * 1e3
    held = ((r.t >= 10.0) & (r.t < 11.9)) | ((r.t >= 16.6) & (r.t < 18.5))
    return float(e[held].max())


@pytest.fixture(scope="module")
def rig():
    return {"none": run("rig"), "true": run("rig", True), "doubled": run("rig", DOUBLED)}


def test_true_is_the_plants_default_friction():
    sc = Scenario.builtin("rig").replace(controller={"model": {"friction": True}})
    d = sc.to_dict()
    assert d["controller"]["model"]["friction"] == d["plant"]["friction"] == RIG_FRICTION


def test_the_model_friction_holds_the_carriage_through_mean_pressure_moves(rig):
    without, with_ = hold_error_mm(rig["none"]), hold_error_mm(rig["true"])
    assert without > 0.1, without
    assert with_ < without / 2.5, (without, with_)
    # A wrong friction (twice the true one) holds as well.
    assert hold_error_mm(rig["doubled"]) < without / 2.5


def test_rig_hard_max_error_drops_by_a_tenth():
    without = run("rig_hard").metrics["max_abs_ex_mm"]
    with_ = run("rig_hard", True).metrics["max_abs_ex_mm"]
    assert with_ < 0.9 * without, (without, with_)
    assert hold_error_mm(run("rig_hard", True)) < 0.5 * hold_error_mm(run("rig_hard"))


def test_rig_max_error_is_set_elsewhere_and_a_wrong_friction_stays_close(rig):
    """On `rig` the max |e_x| is the first deceleration's (force-map mismatch): within 3 % with the model's
    friction, within 5 % with twice it; the rms error drops."""
    m = {k: r.metrics for k, r in rig.items()}
    base = m["none"]["max_abs_ex_mm"]
    assert abs(m["true"]["max_abs_ex_mm"] / base - 1.0) < 0.03, m
    assert abs(m["doubled"]["max_abs_ex_mm"] / base - 1.0) < 0.05, m
    assert m["true"]["rms_ex_mm"] < m["none"]["rms_ex_mm"]
    assert not any(r["end_stop_hit"] for r in m.values())


def test_the_observer_estimates_what_the_model_friction_leaves(rig):
    """The estimate's rms while moving shrinks: the friction is in the model, not in F_U_hat."""

    def rms_moving(r):
        moving = np.abs(np.gradient(r.x_ref, r.t)) > 0.05
        return float(np.sqrt(np.mean(r.f_hat[moving] ** 2)))

    assert rms_moving(rig["true"]) < rms_moving(rig["none"]), (rms_moving(rig["true"]), rms_moving(rig["none"]))


def test_runs_are_deterministic(rig):
    again = run("rig", True)
    for a in ("x", "f_hat", "valve_l", "valve_r"):
        assert np.array_equal(getattr(again, a), getattr(rig["true"], a)), a
    assert again.metrics == rig["true"].metrics


def test_false_is_the_default_model():
    a, b = simulate(Scenario.builtin("rig")), run("rig", False)
    assert np.array_equal(a.x, b.x) and a.metrics == b.metrics


@pytest.mark.parametrize(
    ("friction", "key"),
    [
        ({"coulomb": -1.0}, "controller.model.friction.coulomb"),
        ({"static": 2e4}, "controller.model.friction.static"),
        ({"stribeck_velocity": 0.0}, "controller.model.friction.stribeck_velocity"),
        ({"viscous": -5.0}, "controller.model.friction.viscous"),
        # within the ranges, but too steep for the NMPC's 5 ms Euler step
        ({"static": 200.0}, "controller.model.friction"),
        ({"viscous": 1e4}, "controller.model.friction"),
        ("yes", "controller.model.friction"),
    ],
)
def test_bad_model_friction_is_invalid_input_naming_the_key(friction, key):
    with pytest.raises(InvalidInput) as e:
        Scenario.builtin("rig").replace(controller={"model": {"friction": friction}})
    assert str(e.value).startswith(f"{key}:"), str(e.value)
