"""Modbus TCP and RTU transports on rtctl's own master (``modbus_wire``: the wire, ``modbus_pdu``: the PDUs).

One scan is one FC23 (read/write multiple registers) transaction when the
device supports it (``combined: true``): it writes the outputs of the previous
scan and reads this scan's inputs, the way a PLC's I/O refresh does; ``write``
then only stores the outputs.  With ``combined: false`` ``read`` is an FC3
(read holding registers) and ``write`` an FC16 (write multiple registers).

The register map (``io.links.modbus-tcp`` / ``io.links.modbus-rtu``) names
every register by the ``signal`` of the channel it carries; 32-bit values
(encoder counts) span two registers in the stated word order.  An optional
status word (fault bits -> ``DEVICE_EXCEPTION``) and sample counter (not
advancing for ``stale_cycles`` scans -> ``STALE``) are read with the inputs;
an optional control word is written with the outputs (its ``enable`` value
while open, ``disable`` on close), and an optional life word (``heartbeat``)
that the runtime increments every scan, for a drive that supervises its
master by that word changing rather than by requests arriving (a second
Modbus client's polls feed a communication timeout, not a life word).

Timeouts are ``io_budget`` x ``scan.period``, so no scan waits on the link
longer than its I/O budget: with FC3 + FC16 the two transactions share that
one budget (the write gets what the read left), so a slow drive costs I/O
cycles, booked by the fault policy (hold, safe, fault), and never the scan's
period.  Nothing is retried inside the scan (the executor's fault policy
decides what a missed scan means).  Replies are matched to their request
(:mod:`rtctl.transports.modbus_wire`): one that comes after its request timed
out is discarded and counted as late (``late`` in the run's I/O line), never
taken for the next request's, nor counted as a CRC error.

At close the safe outputs and the control word's ``disable`` are written and
the drive's acknowledgement awaited for up to :data:`DISABLE_TIME`, retried
until then; with a status word, the drive's state is read back.  The result
is :attr:`~rtctl.transports.base.Transport.shutdown`.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

from rtctl.errors import ConfigError, InfeasibleError, TransportError
from rtctl.profile.fields import number, option, quantity
from rtctl.transports import codecs, feasibility, modbus_pdu
from rtctl.transports.base import Shutdown, Status
from rtctl.transports.link import DISABLE_TIME, FieldTransport, StaleCounter, io_timeout, link_params, parse_url


#: Modbus exception codes (Modbus Application Protocol v1.1b3, section 7)
EXCEPTIONS = {1: "illegal function", 2: "illegal data address", 3: "illegal data value", 4: "server device failure",
              5: "acknowledge", 6: "server device busy", 8: "memory parity error",
              0x0A: "gateway path unavailable", 0x0B: "gateway target device failed to respond"}
#: s a set-up transaction at open (FC23 check, fault reset, communication timeout) is retried while it times out
SETUP_TIME = 1.0
#: CiA 402 status word: these bits ...
ENABLED_MASK = 0x006F
#: ... equal to this mean "operation enabled"
ENABLED_STATE = 0x0027


def exception_text(code: int) -> str:
    """``exception 1 (illegal function)``: a device exception named by its code."""
    return f"exception {code} ({EXCEPTIONS.get(code, 'unknown code')})"


@dataclass(frozen=True)
class Register:
    """One value in the device's holding registers."""

    signal: str = option(doc="signal of the channel it carries (channel.signal or its name)")
    address: int = number(minimum=0, maximum=65535, doc="register address, 0-based as on the wire")
    type: Literal["int16", "uint16", "int32", "uint32"] = option("int16", doc="value type; 32-bit types use two registers")
    word_order: Literal["big", "little"] = option("big", doc="32-bit: 'big' = high word first")


@dataclass(frozen=True)
class StatusWord:
    address: int = number(minimum=0, maximum=65535, doc="status word register")
    fault_mask: int = number(0x0008, minimum=0, maximum=0xFFFF, doc="bits that mean the drive is faulted")


@dataclass(frozen=True)
class ControlWord:
    address: int = number(minimum=0, maximum=65535, doc="control word register, written with the outputs")
    enable: int = number(0x000F, minimum=0, maximum=0xFFFF, doc="value while the runtime runs (enable operation)")
    disable: int = number(0x0006, minimum=0, maximum=0xFFFF, doc="value written on close (shutdown)")
    reset: int = number(0x0080, minimum=0, maximum=0xFFFF, doc="fault reset, written at connect before the enable")


