"""Shared short test programs and plant sets for the identification tests."""

from __future__ import annotations

from typing import Any

from pm_axis import identify

# A plant matching no preset: its own force map, mass, supply, valve and friction.
CUSTOM_PLANT: dict[str, Any] = {
    "force_map": {"fbar": [2.6e-3, -4.5e-3, -1.5e-2, 3.8e-2], "f": [275.0, 4600.0, -32000.0, 60000.0]},
    "mass": 34.0,
    "supply_pressure": 6.6e5,
    "valve": {"sonic_conductance": 3.1e-8, "critical_ratio": 0.25, "time_constant": 4e-3},
    "friction": {"coulomb": 22.0, "static": 30.0, "stribeck_velocity": 0.03, "viscous": 70.0},
}
RIG_SENSORS = {"position_noise": 2e-6, "velocity_noise": 1e-3, "pressure_noise": 500.0}


def short_programs() -> list[identify.Program]:
    return identify.experiments(
        force_contractions=(0.02, 0.08, 0.15, 0.22, 0.29),
        force_fill_time=2.2,
        force_vent_time=1.5,
        valve_positions=(0.1,),
        volume_move_time=2.0,
        friction_speeds=(0.01, 0.02, 0.05, 0.1, 0.3),
        mass_durations=(0.6, 0.45),
        hysteresis_tests=(),  # tests/test_identify_hysteresis.py has its own
    )


def scenario(plant: dict[str, Any]) -> dict[str, Any]:
    return {"name": "identify-test", "plant": plant, "sensors": RIG_SENSORS}
