"""Every error siad-sim raises on purpose, in one module.

Each carries a one-line message that says what was wrong, where (file and key, option,
node and parameter, or path) and what is accepted, so that the command line prints it as
one line without a traceback. The exit status follows the class:

- ConfigurationError and its subclasses: bad input, exit status 2;
- IntegrationError, FlightSoftwareError, RecordingError and other SiadSimError: a failure of
  a run, exit 1.

This module imports nothing from the rest of the package, so every layer (the physics
core included) can use it.
"""


class SiadSimError(Exception):
    """Base class of all errors siad-sim raises on purpose."""


class ConfigurationError(SiadSimError, ValueError):
    """A parameter, option or input file is missing, malformed or out of range (exit 2)."""


class UsageError(ConfigurationError):
    """Bad command-line input that no schema entry describes (exit 2)."""


class TableError(ConfigurationError):
    """A data table cannot be loaded or violates its format rules."""


class BagError(ConfigurationError):
    """A path is not a readable siad-sim recording (missing, not a bag, truncated, corrupt)."""


class ParameterError(ConfigurationError):
    """A ROS node parameter is missing, of the wrong type or out of range (node exit 2)."""


class RecordingError(SiadSimError):
    """A recording cannot be written (disk full, I/O error); what was written is kept (exit 1)."""


class IntegrationError(SiadSimError, RuntimeError):
    """The numerical integration failed (solver failure or non-finite state)."""


class FlightSoftwareError(SiadSimError):
    """The flight software under test broke the interface contract (a named fault, exit 1)."""


def one_line(text: str) -> str:
    """TEXT as one printable line for stderr: line breaks, other control characters and lone
    surrogates (a file name's undecodable bytes) shown as escapes, the rest kept. A message
    quotes what the user gave (a path, a key, an option's value), which can hold any of them."""
    out = []
    for char in str(text):
        code = ord(char)
        if char.isprintable() and not 0xD800 <= code <= 0xDFFF:
            out.append(char)
        elif char == "\t":
            out.append(" ")
        else:
            out.append(repr(char)[1:-1] if code < 0x10000 else f"\\U{code:08x}")
    return "".join(out)
