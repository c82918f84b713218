"""Serial transport: the framed binary protocol to an encoder / driver board (pyserial).

Frames are those of :mod:`rtctl.transports.framing` (COBS, length, sequence
number, CRC-16/CCITT).  Messages::

    COMMAND  0x01  host -> board   payload: flags u8 (bit 0 enable), then the
                                   outputs in ``io.links.serial.outputs`` order
    POLL     0x02  host -> board   no payload: sample only
    CONFIG   0x03  host -> board   payload: frame timeout u16 in ms (0: off), sent
                                   when cyclic exchange starts and at every reconnect
                                   after; it also clears a latched frame-timeout fault
    SAMPLE   0x81  board -> host   payload: status u8 (bit 0 enabled, bit 3
                                   fault), sample counter u16, then the inputs
                                   in ``io.links.serial.inputs`` order

All fields little-endian; the reply carries the request's sequence number;
the board answers every request with a SAMPLE.

Frame timeout (the board's own watchdog): after a CONFIG with a non-zero
time the board expects a valid frame at least that often; when none comes
it sets its outputs to zero, disables the driver and reports the fault bit,
and ignores the enable flag of later COMMANDs until the next CONFIG (the
host's open or reconnect): a runtime that stops cannot leave the motor
running, and one that resumes cannot restart it by accident.
With ``combined`` each scan is one COMMAND (the previous scan's outputs) ->
SAMPLE exchange at ``read``, like a PLC's I/O refresh; otherwise ``read`` is
POLL -> SAMPLE and ``write`` COMMAND -> SAMPLE.

Faults as values: no reply within ``io_budget`` x ``scan.period`` ->
``TIMEOUT``; a frame that fails COBS, length or CRC -> ``CRC_ERROR``; a
sample counter that does not advance for ``stale_cycles`` scans -> ``STALE``;
a port that fails -> ``DISCONNECTED``; the fault bit -> ``DEVICE_EXCEPTION``.
"""

from __future__ import annotations

import select
import struct
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

from rtctl.errors import ConfigError, TransportError
from rtctl.profile.fields import number, option, quantity
from rtctl.transports import codecs, feasibility, framing
from rtctl.transports.base import Shutdown, Status
from rtctl.transports.link import DISABLE_TIME, FieldTransport, StaleCounter, io_timeout, link_params, parse_url

POLL, CONFIG = 0x02, 0x03
CONFIG_FORMAT = struct.Struct("<H")
FLAG_ENABLE = 0x01
STATUS_ENABLED, STATUS_FAULT = 0x01, 0x08
_FORMATS = {"int16": "h", "uint16": "H", "int32": "i", "uint32": "I"}


@dataclass(frozen=True)
class Field:
    signal: str = option(doc="signal of the channel it carries")
    type: Literal["int16", "uint16", "int32", "uint32"] = option("int32")


@dataclass(frozen=True)
class Params:
    """``io.links.serial``."""

    inputs: tuple[Field, ...] = option(doc="fields of a SAMPLE after status and counter, one per input channel signal")
    outputs: tuple[Field, ...] = option(doc="fields of a COMMAND after the flags, one per output channel signal")
    port: str = option("", doc="serial device (the URL path overrides)")
    baud: int = number(115200, minimum=300, doc="baud rate")
    bits_per_char: int = number(10, minimum=7, maximum=12, doc="start + data + parity + stop bits")
    combined: bool = option(True, doc="one COMMAND -> SAMPLE exchange per scan")
    stale_cycles: int = number(5, minimum=1, doc="scans with an unchanged sample counter before STALE")
    io_budget: float = number(0.5, minimum=0.01, maximum=1.0, doc="fraction of scan.period the link may take")
    response_delay: float = quantity("s", 2e-4, minimum=0.0, doc="board turnaround, for the feasibility check")
    frame_timeout: float = quantity("s", 0.0, minimum=0.0, maximum=65.535,
                                    doc="the board's frame timeout, sent when the scan starts (0: off)")
    open_timeout: float = quantity("s", 1.0, minimum=0.01, doc="open: longest wait for the board to answer CONFIG")


def command_format(params: Params) -> struct.Struct:
    return struct.Struct("<B" + "".join(_FORMATS[f.type] for f in params.outputs))


def sample_format(params: Params) -> struct.Struct:
    return struct.Struct("<BH" + "".join(_FORMATS[f.type] for f in params.inputs))


