"""pm-axis: nonlinear model predictive control of a linear axis driven by pneumatic muscles.

The reference implementation of Aschemann & Schindele's cascaded controller (NMPC of position and mean
pressure, Lukes' H2-optimal pressure loops, flatness feedforward, disturbance observer) with a Rust core.
SI units everywhere, pressures absolute in Pa.
"""

from . import _core, campaign, lukes
from ._core import Nmpc, desired_pressures
from .errors import InvalidInput, PmAxisError, SolverError
from .plant import Plant
from .runner import CallbackIO, NativeIO, RigServer, Runner, SimIO, UdpIO
from .scenario import BUILTIN_NAMES, Scenario
from .simulation import AxisController, SimResult, simulate
from .supervisor import Supervisor
from .trajectory import Trajectory

__version__ = _core.__version__

__all__ = [
    "AxisController",
    "BUILTIN_NAMES",
    "CallbackIO",
    "InvalidInput",
    "NativeIO",
    "Nmpc",
    "Plant",
    "PmAxisError",
    "RigServer",
    "Runner",
    "Scenario",
    "SimIO",
    "SimResult",
    "SolverError",
    "Supervisor",
    "Trajectory",
    "UdpIO",
    "campaign",
    "lukes",
    "simulate",
    "__version__",
    "desired_pressures",
]
