"""Rings of float64 rows that a writer fills without waiting: in process memory, or shared between processes.

The writer stores one row at ``(written & mask) * width`` and then advances
``written``: no lock, no allocation, nothing that can block.  The reader
(:meth:`RowRing.take`) takes the rows written since its last take.  When it
falls more than the ring's length behind, the oldest rows are overwritten and
counted as lost (drop-oldest); a row the writer overwrote while it was being
copied is discarded the same way, so a taken row is never torn.

:class:`SharedRing` keeps the rows in an anonymous memory file
(``os.memfd_create``) mapped by both processes: the scan process writes, the
housekeeping process (:mod:`rtctl.housekeeping`) reads, inheriting the file's
descriptor (``pass_fds``).  Nothing has a name, so nothing is left behind by a
SIGKILL of either side.  Its header holds int64 words: rows written, rows read
(the reader's, for the writer's lossless wait), the housekeeping side's
heartbeat, "finished" (the count of rows once the final one is written, set
just before it is counted) and the final state code.
"""

from __future__ import annotations

import mmap
import os

#: header words of a SharedRing (int64 each)
WRITTEN, READ, HEARTBEAT, FINISHED, FINAL_STATE = range(5)
HEADER_WORDS = 8
HEADER_BYTES = 8 * HEADER_WORDS


class RowRing:
    """The reader's side of a ring of ``capacity`` rows (a power of two) of ``width`` float64 columns.

    Subclasses provide ``data`` (a sliceable buffer of doubles whose slices have
    ``tobytes``), ``written`` (the writer's counter) and ``_read``.
    """

    def _size(self, width: int, capacity: int) -> None:
        if capacity & (capacity - 1):
            raise ValueError(f"capacity must be a power of two, found {capacity}")
        self.width = width
        self.capacity = capacity
        self.mask = capacity - 1
        #: rows lost because the reader fell behind
        self.lost = 0

    def take(self) -> tuple[bytes, int]:
        """The rows written since the last take, oldest first, as bytes; and how many rows."""
        end = self.written
        start = max(self._read, end - self.capacity + 1)
        chunks = []
        first, last = start & self.mask, end & self.mask
        if end - start > 0:
            if first < last:
                chunks.append(self.data[first * self.width:last * self.width])
            else:
                chunks.append(self.data[first * self.width:])
                chunks.append(self.data[:last * self.width])
        payload = b"".join(chunk.tobytes() for chunk in chunks)
        after = self.written
        # rows the writer may have started to overwrite during the copy: index < after - capacity + 1
        torn = max(0, after - self.capacity + 1 - start)
        self.lost += (start - self._read) + min(torn, end - start)
        self._read = end
        rows = end - start
        if torn:
            keep = max(0, rows - torn)
            payload = payload[(rows - keep) * self.width * 8:]
            rows = keep
        return payload, rows


class SharedRing(RowRing):
    """A :class:`RowRing` in an anonymous shared memory file.

    :meth:`create` makes one (the scan process); :meth:`attach` maps the same
    file from its descriptor (the housekeeping process).  ``header`` is the
    int64 view of the header words, ``data`` the float64 view of the rows.
    """

    def __init__(self, fd: int, width: int, capacity: int) -> None:
        self._size(width, capacity)
        self.fd = fd
        self.nbytes = HEADER_BYTES + 8 * width * capacity
        self._map = mmap.mmap(fd, self.nbytes)
        view = memoryview(self._map)
        self.header = view[:HEADER_BYTES].cast("q")
        self.data = view[HEADER_BYTES:].cast("d")
        #: the writer's target of ``struct.pack_into`` (the mapping itself)
        self.buffer = self._map

    @classmethod
    def create(cls, width: int, capacity: int, name: str = "rtctl-rows") -> SharedRing:
        """A new zeroed ring; its descriptor is inheritable (``pass_fds``)."""
        fd = os.memfd_create(name, 0)
        os.ftruncate(fd, HEADER_BYTES + 8 * width * capacity)
        return cls(fd, width, capacity)

    @property
    def written(self) -> int:
        return self.header[WRITTEN]

    @property
    def _read(self) -> int:
        return self.header[READ]

    @_read.setter
    def _read(self, value: int) -> None:
        self.header[READ] = value

    def close(self) -> None:
        """Unmap and close the descriptor (idempotent)."""
        if self.fd is None:
            return
        self.header.release()
        self.data.release()
        self._map.close()
        os.close(self.fd)
        self.fd = None