class SerialTransport(FieldTransport):
    """Host side of the framed serial protocol; see the module docstring."""

    name = "serial"

    def __init__(self, params: Params, input_channels: Sequence[Any], output_channels: Sequence[Any],
                 period: float, port: str, safe_raw: Sequence[float]) -> None:
        super().__init__([c.name for c in input_channels], [c.name for c in output_channels])
        self.params = params
        self.port = port
        self.timeout = io_timeout(period, params.io_budget)
        in_fields = [f.signal for f in params.inputs]
        out_fields = [f.signal for f in params.outputs]
        self._in_slot = tuple(_slot(in_fields, c, "inputs") for c in input_channels)
        self._out_slot = tuple(_slot(out_fields, c, "outputs") for c in output_channels)
        self._command = command_format(params)
        self._sample = sample_format(params)
        self._out_types = tuple(f.type for f in params.outputs)
        self._values = [0] * len(params.outputs)
        self._outputs = list(safe_raw)
        self._sequence = 0
        self._reader = framing.FrameReader()
        self._stale = StaleCounter(params.stale_cycles)
        self._serial: Any = None
        self._armed = False
        #: last status byte and sample counter the board sent
        self.status = 0
        self.counter = 0
        #: the board's last fault status, named by its bits (for fault messages)
        self.last_device_error = ""

    def estimate(self) -> feasibility.Estimate:
        p = self.params
        request = framing.wire_size(self._command.size if p.combined else 0)
        reply = framing.wire_size(self._sample.size)
        one = feasibility.serial(p.baud, p.bits_per_char, request, reply, p.response_delay)
        if p.combined:
            return one
        write = feasibility.serial(p.baud, p.bits_per_char, framing.wire_size(self._command.size), reply,
                                   p.response_delay)
        return feasibility.Estimate(one.seconds + write.seconds, f"POLL {one.arithmetic}; COMMAND {write.arithmetic}")

    def exchange_time(self) -> float:
        return self.estimate().seconds

    def describe(self) -> str:
        return f"serial {self.port} {self.params.baud} baud"

    def detail(self) -> str:
        return self.last_device_error

    # -- hooks ----------------------------------------------------------------------
    def _open(self) -> None:
        import serial

        try:
            self._serial = serial.Serial(self.port, self.params.baud, timeout=0, write_timeout=self.timeout,
                                         exclusive=True)
        except (serial.SerialException, OSError, ValueError) as error:
            raise TransportError(f"{self.describe()}: {error}") from None
        self._reader.clear()
        self._stale.reset()
        if self._armed:
            self._configure()

    def start_exchange(self) -> None:
        """Send the board its frame timeout (CONFIG): from now on it supervises the runtime."""
        if self.params.frame_timeout > 0.0 and self._serial is not None:
            self._configure()
            self._armed = True

    def _configure(self) -> None:
        """Send CONFIG (the frame timeout) until the board answers, within ``open_timeout``."""
        give_up = time.monotonic() + self.params.open_timeout
        status = Status.TIMEOUT
        while time.monotonic() < give_up:
            status = self._exchange(CONFIG, None)
            if status in (Status.OK, Status.DEVICE_EXCEPTION):
                return
            if status == Status.DISCONNECTED:
                break
        port, self._serial = self._serial, None
        if port is not None:
            port.close()
        raise TransportError(f"{self.describe()}: the board did not answer CONFIG (frame timeout "
                             f"{self.params.frame_timeout * 1e3:g} ms) within {self.params.open_timeout:g} s: "
                             f"{status.name.lower()}")

    def _close(self) -> None:
        if self._serial is None:
            return
        try:
            if not self.reconnecting:
                self.shutdown = self._disable()
        finally:
            port, self._serial = self._serial, None
            if port is not None:
                try:
                    port.close()
                except Exception:  # noqa: BLE001 - closing a broken port must not raise
                    pass

    def _disable(self) -> Shutdown:
        """The last (safe) outputs with the driver off; confirmed by a SAMPLE without the enabled bit, retried."""
        started = time.monotonic()
        tries, status = 0, Status.TIMEOUT
        while time.monotonic() - started < DISABLE_TIME and self._serial is not None:
            tries += 1
            status = self._exchange(framing.COMMAND, None, enable=False)
            if status in (Status.OK, Status.DEVICE_EXCEPTION) and not self.status & STATUS_ENABLED:
                took = time.monotonic() - started
                return Shutdown(True, False, f"{self.describe()}: safe outputs and driver off confirmed by the "
                                             f"board in {took * 1e3:.1f} ms ({tries} {'try' if tries == 1 else 'tries'}); "
                                             f"board status 0x{self.status:02X}")
        enabled = bool(self.status & STATUS_ENABLED)
        return Shutdown(False, enabled, f"{self.describe()}: safe outputs and driver off NOT confirmed by the board "
                                        f"within {DISABLE_TIME:g} s ({tries} {'try' if tries == 1 else 'tries'}, last "
                                        f"{status.name.lower()}); its last status 0x{self.status:02X} says "
                                        f"{'enabled' if enabled else 'disabled'}")

    def _frame(self, message_type: int, enable: bool = True) -> bytes:
        self._sequence = (self._sequence + 1) & 0xFF
        if message_type == POLL:
            return framing.encode_frame(self._sequence, POLL, b"")
        if message_type == CONFIG:
            milliseconds = round(self.params.frame_timeout * 1e3)
            return framing.encode_frame(self._sequence, CONFIG, CONFIG_FORMAT.pack(min(0xFFFF, milliseconds)))
        values = self._values
        for slot, value in zip(self._out_slot, self._outputs):
            values[slot] = codecs.saturate(value, self._out_types[slot])
        payload = self._command.pack(FLAG_ENABLE if enable else 0, *values)
        return framing.encode_frame(self._sequence, framing.COMMAND, payload)

    def _exchange(self, message_type: int, raw_inputs: list[float] | None, enable: bool = True) -> Status:
        from serial import SerialTimeoutException

        port = self._serial
        if port is None:
            return Status.DISCONNECTED
        deadline = time.monotonic() + self.timeout
        try:
            if port.in_waiting:
                port.reset_input_buffer()  # late replies to timed-out requests
            self._reader.clear()
            port.write(self._frame(message_type, enable))
            status = Status.TIMEOUT
            while True:
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    return status
                if not select.select((port.fileno(),), (), (), remaining)[0]:
                    continue
                data = port.read(port.in_waiting or 1)
                if not data:
                    continue
                for chunk in self._reader.feed(data):
                    error, sequence, kind, payload = framing.decode_frame(chunk)
                    if error:
                        status = Status.CRC_ERROR
                        continue
                    if sequence != self._sequence or kind != framing.SAMPLE or len(payload) != self._sample.size:
                        continue  # a reply to an earlier request
                    return self._accept(payload, raw_inputs)
        except SerialTimeoutException:  # the write did not drain within the budget
            return Status.TIMEOUT
        except (OSError, ValueError, TypeError):
            self._drop_port()
            return Status.DISCONNECTED

    def _drop_port(self) -> None:
        port, self._serial = self._serial, None
        try:
            port.close()
        except Exception:  # noqa: BLE001
            pass

    def _accept(self, payload: bytes, raw_inputs: list[float] | None) -> Status:
        fields = self._sample.unpack(payload)
        self.status, self.counter = fields[0], fields[1]
        if raw_inputs is not None:
            for i, slot in enumerate(self._in_slot):
                raw_inputs[i] = float(fields[2 + slot])
        if self.status & STATUS_FAULT:
            self.last_device_error = f"board status 0x{self.status:02X} has the fault bit (0x{STATUS_FAULT:02X})"
            return Status.DEVICE_EXCEPTION
        if raw_inputs is not None and self._stale.update(self.counter):
            return Status.STALE
        return Status.OK

    def _read(self, t: float, raw_inputs: list[float]) -> Status:
        return self._exchange(framing.COMMAND if self.params.combined else POLL, raw_inputs)

    def _write(self, t: float, raw_outputs: Sequence[float]) -> Status:
        self._outputs[:] = raw_outputs
        if self.params.combined:
            return Status.OK if self._serial is not None else Status.DISCONNECTED
        return self._exchange(framing.COMMAND, None)


def _slot(fields: list[str], channel: Any, side: str) -> int:
    try:
        return fields.index(channel.source)
    except ValueError:
        raise ConfigError(f"io.links.serial.{side}: no field for channel {channel.name!r} (signal "
                          f"{channel.source!r}); fields are {fields}") from None


def make(url: str, profile: Any) -> SerialTransport:
    """Build from ``serial:///dev/ttyACM0?baud=115200``."""
    parts = parse_url(url, "serial")
    params = link_params(profile, "serial", Params, parts.query)
    port = parts.path or params.port
    if not port:
        raise ConfigError(f"io URL {url!r}: serial needs a port, e.g. serial:///dev/ttyACM0?baud=115200")
    from rtctl.scaling.linear import OutputStage

    transport = SerialTransport(params, profile.io.inputs, profile.io.outputs, profile.scan.period, port,
                                OutputStage(profile.io.outputs).safe_raw())
    feasibility.check("serial", transport.estimate(), profile.scan.period, params.io_budget)
    return transport
