"""The transport contract every link (sim, Modbus, CAN, serial) fulfils.

The public methods do the shared work (open/closed bookkeeping, status
counting); a backend fills the protected hooks ``_open``, ``_read``,
``_write``, ``_close`` (the python-can ``BusABC.recv`` / ``_recv_internal``
pattern).

Inside the scan a transport never raises: ``read`` and ``write`` return a
:class:`Status`, and the executor applies the profile's fault policy.  Only
``open`` raises (:class:`~rtctl.errors.TransportError`), before the loop starts.
"""

from __future__ import annotations

import abc
import enum
from collections.abc import Sequence

from rtctl.profile.record import record


class Status(enum.IntEnum):
    """Outcome of one read or write.  ``OK`` is 0 so ``if status:`` means trouble."""

    OK = 0
    TIMEOUT = 1
    CRC_ERROR = 2
    STALE = 3
    DISCONNECTED = 4
    NOT_OPEN = 5
    DEVICE_EXCEPTION = 6
    #: set by the executor, not a transport: a read that was OK delivered NaN or +-inf
    NON_FINITE = 7


@record
class Shutdown:
    """What the link's last write at close achieved: the safe outputs and the drive's disable.

    Attributes
    ----------
    confirmed
        The device acknowledged the write within the link's stated bound.
    enabled
        The device's last reply says it is still enabled (True), disabled
        (False), or the link has no such word or it was not read back (None;
        ``text`` says which).
    text
        One line for the run's end: what was written, whether and when the
        device confirmed it, its last state.
    """

    confirmed: bool
    enabled: bool | None
    text: str


class Transport(abc.ABC):
    """One link that fills ``raw_inputs`` and sends ``raw_outputs`` once per scan.

    Parameters
    ----------
    input_names, output_names
        The profile's channel names, in process-image order.  ``read`` fills a
        list of ``len(input_names)`` raw values; ``write`` takes
        ``len(output_names)`` raw values.
    """

    #: registry name, e.g. ``"sim"``, ``"modbus-tcp"``
    name: str = "abstract"

    def __init__(self, input_names: Sequence[str], output_names: Sequence[str]) -> None:
        self.input_names = tuple(input_names)
        self.output_names = tuple(output_names)
        self.is_open = False
        #: number of reads/writes per Status, indexed by the Status value
        self.counts = [0] * len(Status)
        #: set by ``close`` on a link with a drive to disable (None: nothing to confirm)
        self.shutdown: Shutdown | None = None

    # -- public surface -------------------------------------------------------------
    def open(self) -> None:
        """Open the link; raises TransportError when it cannot.  Idempotent."""
        if not self.is_open:
            self._open()
            self.is_open = True

    def read(self, t: float, raw_inputs: list[float]) -> Status:
        """Fill ``raw_inputs`` with the values at time ``t`` (s since start)."""
        status = self._read(t, raw_inputs) if self.is_open else Status.NOT_OPEN
        self.counts[status] += 1
        return status

    def write(self, t: float, raw_outputs: Sequence[float]) -> Status:
        """Send ``raw_outputs`` at time ``t`` (s since start)."""
        status = self._write(t, raw_outputs) if self.is_open else Status.NOT_OPEN
        self.counts[status] += 1
        return status

    def reconnect(self) -> bool:
        """Try once to re-establish a lost link; True when it is up again."""
        try:
            self._close()
            self.is_open = False
            self.open()
        except OSError:
            return False
        return True

    def close(self) -> None:
        """Close the link.  Idempotent; never raises."""
        if self.is_open:
            self.is_open = False
            self._close()

    def start_exchange(self) -> None:
        """Cyclic exchange begins now: arm the device's own watchdog of the runtime (if the link has one).

        Called by the executor right before its first cycle, not at ``open``:
        the start-up between the two (feasibility probe, real-time set-up) is
        longer than a drive's watchdog time.  A transport re-arms after a
        reconnect by itself.  Raises TransportError when the device refuses.
        """

    def exchange_time(self) -> float:
        """Time in s one scan's read + write takes on this link (for feasibility checks)."""
        return 0.0

    def describe(self) -> str:
        """One line naming the link and where it goes, for status and errors."""
        return self.name

    def detail(self) -> str:
        """The device's last exception or fault status, named by its code ("" when none), for fault messages."""
        return ""

    def __enter__(self) -> "Transport":
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- hooks for backends -----------------------------------------------------------
    @abc.abstractmethod
    def _open(self) -> None: ...

    @abc.abstractmethod
    def _read(self, t: float, raw_inputs: list[float]) -> Status: ...

    @abc.abstractmethod
    def _write(self, t: float, raw_outputs: Sequence[float]) -> Status: ...

    @abc.abstractmethod
    def _close(self) -> None: ...
