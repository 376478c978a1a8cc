"""Domain errors. Each carries a one-line message that names the parameter and the limit."""


class GearcadError(Exception):
    """Base class: the CLI prints the message on one line and exits with code 2."""


class DesignError(GearcadError, ValueError):
    """A template key is missing, unknown, of the wrong type or outside its domain."""


class SolveError(GearcadError, RuntimeError):
    """The conjugate solve found no usable result (for example no contact on a flank)."""


class BuildError(GearcadError, RuntimeError):
    """A solid could not be built or failed validation; names the part and the key."""
