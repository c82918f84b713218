"""The scan's hand-off to the dashboard: a preallocated ring of rows that never waits.

The scan thread writes one row per cycle (cycle, scan time, wake-up latency,
program time, then the trend signals) by index into an ``array('d')`` and
then advances a counter; the bridge thread takes the rows written since its
last take, drop-oldest (:class:`~rtctl.scan.rings.RowRing`).
"""

from __future__ import annotations

from array import array

from rtctl.scan.rings import RowRing

#: leading columns of every row, before the trend signals
ROW_HEAD = ("cycle", "t", "latency_ns", "program_ns")


class FeedRing(RowRing):
    """Rows of float64, ``width`` columns, ``capacity`` rows (a power of two), in this process.

    The writer is :meth:`rtctl.web.dashboard.WebDashboard.on_cycle`, which
    stores into :attr:`data` at ``(written & mask) * width`` and then
    increments :attr:`written`.
    """

    def __init__(self, width: int, capacity: int) -> None:
        self._size(width, capacity)
        self.data = array("d", bytes(8 * width * capacity))
        #: rows written so far (the writer's counter)
        self.written = 0
        self._read = 0
