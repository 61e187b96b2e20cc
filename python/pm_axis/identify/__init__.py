"""Identification of a test rig: the muscles' force (4) and volume (2) maps, the valves of the pressure
dynamics (3), and the carriage's friction and mass (5), from recorded experiments; the muscles' force
hysteresis from contraction reversals on the force bench.

Workflow: `experiments` gives the test programs as data; run them on the rig (or on `virtual_rig`, a
scenario's simulated plant) and record one `RigData` each; `identify_rig` fits everything and returns a
`RigModel` whose `to_dict()` / `to_toml()` are the model keys of a scenario's ``[plant]`` (or of the
controller's model). Nonlinear fits need scipy (the ``identify`` extra).

Standard errors (`FitResult.std_errors`, `RigModel.std_errors`) assume that the model is the rig's, so that
the residuals are measurement noise, independent from point to point (the friction and mass windows share no
sample) though not necessarily of one variance (the covariance is the sandwich estimate from the residuals),
that no regressor carries noise of its own (the force map, whose regressors hold the measured pressure, is
fitted with instrumental variables), and that each fit is linear enough near its optimum. They carry the
uncertainty of the fits a fit uses (the volume map's into the valve's, the force map's into friction and mass,
whose covariance is joint). On a virtual rig whose plant is the model, (fit - true) / std error then spreads
close to a standard normal over noise seeds (`tests/test_identify_fits.py` checks 20 seeds of two plants;
docs/identify.md has the details). On a rig with effects the model lacks (hysteresis, delays, a supply that
sags) they do not hold: `RigModel.warnings` flags a fit whose residuals are not white (a lag-1 autocorrelation
far from 0) or whose values sit outside the model's assumptions (static friction below Coulomb's, a value at a
bound), and ``pm-axis identify`` prints these warnings.

Without a load cell (recordings of the runner: closed-loop runs of a free carriage), `identify_rig` fits what
motion determines, jointly: the force map's part that the force difference F_l - F_r holds (Fbar and the
part of f odd about mid-stroke; f's even part cancels and stays the datasheet's) and the friction, with the
mass fixed (motion sees force / mass only), and leaves the volume map and valve out of the model unless their
experiments are there too (`fit_force_difference`, docs/identify.md "From recordings").

The hysteresis tests (purpose ``hysteresis``: a filled muscle on the force bench, its valve closed, the
carriage driven through contraction reversals of several amplitudes) give the slip force and deflection of the
plant's Maxwell-slip model at a fixed element count and reference pressure (`fit_hysteresis`, on the force
tests' map); `fit_hysteresis_of` runs them on a scenario's virtual rig and returns the table of
``[controller.model] hysteresis`` (docs/identify.md "Force hysteresis").
"""

from .compare import comparison, force_difference_error, force_map_error, format_table, truth_of, volume_error
from .fit_force import fit_force_map
from .fit_force_motion import fit_force_difference
from .fit_hysteresis import fit_hysteresis, fit_hysteresis_of, hysteresis_of
from .fit_motion import fit_friction, fit_mass
from .fit_result import FitResult, Trace
from .fit_valve import fit_valve
from .fit_volume import DATASHEET_VOLUME, fit_volume_map
from .programs import Program, experiments
from .rig_model import MODEL_KEYS, RigModel, as_plant, identify_rig
from .rigdata import COLUMNS, RigData
from .virtual_rig import closed_loop_setup, virtual_rig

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
    "closed_loop_setup",
    "comparison",
    "experiments",
    "fit_force_difference",
    "fit_force_map",
    "fit_friction",
    "fit_hysteresis",
    "fit_hysteresis_of",
    "fit_mass",
    "fit_valve",
    "fit_volume_map",
    "force_difference_error",
    "force_map_error",
    "format_table",
    "hysteresis_of",
    "identify_rig",
    "truth_of",
    "virtual_rig",
    "volume_error",
]
