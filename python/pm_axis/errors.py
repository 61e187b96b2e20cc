"""The exceptions of pm-axis ; the Rust core raises these through the binding."""


class PmAxisError(Exception):
    """Base class of every pm-axis error."""


class InvalidInput(PmAxisError, ValueError):
    """A bad argument, configuration value or measurement; the message names the field."""


class SolverError(PmAxisError, RuntimeError):
    """A numerical failure that valid input should not produce."""
