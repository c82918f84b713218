"""The data logger behind ``--log FILE``: a ring buffer the scan fills, a thread that drains it.

In the scan (``on_cycle``) one row -- time, cycle number, the selected
process-image channels, the program's trace signals, the values actually
written to the drive and the per-cycle scan figures -- is packed into a
preallocated ``array('d')`` ring.  Nothing is formatted, locked or allocated
there beyond a few small ints.  When the ring is full the row is dropped and
counted, the scan never waits.

What the drive received is recorded beside what the program asked for: the
output columns hold the program's outputs, the ``NAME.written`` columns the
SI values sent after limits, hold or safe, and ``status`` says which
(:class:`~rtctl.scan.lifecycle.CycleStatus`: 0 ok, 1 held, 2 safe, 3 stopped,
4 fault), ``io`` the kind of a bad read or write
(:class:`~rtctl.transports.base.Status`: 1 timeout ... 7 non-finite
measurement), ``overrun`` the release slots skipped before the cycle because
the previous one overran.  The last row is the safe outputs written on
leaving ACTIVE; the end marker says how the run ended (state, reason,
cycles, duration).

A background thread wakes every ``log.flush`` seconds, copies the new rows out
and appends them to the file, in one of two formats chosen by the extension:

``.csv``
    ``# rtctl-log {json}`` metadata line, one header line ``name [unit],...``,
    one line per cycle (shortest round-trip ``repr`` of each float), and on a
    clean stop an ``# end {json}`` line with the row and drop counts.
``.rlog``
    fixed records of float64, little-endian, after a JSON header (see
    :mod:`rtctl.log.fileformat`); compact and about 20x cheaper to write.

On ``stop`` (after the executor has written the safe outputs, also on SIGTERM)
the rest is drained, the end marker written and the file fsync'ed, so the log
is complete; after SIGKILL it is valid up to the last flush (the reader drops
a partial last row).

In ``rtctl run`` the recorder runs in the housekeeping process
(:mod:`rtctl.housekeeping`), against its mirror of the executor fed from the
scan's rows in shared memory; a SIGKILL of the scan process then loses nothing
the ring held, and the end marker says ``state: lost``.

Under an executor the run's events (fault, stop, overruns, I/O holds, online
changes, refusals, acknowledges) are written with the rows, see
:mod:`rtctl.log.events`.
"""

from __future__ import annotations

import math
import os
import struct
import threading
import time
from array import array
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rtctl.errors import ConfigError
from rtctl.log import fileformat
from rtctl.log.events import RunEvents, sidecar
from rtctl.profile.schema import LogConfig
from rtctl.scan.lifecycle import State

#: rows formatted per string operation, and the pause after each, so the drain
#: thread never holds the interpreter lock for long while the scan waits for it
_CSV_ROWS_PER_BATCH = 32
_YIELD = 0.0002


#: per-cycle status recorded from the executor: column -> (attribute, unit); see the module docstring
STATUS_FIGURES = {"status": ("cycle_status", "1"), "io": ("cycle_io", "1"), "overrun": ("overrun_slots", "1")}
#: per-cycle scan figures recorded from the executor: column -> (attribute, unit)
SCAN_FIGURES = {**STATUS_FIGURES, "latency": ("last_latency_ns", "ns"), "program_time": ("last_program_ns", "ns")}
#: the ring's size limit, bytes (log.buffer beyond it is cut: 600 s at 100 us of many columns would be GBs)
MAX_RING_BYTES = 256 * 1024 * 1024
#: suffix of the columns holding what was written to each output channel
WRITTEN = ".written"


class Column:
    """One recorded signal: where it is read from in the scan, its name and unit."""

    __slots__ = ("name", "unit", "kind", "values", "index", "owner", "attribute")

    def __init__(self, name: str, unit: str, kind: str, values: list | None = None, index: int = 0,
                 owner: Any = None, attribute: str = "") -> None:
        self.name = name
        self.kind = kind
        self.unit = unit
        self.values = values
        self.index = index
        self.owner = owner
        self.attribute = attribute