@dataclass(frozen=True)
class CommTimeout:
    """The drive's communication-timeout parameter (its own watchdog), written when the scan starts.

    A drive that receives no valid request for this long stops by itself:
    outputs to zero, control word disabled, fault bit in the status word, until
    a fault reset.  ``resolution`` is the register's unit: Delta's ASDA-A/A+
    servo drives have it as P3-04 (register 0304H, "communication time out
    detection", 0-20 s in whole seconds, with P3-03 choosing fault-and-stop),
    too coarse for a pendulum's ~0.1 s; the emulated drive takes ms.
    """

    address: int = number(minimum=0, maximum=65535, doc="register of the communication timeout")
    time: float = quantity("s", minimum=1e-3, doc="no valid request this long -> the drive's fault reaction")
    resolution: float = quantity("s", 1e-3, minimum=1e-6, doc="time of one count of the register")

    def counts(self) -> int:
        """The register value for :attr:`time` (rounded, at least 1: 0 would switch it off)."""
        return max(1, min(0xFFFF, round(self.time / self.resolution)))


@dataclass(frozen=True)
class Params:
    """``io.links.modbus-tcp`` / ``io.links.modbus-rtu``."""

    inputs: tuple[Register, ...] = option(doc="registers read each scan, one per input channel signal")
    outputs: tuple[Register, ...] = option(doc="registers written each scan, one per output channel signal; contiguous")
    status_word: StatusWord | None = option(None, doc="drive status word read with the inputs")
    control_word: ControlWord | None = option(None, doc="drive control word written with the outputs")
    counter: int | None = number(None, minimum=0, maximum=65535, doc="sample-counter register read with the inputs (stale detection)")
    comm_timeout: CommTimeout | None = option(None, doc="drive's communication-timeout register, written when the scan starts")
    heartbeat: int | None = number(None, minimum=0, maximum=65535,
                                   doc="life-word register the runtime increments every scan, written with the outputs "
                                       "(a drive that supervises it for change stops when the runtime stops, "
                                       "whoever else polls it)")
    stale_cycles: int = number(5, minimum=1, doc="scans with an unchanged sample counter before STALE")
    device_id: int = number(1, minimum=0, maximum=247, doc="Modbus unit / slave id")
    combined: bool = option(True, doc="one FC23 transaction per scan (device must support FC23)")
    io_budget: float = number(0.5, minimum=0.01, maximum=1.0, doc="fraction of scan.period the link may take")
    host: str = option("127.0.0.1", doc="TCP: device address (the URL overrides)")
    port: int = number(502, minimum=1, maximum=65535, doc="TCP: device port (the URL overrides)")
    measured_exchange: float = quantity("s", 4e-4, minimum=0.0, doc="TCP: p99 of one transaction, for the feasibility check")
    device: str = option("", doc="RTU: serial port (the URL path overrides)")
    baud: int = number(115200, minimum=300, doc="RTU: baud rate")
    parity: Literal["N", "E", "O"] = option("E", doc="RTU: parity (Modbus default even)")
    stopbits: int = number(1, minimum=1, maximum=2, doc="RTU: stop bits")
    response_delay: float = quantity("s", 5e-4, minimum=0.0, doc="RTU: slave turnaround, for the feasibility check")


class _Block:
    """A contiguous register range and where each value sits in it."""

    def __init__(self, registers: Sequence[Register], extra: Sequence[tuple[int, int]] = ()) -> None:
        spans = [(r.address, codecs.width(r.type)) for r in registers] + list(extra)
        self.start = min(a for a, _ in spans)
        self.count = max(a + w for a, w in spans) - self.start

    def offset(self, address: int) -> int:
        return address - self.start


