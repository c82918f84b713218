"""The emulated drive as a Modbus slave: TCP (:mod:`rtctl_hil.modbus_tcp`) or RTU (:mod:`rtctl_hil.rtu_slave`, a pty).

The register image follows the profile's ``io.links.modbus-tcp`` /
``io.links.modbus-rtu`` map, the one the controller's transport uses: input
registers are refreshed from the emulator on every read (encoder counts,
status word, sample counter), written output registers are decoded and
applied to the plant at once (velocity or voltage command, control word).
Every valid request feeds the drive's watchdog (with a life word,
``heartbeat``, only a change of that word does, as a PLC life-bit check); a write of the
communication-timeout register (``comm_timeout``) arms it with that time; a
control word with the ``reset`` bit clears a watchdog fault, and only then
does the enable value enable the drive again.

Both slaves answer requests with :class:`rtctl_hil.pdu_server.PduServer`
(FC 3, 6, 16, 23 and their exceptions) on this register image: a request
is checked against :meth:`ModbusDrive.holds`; an accepted one is announced
(:meth:`ModbusDrive.arrived`) before :meth:`ModbusDrive.write` /
:meth:`ModbusDrive.read` apply it.  Fault injection is the slaves' own:
the TCP slave delays a request before it acts, suppresses or damages its
replies and closes its sockets for a planned disconnect; the RTU slave
applies the same reply faults to its frames.

RTU is :mod:`rtctl_hil.rtu_slave` (framing, addressing and broadcast as an
RTU device does them) on a pty: the controller opens the path the URL names.
A pty has no baud timing, so RTU here is as fast as the host, not as slow as
the line would be: feasibility uses the arithmetic.  A pty also refuses
parity bits, so the emulated line is 8N1 (the URL it reports says
``parity=N``).
"""

from __future__ import annotations

import signal
import socket
import threading
from collections.abc import Callable, Sequence

from rtctl.transports import codecs
from rtctl.transports.modbus import Params, Register

from rtctl_hil.emulator import PlantEmulator
from rtctl_hil.modbus_tcp import TcpSlave
from rtctl_hil.rtu_slave import RtuSlave

#: CiA 402-style status word values the emulated drive reports
STATUS_ENABLED = 0x0027  # ready to switch on | switched on | operation enabled | quick stop off
STATUS_DISABLED = 0x0021  # ready to switch on | quick stop off


