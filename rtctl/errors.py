"""The error hierarchy of rtctl.

Errors are raised only outside the scan: at load, at start-up and at shutdown.
Inside the scan, faults are values (see :mod:`rtctl.scan.lifecycle`).
Every error subclasses :class:`RtctlError` and a built-in, so callers may catch
either.  ``exit_code`` is what the CLI returns for it.
"""

from __future__ import annotations


class RtctlError(Exception):
    """Root of every error rtctl raises on purpose."""

    exit_code = 1


class ConfigError(RtctlError, ValueError):
    """A profile, a CLI flag or a parameter is wrong; nothing was started.

    The message names the file, line, key path, what was expected and what was
    found, in one line.
    """

    exit_code = 2


class InfeasibleError(ConfigError):
    """A valid configuration that this machine or link cannot carry (period too short)."""


class DesignError(ConfigError):
    """A design (Riccati, Kalman, pole placement) has no valid result for these weights and this model.

    Raised when the problem admits no stabilising solution or a solver's result
    fails its check (:mod:`rtctl.synthesis.checks`); the message names the design
    and its weights and is the same on every platform and BLAS kernel.
    """


class TransportError(RtctlError, OSError):
    """A link could not be opened or configured (raised at start-up only)."""

    exit_code = 3


class RuntimeFault(RtctlError, RuntimeError):
    """The runtime entered its fault state; the message is the fault's reason."""

    exit_code = 4


#: exit code of ``rtctl run`` when its housekeeping process (log, status line, HMI, dashboard) was lost
#: during the run: the scan went on or safe-stopped per ``scan.housekeeping_lost``, with one warning line
HOUSEKEEPING_LOST_EXIT = 5


class FieldError(ConfigError):
    """A settings dataclass refuses a combination of its fields (raised in ``__post_init__``).

    The loader turns it into its one line, at the line of the key named.

    Parameters
    ----------
    key
        Key path below the dataclass, e.g. ``("b",)`` or ``("blocks", 2, "input")``.
    expected
        What the key should hold, in words.
    found
        The value found, or its description in angle brackets (``"<2x3>"``).
    """

    def __init__(self, key: tuple, expected: str, found: object) -> None:
        self.key = tuple(key)
        self.expected = expected
        self.found = found
        where = "".join(f"[{k}]" if isinstance(k, int) else f".{k}" for k in self.key).lstrip(".")
        shown = found if isinstance(found, str) and found.startswith("<") else repr(found)
        super().__init__(f"{where}: expected {expected}, found {shown}")