class ModbusTransport(FieldTransport):
    """Modbus master for one drive; see the module docstring."""

    def __init__(self, kind: str, params: Params, input_channels: Sequence[Any],
                 output_channels: Sequence[Any], period: float, target: str,
                 safe_raw: Sequence[float]) -> None:
        super().__init__([c.name for c in input_channels], [c.name for c in output_channels])
        self.name = kind
        self.params = params
        self.target = target
        self.timeout = io_timeout(period, params.io_budget)
        self.period = period
        by_signal_in = {r.signal: r for r in params.inputs}
        by_signal_out = {r.signal: r for r in params.outputs}
        self._in = tuple(_find(by_signal_in, c, kind, "inputs") for c in input_channels)
        self._out = tuple(_find(by_signal_out, c, kind, "outputs") for c in output_channels)
        extra_in = []
        if params.status_word is not None:
            extra_in.append((params.status_word.address, 1))
        if params.counter is not None:
            extra_in.append((params.counter, 1))
        self.read_block = _Block(self._in, extra_in) if self._in or extra_in else None
        extra_out = [(params.control_word.address, 1)] if params.control_word is not None else []
        if params.heartbeat is not None:
            extra_out.append((params.heartbeat, 1))
        self.write_block = _Block(self._out, extra_out) if self._out or extra_out else None
        if self.write_block is not None:
            used = sum(codecs.width(r.type) for r in self._out) + len(extra_out)
            if used != self.write_block.count:
                raise ConfigError(f"io.links.{kind}.outputs: output registers must be contiguous (FC16/FC23 "
                                  f"write one block); found {used} registers in a span of {self.write_block.count}")
        if params.combined and (self.read_block is None or self.write_block is None):
            raise ConfigError(f"io.links.{kind}.combined: FC23 needs both input and output registers")
        rb, wb = self.read_block, self.write_block
        self._in_layout = codecs.RegisterLayout([(rb.offset(r.address), r.type, r.word_order) for r in self._in])
        self._out_layout = codecs.RegisterLayout([(wb.offset(r.address), r.type, r.word_order) for r in self._out])
        self._status_offset = rb.offset(params.status_word.address) if params.status_word else -1
        self._fault_mask = params.status_word.fault_mask if params.status_word else 0
        self._counter_offset = rb.offset(params.counter) if params.counter is not None else -1
        self._heartbeat_offset = wb.offset(params.heartbeat) if params.heartbeat is not None else -1
        self._words = [0] * (wb.count if wb else 0)
        if params.control_word is not None:
            self._words[wb.offset(params.control_word.address)] = params.control_word.enable
        self._out_layout.encode(safe_raw, self._words)
        self._stale = StaleCounter(params.stale_cycles)
        # the scan's requests, packed in place each scan (rtctl.transports.modbus_pdu)
        self._fc16_request = modbus_pdu.WriteRequest(wb.start, wb.count) if wb else None
        self._fc23_request = modbus_pdu.WriteRequest(wb.start, wb.count, rb.start, rb.count) if wb and rb else None
        self._fc3_request = modbus_pdu.read_request(rb.start, rb.count) if rb else b""
        self._reply = modbus_pdu.RegisterReply(rb.count if rb else 0)
        self._unit = params.device_id
        self._wire: Any = None
        #: s this scan's FC3 took of the I/O budget it shares with the FC16 after it
        self._read_took = 0.0
        self._exception = 0
        self._armed = False
        self._setup_time = SETUP_TIME
        self._period = period
        #: one FC23 per scan; False after a device refused FC23 at connect (then FC3 + FC16)
        self.combined = params.combined
        #: last status word read (for status displays)
        self.status_word = 0
        #: the last device exception or fault status, named by its code (for fault messages)
        self.last_device_error = ""
        #: what the link changed at connect and the runtime should say (the FC23 fallback)
        self.warnings: list[str] = []

    # -- feasibility ----------------------------------------------------------------
    def estimate(self) -> feasibility.Estimate:
        p = self.params
        n_read = self.read_block.count if self.read_block else 0
        n_write = self.write_block.count if self.write_block else 0
        if self.name == "modbus-tcp":
            return feasibility.modbus_tcp(p.measured_exchange, self.combined)
        bits = 1 + 8 + (0 if p.parity == "N" else 1) + p.stopbits
        return feasibility.modbus_rtu(p.baud, bits, n_read, n_write, self.combined, p.response_delay)

    def exchange_time(self) -> float:
        return self.estimate().seconds

    def describe(self) -> str:
        return f"{self.name} {self.target} unit {self.params.device_id}"

    def detail(self) -> str:
        return self.last_device_error

    # -- hooks ----------------------------------------------------------------------
    @property
    def late(self) -> int:
        """Replies discarded because their request had timed out (since the link was built)."""
        return self._late_before + (self._wire.late if self._wire is not None else 0)

    _late_before = 0
    _slow_said = False

    def late_text(self) -> str:
        return self._wire.late_text() if self._wire is not None else ""

    def _open(self) -> None:
        from rtctl.transports.modbus_wire import RtuWire, TcpWire

        p = self.params
        try:
            if self.name == "modbus-tcp":
                host, _, port = self.target.rpartition(":")
                wire = TcpWire(host, int(port), max(self.timeout, 1.0))
            else:
                wire = RtuWire(self.target, p.baud, p.parity, p.stopbits)
        except (OSError, ValueError) as error:
            raise TransportError(f"{self.describe()}: cannot connect: {error}") from None
        self._wire = wire
        self._stale.reset()
        try:
            self._configure()
        except (TransportError, InfeasibleError):
            self._wire = None
            wire.close()
            raise

    def _configure(self) -> None:
        """At connect: the FC23 check, the fault reset before enabling; after a reconnect the communication timeout.

        A device that answers FC23 with exception 1 (illegal function) makes the
        link fall back to FC3 + FC16, with a warning and the feasibility check
        redone for two transactions; when those do not fit the period the run
        is refused (one line naming FC23 and ``?combined=0``).
        """
        p = self.params
        if self._armed:
            self._write_comm_timeout()
        if self.write_block is None:
            return
        control = p.control_word
        offset = self.write_block.offset(control.address) if control is not None else -1
        if offset >= 0:
            self._words[offset] = control.disable
        if self.combined:
            if self._configure_step("check FC23", self._fc23()) is None and self._exception == 1:
                self._fall_back_from_fc23()
        if offset >= 0:
            for word in (control.reset, control.disable):
                self._words[offset] = word
                if self._configure_step(f"write control word 0x{word:04X}", self._fc16()) is None:
                    raise TransportError(f"{self.describe()}: the drive refused control word 0x{word:04X} "
                                         f"(register {control.address}): {self.last_device_error}")
            self._words[offset] = control.enable

    def start_exchange(self) -> None:
        """Write the drive's communication timeout (``comm_timeout``): from now on it supervises the runtime."""
        if self.params.comm_timeout is not None and self._wire is not None:
            self._write_comm_timeout()
            self._armed = True

    def _write_comm_timeout(self) -> None:
        timeout = self.params.comm_timeout
        if self._configure_step(f"write the communication timeout (register {timeout.address})",
                                struct.pack(">BHH", 6, timeout.address, timeout.counts())) is None:
            raise TransportError(f"{self.describe()}: the drive refused its communication timeout "
                                 f"(register {timeout.address}): {self.last_device_error}")

    def _configure_step(self, what: str, pdu: bytes) -> bytes | None:
        """One set-up transaction, repeated while it gets no valid answer for up to ``SETUP_TIME`` (in the scan: 10 budgets).

        A timeout, a late reply (discarded by the wire) and a damaged reply are
        retried alike.  Returns the reply PDU, or None after a device
        exception; TransportError (one line: what was asked, what came, what
        was late and by how much) when no valid answer came in time.
        """
        started = time.monotonic()
        give_up = started + self._setup_time
        wire = self._wire
        late_before, tries, wait = wire.late, 0, self.timeout
        while True:
            asked = time.monotonic()
            status, reply = self._transact(pdu, min(wait, max(self.timeout, give_up - asked)))
            took = time.monotonic() - asked
            tries += 1
            wait *= 2.0   # a slow drive still gets through set-up; the scan then books its timeouts
            if status == Status.DEVICE_EXCEPTION:
                return None
            if status == Status.OK:
                if took > self.timeout and not self._slow_said:
                    self._slow_said = True
                    self.warnings.append(f"{self.describe()} answered {what} in {took * 1e3:.1f} ms, "
                                         f"longer than the I/O budget of {self.timeout * 1e3:g} ms (io_budget x "
                                         f"scan.period): expect timeouts and late replies in the scan")
                return reply
            if status == Status.DISCONNECTED or time.monotonic() >= give_up:
                late = wire.late - late_before
                raise TransportError(
                    f"{self.describe()}: no valid answer to {what} in {tries} tries within "
                    f"{self._setup_time:g} s (waits from {self.timeout * 1e3:g} ms, doubling): last {status.name.lower()}"
                    + (f"; {late} late {'reply' if late == 1 else 'replies'} discarded, the last "
                       f"{wire.late_by * 1e3:.1f} ms after its timeout: the drive answers slower than the "
                       f"I/O budget (io_budget x scan.period)" if late else ""))

    def reconnect(self) -> bool:
        """Reconnect inside the scan: each set-up transaction may take 10 I/O budgets, not ``SETUP_TIME``."""
        self._setup_time = min(SETUP_TIME, 10.0 * self.timeout)
        try:
            return super().reconnect()
        finally:
            self._setup_time = SETUP_TIME

    def _fall_back_from_fc23(self) -> None:
        self.combined = False
        try:
            feasibility.check(self.name, self.estimate(), self._period, self.params.io_budget)
        except InfeasibleError as error:
            self.combined = True
            raise InfeasibleError(f"{self.describe()} refuses FC23 (read/write multiple registers, "
                                  f"{exception_text(1)}) and FC3 + FC16 do not fit: {error}; "
                                  f"use a device with FC23 or a longer scan.period with ?combined=0") from None
        self.warnings.append(f"{self.describe()} refuses FC23 ({exception_text(1)}): falling back to FC3 + FC16 "
                             f"sharing one I/O budget ({self.estimate().arithmetic}); say ?combined=0 "
                             f"(io.links.{self.name}.combined: false) to skip the check")

    def _close(self) -> None:
        wire, self._wire = self._wire, None
        if wire is None:
            return
        self._wire = wire
        try:
            if wire.connected and self.write_block is not None and not self.reconnecting:
                self.shutdown = self._disable()
        finally:
            self._wire = None
            self._late_before += wire.late
            wire.close()

    def _disable(self) -> Shutdown:
        """Write the safe outputs and the disable; wait for the acknowledgement up to ``DISABLE_TIME``, retrying."""
        p = self.params
        control = p.control_word
        offset = self.write_block.offset(control.address) if control is not None else -1
        if offset >= 0:
            self._words[offset] = control.disable
        what = "safe outputs" + (f" and control word 0x{control.disable:04X}" if control else "")
        started = time.monotonic()
        give_up = started + DISABLE_TIME
        tries, status = 0, Status.TIMEOUT
        while time.monotonic() < give_up:
            tries += 1
            status, _ = self._transact(self._fc16(), max(self.timeout, min(0.1, give_up - time.monotonic())))
            if status in (Status.OK, Status.DEVICE_EXCEPTION, Status.DISCONNECTED):
                break
        if offset >= 0:
            self._words[offset] = control.enable
        took = time.monotonic() - started
        # a confirmed write's read-back has a budget of its own: behind a slow drive the write's earlier
        # tries may still be queued on the line, their replies ahead of the status word's
        read_until = time.monotonic() + DISABLE_TIME if status == Status.OK else give_up
        enabled = self._still_enabled(read_until) if p.status_word is not None else None
        state = {True: f"; its status word 0x{self.status_word:04X} says still enabled",
                 False: f"; status word 0x{self.status_word:04X}: disabled",
                 None: "" if p.status_word is None else f"; status word not read back within {DISABLE_TIME:g} s"}[enabled]
        if status == Status.OK:
            return Shutdown(True, enabled, f"{self.describe()}: {what} confirmed by the drive in "
                                           f"{took * 1e3:.1f} ms ({tries} {'try' if tries == 1 else 'tries'}){state}")
        reason = self.last_device_error if status == Status.DEVICE_EXCEPTION else status.name.lower()
        return Shutdown(False, enabled if enabled is not None else (True if control else None),
                        f"{self.describe()}: {what} NOT confirmed by the drive within {DISABLE_TIME:g} s "
                        f"({tries} {'try' if tries == 1 else 'tries'}, last {reason}){state}")

    def _still_enabled(self, give_up: float) -> bool | None:
        """Read the status word back (until ``give_up``, monotonic s): True when it says operation enabled,
        False when not, None when no reply came (the cyclic exchange's last word is not an answer)."""
        address = self.params.status_word.address
        while True:
            status, reply = self._transact(struct.pack(">BHH", 3, address, 1),
                                           max(self.timeout, min(0.1, give_up - time.monotonic())))
            if status == Status.OK and len(reply) == 4:
                self.status_word = struct.unpack_from(">H", reply, 2)[0]
                return self.status_word & ENABLED_MASK == ENABLED_STATE
            if status == Status.DISCONNECTED or time.monotonic() >= give_up:
                return None

    def _fc23(self) -> bytearray:
        return self._fc23_request.pack(self._words)

    def _fc16(self) -> bytearray:
        return self._fc16_request.pack(self._words)

    def _transact(self, pdu: bytes, timeout: float | None = None) -> tuple[Status, bytes | None]:
        """One request on the wire within ``timeout`` (default: the I/O budget)."""
        wire = self._wire
        if wire is None:
            return Status.DISCONNECTED, None
        self._exception = 0
        status, reply = wire.transact(self._unit, pdu, self.timeout if timeout is None else timeout)
        if status == Status.DEVICE_EXCEPTION:
            self._exception = code = reply[1] if len(reply) > 1 else 0
            self.last_device_error = f"{exception_text(code)} to FC{reply[0] & 0x7F}"
        return status, reply

    def _read(self, t: float, raw_inputs: list[float]) -> Status:
        if self.combined:
            status, reply = self._transact(self._fc23())
        else:
            started = time.monotonic()
            status, reply = self._transact(self._fc3_request)
            self._read_took = time.monotonic() - started
        if status:
            return status
        words = self._reply.unpack(reply)
        if words is None:
            return Status.CRC_ERROR
        self._in_layout.decode(words, raw_inputs)
        if self._status_offset >= 0:
            self.status_word = words[self._status_offset]
            if self.status_word & self._fault_mask:
                self.last_device_error = (f"status word 0x{self.status_word:04X} has fault bits "
                                          f"0x{self.status_word & self._fault_mask:04X}")
                return Status.DEVICE_EXCEPTION
        if self._counter_offset >= 0 and self._stale.update(words[self._counter_offset]):
            return Status.STALE
        return Status.OK

    def _write(self, t: float, raw_outputs: Sequence[float]) -> Status:
        words = self._words
        self._out_layout.encode(raw_outputs, words)
        beat = self._heartbeat_offset
        if beat >= 0:   # the life word: a new value every scan, so the drive sees the runtime itself scanning
            words[beat] = (words[beat] + 1) & 0xFFFF
        if self.combined:
            return Status.OK if self._wire is not None else Status.DISCONNECTED
        # FC16 gets what FC3 left of this scan's budget: the two never wait longer than one budget
        left, self._read_took = self.timeout - self._read_took, 0.0
        if left <= 0.0:
            return Status.TIMEOUT
        status, _ = self._transact(self._fc16(), left)
        return status