class ModbusDrive:
    """Register image of the emulated drive, bound to a :class:`PlantEmulator`."""

    def __init__(self, emulator: PlantEmulator, params: Params) -> None:
        self.emulator = emulator
        self.params = params
        profile = emulator.profile
        by_in = {r.signal: r for r in params.inputs}
        by_out = {r.signal: r for r in params.outputs}
        self._inputs: tuple[Register, ...] = tuple(by_in[c.source] for c in profile.io.inputs)
        self._outputs: tuple[Register, ...] = tuple(by_out[c.source] for c in profile.io.outputs)
        spans = [(r.address, codecs.width(r.type)) for r in (*self._inputs, *self._outputs)]
        if params.status_word is not None:
            spans.append((params.status_word.address, 1))
        if params.control_word is not None:
            spans.append((params.control_word.address, 1))
        if params.counter is not None:
            spans.append((params.counter, 1))
        if params.comm_timeout is not None:
            spans.append((params.comm_timeout.address, 1))
        if params.heartbeat is not None:
            spans.append((params.heartbeat, 1))
        self.start = start = min(a for a, _ in spans)
        self.count = max(a + w for a, w in spans) - start
        self._image = [0] * self.count
        #: where in the image each input and output register sits, and its coding
        self._input_words = codecs.RegisterLayout([(r.address - start, r.type, r.word_order) for r in self._inputs])
        self._output_words = codecs.RegisterLayout([(r.address - start, r.type, r.word_order) for r in self._outputs])
        #: offsets in the image of the single-word registers (None: not in the map)
        self._status = None if params.status_word is None else params.status_word.address - start
        self._counter = None if params.counter is None else params.counter - start
        self._timeout = None if params.comm_timeout is None else params.comm_timeout.address - start
        self._control = None if params.control_word is None else params.control_word.address - start
        self._beat = None if params.heartbeat is None else params.heartbeat - start
        #: image offsets [low, high) the input registers span (a write there is overwritten by the next read) and
        #: the output registers span (decoded again only when a word in it changed)
        self._in_span = self._input_words.span
        self._out_span = self._output_words.span
        #: the raw inputs last encoded into the image (None: none is there); the output words last decoded
        #: and their raw values
        self._encoded: tuple[float, ...] | None = None
        self._decoded: tuple[list[int] | None, tuple[float, ...]] = (None, ())
        self._raw_outputs = [0.0] * len(self._outputs)
        if params.control_word is not None:
            emulator.set_enabled(False)
        self.requests = 0

    def holds(self, address: int, count: int) -> bool:
        """Whether the registers ``address`` .. ``address + count - 1`` are all in the image."""
        return self.start <= address and address + count <= self.start + self.count

    def arrived(self, reading: bool) -> None:
        """A valid request arrived (``reading``: it reads): it feeds the communication timeout, unless the drive
        supervises a life word; a read is counted in :attr:`requests`.  The slave calls it before :meth:`write`
        and :meth:`read` apply the request, at once or, for a slow drive, when its latency has passed."""
        if self._beat is None:
            self.emulator.watchdog.feed()
        if reading:
            self.requests += 1

    def read(self, address: int, count: int) -> list[int]:
        """The registers ``address`` .. ``address + count - 1`` (inside the image: :meth:`holds`), refreshed now:
        encoder counts (sampled now), status word, sample counter."""
        image, emulator = self._image, self.emulator
        raw, encoded = emulator.raw_inputs(), self._encoded
        if raw is not encoded:   # a new sample (the same one is the same tuple): encoded into the image
            self._input_words.encode(raw, image)
            self._encoded = raw
        if self._status is not None:
            word = STATUS_ENABLED if emulator.enabled else STATUS_DISABLED
            if emulator.faulted:
                word |= self.params.status_word.fault_mask
            image[self._status] = word
        if self._counter is not None:
            image[self._counter] = emulator.counter
        first = address - self.start
        return image[first:first + count]

    def write(self, address: int, values: Sequence[int]) -> None:
        """Apply uint16 ``values`` written from ``address`` on (inside the image: :meth:`holds`)."""
        image, emulator = self._image, self.emulator
        first = address - self.start
        end = first + len(values)
        beat = self._beat
        if beat is not None and first <= beat < end and values[beat - first] != image[beat]:
            emulator.watchdog.feed()   # the master itself scanned: its life word changed
        image[first:end] = values
        low, high = self._in_span
        if first < high and low < end:
            self._encoded = None   # input words written: the next read encodes its sample again
        timeout = self._timeout
        if timeout is not None and first <= timeout < end:
            emulator.watchdog.arm(image[timeout] * self.params.comm_timeout.resolution)
            if len(values) == 1:
                return
        low, high = self._out_span
        words, raw = self._decoded
        if image[low:high] != words:
            self._output_words.decode(image, self._raw_outputs)
            raw = tuple(self._raw_outputs)
            self._decoded = (image[low:high], raw)
        if self._control is not None:
            control, word = self.params.control_word, image[self._control]
            if word & control.reset and word != control.enable:
                emulator.reset_fault()
            emulator.set_enabled(word == control.enable)
        emulator.command(raw)


def free_port(host: str) -> int:
    """A TCP port on ``host`` nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind((host, 0))
        return probe.getsockname()[1]


class SlaveThread:
    """The Modbus slave (``kind`` ``"modbus-tcp"`` or ``"modbus-rtu"``) serving in a background thread.

    For tests and benchmarks that keep the device in their own process, and
    for :func:`serve`; ``url`` is what the controller's ``--io`` takes.
    """

    def __init__(self, drive: ModbusDrive, kind: str, host: str = "127.0.0.1", port: int = 0) -> None:
        self.drive = drive
        if kind == "modbus-tcp":
            self._slave: TcpSlave | RtuSlave = TcpSlave(drive, host, port)
            self.url = self._slave.url
            self._thread: threading.Thread | None = threading.Thread(target=self._slave.serve, name="modbus-slave",
                                                                     daemon=True)
            self._thread.start()
        else:   # the RTU slave reads its pty in a thread of its own
            baud = drive.params.baud
            self._slave = RtuSlave(drive, baud)
            self.url = f"modbus-rtu://{self._slave.path}?baud={baud}&parity=N"
            self._thread = None

    def stop(self) -> None:
        self._slave.stop()
        if self._thread is not None:
            self._thread.join(timeout=5.0)


def serve(emulator: PlantEmulator, params: Params, kind: str, host: str, port: int,
          ready: Callable[[str], None], stop_signals: Sequence[int] = ()) -> None:
    """Run the Modbus slave (``kind`` ``"modbus-tcp"`` or ``"modbus-rtu"``) until a stop signal."""
    stopped = threading.Event()
    for signum in stop_signals:
        signal.signal(signum, lambda *_: stopped.set())
    slave = SlaveThread(ModbusDrive(emulator, params), kind, host, port)
    try:
        ready(slave.url)
        stopped.wait()
    finally:
        slave.stop()