def available_columns(image, program, stats: Any = None,
                      stats_fields: Mapping[str, tuple[str, str]] | None = None,
                      units: Mapping[str, str] | None = None, written: list | None = None) -> list[Column]:
    """Every signal a log can record, in file order.

    Parameters
    ----------
    image
        The process image; its input and output lists are read by index.
    program
        The running program; its ``trace`` list is read by index and its
        optional ``trace_units`` (name -> SI dimension) label the columns.
    stats, stats_fields
        An object with per-cycle scan figures and ``{column: (attribute, unit)}``
        (e.g. ``{"latency": ("last_latency_ns", "ns")}``).
    units
        Channel name -> SI dimension (from the profile's ``io`` channels).
    written
        The SI values sent to the drive, per output channel (the executor's
        ``applied``): recorded as ``NAME.written``.
    """
    units = dict(units or {})
    trace_units = dict(getattr(program, "trace_units", {}) or {})
    columns: list[Column] = []
    for i, name in enumerate(image.input_names):
        columns.append(Column(name, units.get(name, "1"), "input", image.inputs, i))
    for i, name in enumerate(image.output_names):
        columns.append(Column(name, units.get(name, "1"), "output", image.outputs, i))
    taken = {c.name for c in columns} | {"t", "cycle"}
    for i, name in enumerate(program.trace_names):
        label = name if name not in taken else f"trace.{name}"
        columns.append(Column(label, trace_units.get(name, "1"), "trace", program.trace, i))
        taken.add(label)
    if written is not None:
        for i, name in enumerate(image.output_names):
            columns.append(Column(name + WRITTEN, units.get(name, "1"), "written", written, i))
    for label, (attribute, unit) in (stats_fields or {}).items():
        if stats is not None and hasattr(stats, attribute):
            kind = "status" if label in STATUS_FIGURES else "scan"
            columns.append(Column(label, unit, kind, owner=stats, attribute=attribute))
    return columns


def check_signals(signals: Sequence[str], image, program) -> None:
    """ConfigError when ``log.signals`` names a column a run of ``program`` cannot record (start-up check)."""
    from types import SimpleNamespace

    figures = SimpleNamespace(**{attribute: 0 for attribute, _ in SCAN_FIGURES.values()})
    _select(available_columns(image, program, figures, SCAN_FIGURES, written=[0.0] * len(image.output_names)),
            signals)