def _find(by_signal: dict[str, Register], channel: Any, kind: str, side: str) -> Register:
    try:
        return by_signal[channel.source]
    except KeyError:
        raise ConfigError(f"io.links.{kind}.{side}: no register for channel {channel.name!r} "
                          f"(signal {channel.source!r}); registers are for {sorted(by_signal)}") from None


def make(url: str, profile: Any) -> ModbusTransport:
    """Build a Modbus transport from ``modbus-tcp://host:port`` or ``modbus-rtu:///dev/tty...``."""
    kind = url.split(":", 1)[0]
    if kind not in ("modbus-tcp", "modbus-rtu"):
        raise ConfigError(f"io URL {url!r}: expected modbus-tcp:// or modbus-rtu://")
    parts = parse_url(url, kind)
    params = link_params(profile, kind, Params, parts.query)
    if kind == "modbus-tcp":
        target = f"{parts.host or params.host}:{parts.port or params.port}"
    else:
        target = parts.path or params.device
        if not target:
            raise ConfigError(f"io URL {url!r}: modbus-rtu needs a serial port, e.g. modbus-rtu:///dev/ttyUSB0")
    from rtctl.scaling.linear import OutputStage

    transport = ModbusTransport(kind, params, profile.io.inputs, profile.io.outputs, profile.scan.period, target,
                                OutputStage(profile.io.outputs).safe_raw())
    feasibility.check(kind, transport.estimate(), profile.scan.period, params.io_budget)
    return transport
