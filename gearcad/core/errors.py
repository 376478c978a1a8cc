"""Domain errors. Each carries a one-line message that names the parameter and the limit."""


class GearcadError(Exception):
    """Base class: the CLI prints the message on one line and exits with code 2."""


class DesignError(GearcadError, ValueError):
    """A template key is missing, unknown, of the wrong type or outside its domain."""


class SolveError(GearcadError, RuntimeError):
    """The conjugate solve found no usable result (for example no contact on a flank)."""


class BuildError(GearcadError, RuntimeError):
    """A solid could not be built or failed validation; names the part and the key."""


def one_line(exc: BaseException, limit: int = 200) -> str:
    """An exception's message as one line: its first non-empty line, whitespace folded, at most
    ``limit`` characters; its type name when it has no message."""
    lines = [ln for ln in str(exc).splitlines() if ln.strip()]
    text = " ".join(lines[0].split()) if lines else type(exc).__name__
    return text if len(text) <= limit else text[:limit - 3] + "..."
