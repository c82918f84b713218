"""A transport that fails the exchanges it is told to fail, for tests of the I/O fault policy.

:class:`FaultInjector` wraps any transport and passes every read and write to
it, except those a test asked to fail: they return the
:class:`~rtctl.transports.base.Status` a failing field link returns (a
timeout, a CRC error, a lost link ...), or a read is OK but delivers NaN, so
the executor's fault policy (hold, safe outputs, fault, reconnect) reacts
exactly as in the field.  :mod:`rtctl.testing` builds its sessions on it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from rtctl.transports.base import Status, Transport

#: what can be injected: a Status a failing link returns, or ``"nan"``
FAULT_KINDS = ("timeout", "crc_error", "stale", "disconnected", "not_open", "device_exception", "nan")


class FaultInjector(Transport):
    """A transport that passes every exchange to ``inner`` except the ones it is told to fail.

    A failed read still reads ``inner`` (a simulated plant goes on sampling) but
    delivers nothing; a failed write does not reach ``inner`` (the device keeps the
    last command).
    """

    def __init__(self, inner: Transport) -> None:
        super().__init__(inner.input_names, inner.output_names)
        self.inner = inner
        self.name = inner.name
        self._scratch = [0.0] * len(inner.input_names)
        #: [kind, scans left (-1: until restored), channel indices] for reads and for writes
        self.read_fault: list | None = None
        self.write_fault: list | None = None

    def fail(self, kind: str, scans: int, on: str, channels: tuple[int, ...]) -> None:
        """Fail the next ``scans`` reads, writes or both (-1: until :meth:`restore`).

        ``kind`` is one of :data:`FAULT_KINDS`; ``"nan"`` (reads only) delivers NaN on the
        input indices ``channels`` with the Status OK.  Checked by the caller.
        """
        if on in ("read", "both"):
            self.read_fault = [kind, scans, channels]
        if on in ("write", "both"):
            self.write_fault = [kind, scans, channels]

    def restore(self) -> None:
        """End every injected fault; a lost link reconnects at the executor's next attempt."""
        self.read_fault = None
        self.write_fault = None

    def _open(self) -> None:
        self.inner.open()

    def _close(self) -> None:
        self.inner.close()

    def _read(self, t: float, raw_inputs: list[float]) -> Status:
        scratch = self._scratch
        status = self.inner.read(t, scratch)
        fault = self._take(self.read_fault)
        if fault is None or status:
            if not status:
                raw_inputs[:] = scratch
            return status
        if fault[0] == "nan":
            raw_inputs[:] = scratch
            for index in fault[2]:
                raw_inputs[index] = math.nan
            return Status.OK
        return Status[fault[0].upper()]

    def _write(self, t: float, raw_outputs: Sequence[float]) -> Status:
        fault = self._take(self.write_fault)
        if fault is None:
            return self.inner.write(t, raw_outputs)
        return Status[fault[0].upper()]

    @staticmethod
    def _take(fault: list | None) -> list | None:
        if fault is None or fault[1] == 0:
            return None
        if fault[1] > 0:
            fault[1] -= 1
        return fault

    def reconnect(self) -> bool:
        """Fails while an injected lost link lasts; then the inner transport reconnects."""
        for fault in (self.read_fault, self.write_fault):
            if fault is not None and fault[1] != 0 and fault[0] in ("disconnected", "not_open"):
                return False
        return self.inner.reconnect()

    def start_exchange(self) -> None:
        self.inner.start_exchange()

    def exchange_time(self) -> float:
        return self.inner.exchange_time()

    def describe(self) -> str:
        return self.inner.describe()

    def detail(self) -> str:
        return self.inner.detail()