class Recorder:
    """A housekeeper that logs every cycle to ``path`` without blocking the scan.

    Parameters
    ----------
    path
        ``*.csv`` or ``*.rlog``.
    config
        The profile's ``log`` section: signals, flush interval, buffer length.
    metadata
        JSON-able facts written into the header (profile, controller,
        experiment, ...); the report uses ``experiment`` to pick its tables.
    lossless
        When the ring is full, wait for the drain thread instead of dropping
        the row.  Only for the simulated clock, where the scan runs faster than
        the disk and waiting costs no real-time deadline.
    """

    def __init__(self, path: str | os.PathLike, config: LogConfig | None = None,
                 metadata: Mapping[str, Any] | None = None, lossless: bool = False) -> None:
        self.lossless = lossless
        #: channel name -> SI dimension, for the header (set from the profile)
        self.units_of: dict[str, str] = {}
        self.path = os.fspath(path)
        self.format = fileformat.format_of(self.path)
        self.config = config or LogConfig()
        self.metadata = dict(metadata or {})
        self.dropped = 0
        self.rows = 0
        self._written = 0
        self._drained = 0
        self._thread: threading.Thread | None = None
        self._file = None
        self._stopping = threading.Event()
        self._wake = threading.Event()
        self._ring = array("d")
        self._lists: tuple = ()
        self._attrs: tuple = ()
        self._capacity = 0
        self._width = 0
        self._executor = None
        #: the run's events, written with the rows (under an executor)
        self.events: RunEvents | None = None
        self._events_file = None

    @classmethod
    def for_profile(cls, path: str | os.PathLike, profile, **metadata: Any) -> Recorder:
        """A recorder with the profile's ``log`` section, channel units and name in the header."""
        import dataclasses

        disturbances = [dataclasses.asdict(d) for d in (profile.plant.disturbances if profile.plant else ())]
        recorder = cls(path, profile.log, dict(metadata, profile=profile.name, disturbances=disturbances))
        recorder.units_of = {c.name: c.unit for c in profile.io.inputs + profile.io.outputs}
        return recorder

    # -- housekeeper interface ------------------------------------------------
    def start(self, executor) -> None:
        """Resolve the columns against the executor's image and program, open the file."""
        from rtctl.scan.clock import SimulatedClock

        if isinstance(executor.clock, SimulatedClock):
            self.lossless = True
        self.metadata.setdefault("controller", executor.program.kind)
        self.metadata["clock"] = "simulated" if self.lossless else "wall"
        self.metadata["events_logged"] = True
        if self.format == "rlog":
            self.metadata["events_file"] = os.path.basename(sidecar(self.path))
        columns = available_columns(executor.image, executor.program, executor, SCAN_FIGURES, self.units_of,
                                    written=executor.applied)
        self.open(executor.image, executor.program, executor.period_s, columns)
        self._executor = executor
        if self.format == "rlog":
            try:
                self._events_file = open(sidecar(self.path), "wb")
            except OSError as exc:
                raise ConfigError(f"--log {self.path}: cannot open its events file: {exc.strerror or exc}") from None
        self.events = RunEvents()
        self.events.start(executor)
        image, program = executor.image, executor.program
        every = 2 + 2 * len(image.outputs) + len(image.inputs) + len(program.trace) + len(SCAN_FIGURES)
        if not self.config.signals and self._width == every:  # every column, in available_columns' order
            self.on_cycle = self._record_all

    def open(self, image, program, period: float, columns: Sequence[Column] | None = None) -> None:
        """Allocate the ring and write the header (before the loop starts).

        ``columns`` defaults to :func:`available_columns` without scan figures;
        the profile's ``log.signals`` selects among them.
        """
        if columns is None:
            columns = available_columns(image, program)
        columns = _select(list(columns), self.config.signals)
        self.columns = columns
        self._lists = tuple((c.values, c.index) for c in columns if c.values is not None)
        self._attrs = tuple((c.owner, c.attribute) for c in columns if c.values is None)
        ordered = [c for c in columns if c.values is not None] + [c for c in columns if c.values is None]
        self.names = ("t", "cycle") + tuple(c.name for c in ordered)
        self.units = ("s", "1") + tuple(c.unit for c in ordered)
        self.metadata["kinds"] = {c.name: c.kind for c in ordered}
        self._width = len(self.names)
        self._capacity = min(max(64, math.ceil(self.config.buffer / period), math.ceil(4 * self.config.flush / period)),
                             MAX_RING_BYTES // (8 * self._width))
        self._ring = array("d", bytes(8 * self._width * self._capacity))
        self._view = np.frombuffer(self._ring, dtype=np.float64).reshape(self._capacity, self._width)
        self.metadata.setdefault("period", period)
        self.metadata.setdefault("started", time.strftime("%Y-%m-%dT%H:%M:%S%z"))
        self.metadata["flush"] = self.config.flush
        try:
            self._file = open(self.path, "wb")
        except OSError as exc:
            raise ConfigError(f"--log {self.path}: cannot open: {exc.strerror or exc}") from None
        self._header = fileformat.write_header(self._file, self.format, self.names, self.units, self.metadata)
        self._file.flush()
        self._row_format = ",".join(["%r"] * self._width) + "\n"
        self._pack = struct.Struct(f"{self._width}d").pack_into
        self._stopping.clear()
        self._wake.clear()
        self._thread = threading.Thread(target=self._drain_loop, name="rtctl-log", daemon=True)
        self._thread.start()

    def on_cycle(self, n: int, t: float, image, program) -> None:
        """Record cycle ``n`` at scan time ``t`` (s); drops and counts the row if the ring is full."""
        w = self._written
        if w - self._drained >= self._capacity and self._full(w):
            return
        ring = self._ring
        k = (w % self._capacity) * self._width
        ring[k] = t
        ring[k + 1] = n
        k += 2
        for values, index in self._lists:
            ring[k] = values[index]
            k += 1
        for owner, attribute in self._attrs:
            ring[k] = getattr(owner, attribute)
            k += 1
        self._written = w + 1

    def _full(self, w: int) -> bool:
        """The ring is full at row ``w``: count a drop (True), or, lossless, wait for the drain (False)."""
        if not self.lossless:
            self.dropped += 1
            return True
        self._wake.set()
        while w - self._drained >= self._capacity:
            time.sleep(_YIELD)
        return False

    def _record_all(self, n: int, t: float, image, program) -> None:
        """:meth:`on_cycle` when every column is recorded: one ``pack_into`` of the whole row (~2x cheaper)."""
        w = self._written
        if w - self._drained >= self._capacity and self._full(w):
            return
        ex = self._executor
        self._pack(self._ring, (w % self._capacity) * self._width * 8, t, n, *image.inputs, *image.outputs,
                   *program.trace, *ex.applied, ex.cycle_status, ex.cycle_io, ex.overrun_slots,
                   ex.last_latency_ns, ex.last_program_ns)
        self._written = w + 1

    def stop(self) -> None:
        """Record the safe outputs the executor wrote on leaving ACTIVE, drain, write the end marker, fsync, close.

        Idempotent.  The end marker holds how the run ended (``state``, ``reason``,
        ``cycles``, ``duration``) when the recorder ran under an executor; after
        the scan process was killed (state ``lost``, in the housekeeping
        process) there are no safe outputs to record, the rows end where it did.
        """
        if self._thread is None:
            return
        self._stopping.set()
        self._wake.set()
        self._thread.join()
        self._thread = None
        self._drain()
        end: dict[str, Any] = {"rows": self.rows, "dropped": self.dropped, "complete": True}
        executor = self._executor
        if executor is not None:
            if executor.state is not State.LOST:    # a killed runtime wrote no safe outputs: no last row
                self.lossless = True  # the ring is empty: the last row always fits
                self.on_cycle(executor.cycle, executor.t, executor.image, executor.program)
                self._drain()
            self._write_events()
            reason = executor.fault_reason or executor.stop_reason or ""
            end.update(rows=self.rows, state=executor.state.value, reason=reason[:fileformat.MAX_REASON],
                       cycles=executor.cycle, duration=executor.t)
        fileformat.write_end(self._file, self.format, self._header, end)
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()
        self._file = None
        if self._events_file is not None:
            self._events_file.close()
            self._events_file = None
        if self.events is not None:
            self.events.closed(sidecar(self.path) if self.format == "rlog" else self.path)

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    # -- drain thread ---------------------------------------------------------
    def _drain_loop(self) -> None:
        while not self._stopping.is_set():
            self._wake.wait(self.config.flush)
            self._wake.clear()
            self._drain()
            self._write_events()

    def _write_events(self) -> None:
        """Look for new events in the executor's status and write them after the rows drained so far."""
        if self.events is None:
            return
        self.events.observe()
        lines = self.events.take()
        if lines:
            file = self._events_file or self._file
            file.write(lines.encode())
            file.flush()

    def _drain(self) -> None:
        end = self._written
        begin = self._drained
        if end == begin:
            return
        first, last = begin % self._capacity, end % self._capacity
        if first < last:
            chunk = self._view[first:last].copy()
        else:
            chunk = np.concatenate((self._view[first:], self._view[:last]))
        self._drained = end
        if self.format == "rlog":
            self._file.write(chunk.astype("<f8", copy=False).tobytes())
        else:
            self._write_csv(chunk)
        self._file.flush()
        self.rows += len(chunk)

    def _write_csv(self, chunk: np.ndarray) -> None:
        fmt = self._row_format
        for start in range(0, len(chunk), _CSV_ROWS_PER_BATCH):
            part = chunk[start:start + _CSV_ROWS_PER_BATCH]
            self._file.write(((fmt * len(part)) % tuple(part.ravel().tolist())).encode())
            time.sleep(_YIELD)


def _select(columns: list[Column], signals: Sequence[str]) -> list[Column]:
    if not signals:
        return columns
    by_name = {c.name: c for c in columns}
    missing = [s for s in signals if s not in by_name]
    if missing:
        raise ConfigError(f"log.signals: no signal {missing[0]!r} to record; "
                          f"expected one of {', '.join(by_name)}")
    return [by_name[s] for s in signals]


def read_log(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Every column of a log (``.csv`` or ``.rlog``) by name, as float64 arrays.

    A partial last row (after SIGKILL) is dropped.  See :func:`log_info` for
    the units and metadata.
    """
    return fileformat.read(os.fspath(path))[0]


def log_info(path: str | os.PathLike) -> dict[str, Any]:
    """The header of a log: ``columns``, ``units``, metadata, and ``complete``/``rows``/``dropped``."""
    return fileformat.read(os.fspath(path))[1]
