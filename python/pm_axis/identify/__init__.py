"""Identification of a test rig: the muscles' force (4) and volume (2) maps, the valves of the pressure
dynamics (3), and the carriage's friction and mass (5), from recorded experiments.

Workflow: `experiments` gives the test programs as data; run them on the rig (or on `virtual_rig`, a
scenario's simulated plant) and record one `RigData` each; `identify_rig` fits everything and returns a
`RigModel` whose `to_dict()` / `to_toml()` are the model keys of a scenario's ``[plant]`` (or of the
controller's model). Nonlinear fits need scipy (the ``identify`` extra).
"""

from .compare import comparison, force_map_error, format_table, truth_of, volume_error
from .fit_force import fit_force_map
from .fit_motion import fit_friction, fit_mass
from .fit_result import FitResult, Trace
from .fit_valve import fit_valve
from .fit_volume import DATASHEET_VOLUME, fit_volume_map
from .programs import Program, experiments
from .rig_model import MODEL_KEYS, RigModel, as_plant, identify_rig
from .rigdata import COLUMNS, RigData
from .virtual_rig import virtual_rig

__all__ = [
    "COLUMNS",
    "DATASHEET_VOLUME",
    "FitResult",
    "MODEL_KEYS",
    "Program",
    "RigData",
    "RigModel",
    "Trace",
    "as_plant",
    "comparison",
    "experiments",
    "fit_force_map",
    "fit_friction",
    "fit_mass",
    "fit_valve",
    "fit_volume_map",
    "force_map_error",
    "format_table",
    "identify_rig",
    "truth_of",
    "virtual_rig",
    "volume_error",
]
