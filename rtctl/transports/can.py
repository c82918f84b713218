"""CAN transport: a CANopen CiA 402 drive subset over python-can.

What it speaks (CiA 301 / CiA 402, predefined connection set)::

    NMT      0x000        [0x01, node]  start remote node (operational)
    SYNC     0x080        []            each scan; the drive samples its TPDOs on it
    RPDOn    0x200+0x100(n-1)+node      controlword + target velocity / torque / voltage
    TPDOn    0x180+0x100(n-1)+node      statusword + position / velocity
    HEARTBEAT 0x700+node  [state]       0x05 operational, 0x7F pre-operational
    SDO      0x600+node / 0x580+node    expedited download (0x1016:01 when the scan starts)
    EMCY     0x080+node   [code, reg..] the drive's emergency message (0x8130: heartbeat lost)

When the scan starts (``start_exchange``, and again at every reconnect
after) the drive's heartbeat consumer (CiA 301 object 0x1016 sub 1: master
node id << 16 | time in ms) is set by SDO to ``heartbeat_consumer``, and
from then on the runtime produces its own heartbeat (0x700 + ``master_node``,
state operational) every ``heartbeat_period`` from the scan: a runtime that
stops (crashed, SIGSTOP, a hung host) stops its heartbeat, and the drive
applies its fault reaction by itself.

At ``open`` the node is started (NMT) and enabled with the controlword
sequence shutdown (0x0006) -> switch on (0x0007) -> enable operation
(0x000F), each step confirmed by the statusword (ready to switch on, switched
on, operation enabled); a faulted drive is first reset (0x0080).  On close the
RPDOs carry the last (safe) outputs with controlword shutdown, with SYNCs until
the statusword leaves operation enabled, for up to ``DISABLE_TIME``
(:attr:`~rtctl.transports.base.Transport.shutdown`).

Library choice: python-can directly.  ``canopen`` (installed) fits a
configuration tool better than a scan loop: its ``Network`` runs a Notifier
receive thread and per-message callbacks, configures PDOs through SDO against
an EDS object dictionary, and has no call that waits for "this SYNC's TPDOs"
with a bounded deadline.  The subset above is small, the PDO layout is static
(in the profile, as the drive was configured with its own tool), and a scan
needs one send of RPDO + SYNC and one bounded wait for the TPDOs: about 150
lines with python-can and no extra thread.  For socketcand the bus is
:class:`rtctl.transports.socketcand.SocketcandBus`, not python-can's client,
which rejects a handshake reply that shares a TCP segment with a frame.

URL and handshake errors are one line each: a malformed URL, an unknown
interface or a port outside 1-65535 is a ConfigError (exit 2); a daemon that
cannot be reached or refuses the bus name is a TransportError (exit 3).

Per-cycle exchange: ``read`` sends SYNC and waits for every mapped TPDO
until ``io_budget`` x ``scan.period``; ``write`` sends the RPDOs, which the
drive applies at once (transmission type 255) and which need no reply, so the
outputs reach the drive in the scan that computed them.  With ``combined``
the RPDOs wait for the next scan's SYNC (one burst per scan, PLC I/O-refresh
style), which costs one scan of output delay: on quanser-rip at 1 kHz that
quadrupled the pendulum-angle RMS in the HIL run (docs/field-io.md).

Faults as values: a missing TPDO is ``TIMEOUT``; a TPDO of the wrong length or
an error frame ``CRC_ERROR`` (real CAN controllers drop CRC-failed frames in
hardware, so on a real bus this shows as a timeout); no heartbeat for
``heartbeat_timeout`` is ``STALE``; a socket error ``DISCONNECTED``; a
statusword with the fault bit ``DEVICE_EXCEPTION``.
"""

from __future__ import annotations

import dataclasses
import struct
import time
from collections.abc import Sequence
from typing import Any, Literal

from rtctl.errors import ConfigError, TransportError
from rtctl.profile.fields import number, option, quantity
from rtctl.profile.record import record
from rtctl.transports import feasibility
from rtctl.transports.base import Shutdown, Status
from rtctl.transports.link import DISABLE_TIME, FieldTransport, io_timeout, link_params, parse_url

NMT, SYNC, HEARTBEAT, EMCY, SDO_REQUEST, SDO_RESPONSE = 0x000, 0x080, 0x700, 0x080, 0x600, 0x580
#: CiA 301 heartbeat consumer time, object 0x1016 sub 1
HEARTBEAT_CONSUMER = (0x1016, 0x01)
SDO_DOWNLOAD_4, SDO_DOWNLOAD_OK, SDO_ABORT = 0x23, 0x60, 0x80
#: EMCY error codes (CiA 301) the drive may send, by name
EMCY_CODES = {0x0000: "error reset", 0x8130: "heartbeat lost: the drive's heartbeat consumer timed out",
              0x8100: "communication error"}
NMT_START, NMT_STOP, NMT_PRE_OPERATIONAL = 0x01, 0x02, 0x80
STATE_OPERATIONAL, STATE_PRE_OPERATIONAL, STATE_BOOTUP = 0x05, 0x7F, 0x00

CONTROL_SHUTDOWN, CONTROL_SWITCH_ON, CONTROL_ENABLE, CONTROL_FAULT_RESET = 0x0006, 0x0007, 0x000F, 0x0080
#: statusword (mask, value) of the CiA 402 states the enable sequence passes
READY_TO_SWITCH_ON = (0x006F, 0x0021)
SWITCHED_ON = (0x006F, 0x0023)
OPERATION_ENABLED = (0x006F, 0x0027)
STATUS_FAULT = 0x0008

CONTROLWORD, STATUSWORD = "controlword", "statusword"

_FORMATS = {"int8": "b", "uint8": "B", "int16": "h", "uint16": "H", "int32": "i", "uint32": "I"}


def rpdo_id(number: int, node: int) -> int:
    return 0x200 + 0x100 * (number - 1) + node


def tpdo_id(number: int, node: int) -> int:
    return 0x180 + 0x100 * (number - 1) + node


@record
class PdoField:
    """One mapped object: a channel signal, or ``controlword`` / ``statusword``."""

    signal: str = option(doc="channel signal, or 'controlword' (RPDO) / 'statusword' (TPDO)")
    type: Literal["int8", "uint8", "int16", "uint16", "int32", "uint32"] = option("int32")


@record
class Pdo:
    number: int = number(minimum=1, maximum=4, doc="PDO number: COB-ID 0x180/0x200 + 0x100 (n-1) + node")
    fields: tuple[PdoField, ...] = option(doc="mapped objects in byte order, at most 8 bytes")


def pdo_format(pdo: Pdo) -> struct.Struct:
    layout = struct.Struct("<" + "".join(_FORMATS[f.type] for f in pdo.fields))
    if layout.size > 8:
        raise ConfigError(f"PDO {pdo.number}: mapped fields take {layout.size} bytes, a CAN frame carries 8")
    return layout


@record
class Params:
    """``io.links.can``."""

    rpdo: tuple[Pdo, ...] = option(doc="receive PDOs of the drive (what the runtime sends)")
    tpdo: tuple[Pdo, ...] = option(doc="transmit PDOs of the drive (what it sends on SYNC)")
    interface: str = option("socketcand", doc="python-can interface: socketcan (a Pi), socketcand, virtual")
    channel: str = option("can0", doc="CAN channel (socketcand: the bus name on the server)")
    host: str = option("127.0.0.1", doc="socketcand server address")
    port: int = number(29536, minimum=1, maximum=65535, doc="socketcand server port")
    bitrate: float = quantity("baud", 1e6, minimum=1e4, maximum=1e6, doc="bus bit rate (feasibility; the bus is set up outside)")
    node_id: int = number(1, minimum=1, maximum=127, doc="CANopen node id of the drive")
    combined: bool = option(False, doc="send RPDOs with the next scan's SYNC (one burst) instead of at write")
    heartbeat_timeout: float = quantity("s", 0.25, minimum=0.0, doc="no heartbeat this long -> STALE (0: not supervised)")
    heartbeat_consumer: float = quantity("s", 0.0, minimum=0.0, maximum=65.535,
                                         doc="the drive's consumer time for the runtime's heartbeat, set when the scan starts (0: not set)")
    heartbeat_period: float = quantity("s", 0.01, minimum=1e-3, doc="the runtime's heartbeat producer period")
    master_node: int = number(127, minimum=1, maximum=127, doc="node id of the runtime's heartbeat (0x700 + id)")
    enable_timeout: float = quantity("s", 1.0, minimum=0.01, doc="open: longest wait for each enable step")
    io_budget: float = number(0.5, minimum=0.01, maximum=1.0, doc="fraction of scan.period the link may take")
    host_latency: float = quantity("s", 3e-4, minimum=0.0, doc="host round trip beyond the bus time, for the feasibility check")


class CanTransport(FieldTransport):
    """CiA 402 drive over CAN; see the module docstring."""

    name = "can"

    def __init__(self, params: Params, input_channels: Sequence[Any], output_channels: Sequence[Any],
                 period: float, safe_raw: Sequence[float]) -> None:
        super().__init__([c.name for c in input_channels], [c.name for c in output_channels])
        self.params = params
        self.timeout = io_timeout(period, params.io_budget)
        node = params.node_id
        outputs = {c.source: i for i, c in enumerate(output_channels)}
        inputs = {c.source: i for i, c in enumerate(input_channels)}
        self._rpdos = tuple((rpdo_id(p.number, node), pdo_format(p),
                             tuple(-1 if f.signal == CONTROLWORD else _slot(outputs, f.signal, p, "rpdo")
                                   for f in p.fields)) for p in params.rpdo)
        self._tpdos = tuple((tpdo_id(p.number, node), pdo_format(p),
                             tuple(-1 if f.signal == STATUSWORD else _slot(inputs, f.signal, p, "tpdo")
                                   for f in p.fields)) for p in params.tpdo)
        mapped_out = {s for _, _, slots in self._rpdos for s in slots if s >= 0}
        mapped_in = {s for _, _, slots in self._tpdos for s in slots if s >= 0}
        if mapped_out != set(range(len(output_channels))) or mapped_in != set(range(len(input_channels))):
            raise ConfigError("io.links.can: every io.inputs channel needs a TPDO field and every io.outputs "
                              "channel an RPDO field (matched by signal)")
        self._tpdo_index = {cob: i for i, (cob, _, _) in enumerate(self._tpdos)}
        self._heartbeat_id = HEARTBEAT + node
        self._emcy_id = EMCY + node
        self._outputs = list(safe_raw)
        self._controlword = CONTROL_SHUTDOWN
        self._received = [False] * len(self._tpdos)
        self._bus: Any = None
        self._step_timeout = params.enable_timeout
        self._last_heartbeat = 0.0
        self._next_master_heartbeat = 0.0
        self._producing = False
        #: last statusword and NMT state the drive reported
        self.statusword = 0
        self.nmt_state = -1
        #: the drive's last EMCY, named by its code ("" when none)
        self.emergency = ""

    # -- feasibility ----------------------------------------------------------------
    def estimate(self) -> feasibility.Estimate:
        sizes = [0] + [fmt.size for _, fmt, _ in self._rpdos] + [fmt.size for _, fmt, _ in self._tpdos]
        return feasibility.can(self.params.bitrate, sizes, self.params.host_latency)

    def exchange_time(self) -> float:
        return self.estimate().seconds

    def describe(self) -> str:
        p = self.params
        where = f"{p.host}:{p.port}/" if p.interface == "socketcand" else ""
        return f"can {p.interface} {where}{p.channel} node {p.node_id}"

    def detail(self) -> str:
        if not self.statusword & STATUS_FAULT:
            return self.emergency
        return f"statusword 0x{self.statusword:04X} (fault)" + (f", {self.emergency}" if self.emergency else "")

    # -- bus ------------------------------------------------------------------------
    def _connect(self) -> Any:
        import can

        p = self.params
        if p.interface == "socketcand":
            from rtctl.transports.socketcand import SocketcandBus

            try:
                return SocketcandBus(p.channel, p.host, p.port, timeout=max(self.timeout, self._step_timeout))
            except (can.CanError, OSError) as error:
                raise TransportError(f"{self.describe()}: {error}") from None
        try:
            return can.Bus(interface=p.interface, channel=p.channel)
        except (can.CanError, OSError) as error:
            raise TransportError(f"{self.describe()}: {error}") from None

    def _send(self, arbitration_id: int, data: bytes) -> bool:
        import can

        try:
            self._bus.send(can.Message(arbitration_id=arbitration_id, data=data, is_extended_id=False))
        except (can.CanError, OSError):
            return False
        return True

    def _send_rpdos(self) -> bool:
        outputs, controlword = self._outputs, self._controlword
        for cob, fmt, slots in self._rpdos:
            values = [controlword if s < 0 else clamp_int(outputs[s], fmt, i) for i, s in enumerate(slots)]
            if not self._send(cob, fmt.pack(*values)):
                return False
        return True

    def _collect(self, raw_inputs: list[float] | None, deadline: float) -> Status:
        """Receive until every TPDO of this SYNC is in or ``deadline`` (monotonic s) passes."""
        import can

        received = self._received
        for i in range(len(received)):
            received[i] = False
        missing = len(received)
        status = Status.OK
        bus = self._bus
        while missing:
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                return status or Status.TIMEOUT
            try:
                message = bus.recv(remaining)
            except (can.CanError, OSError):
                return Status.DISCONNECTED
            if message is None:
                continue
            if message.is_error_frame:
                status = Status.CRC_ERROR
                continue
            cob = message.arbitration_id
            if cob == self._heartbeat_id or cob == self._emcy_id:
                self._node_message(message)
                continue
            index = self._tpdo_index.get(cob)
            if index is None or received[index]:
                continue
            _, fmt, slots = self._tpdos[index]
            if len(message.data) != fmt.size:
                status = Status.CRC_ERROR
                continue
            received[index] = True
            missing -= 1
            for value, slot in zip(fmt.unpack(bytes(message.data)), slots):
                if slot < 0:
                    self.statusword = value
                elif raw_inputs is not None:
                    raw_inputs[slot] = float(value)
        return status

    def _sync(self, raw_inputs: list[float] | None) -> Status:
        deadline = time.monotonic() + self.timeout
        self._drain()
        if not self._produce_heartbeat():
            return Status.DISCONNECTED
        if self.params.combined and not self._send_rpdos():
            return Status.DISCONNECTED
        if not self._send(SYNC, b""):
            return Status.DISCONNECTED
        return self._collect(raw_inputs, deadline)

    def _drain(self) -> None:
        """Take queued frames (late TPDOs, heartbeats) off the bus before this scan's SYNC."""
        import can

        bus = self._bus
        try:
            while (message := bus.recv(0.0)) is not None:
                if message.arbitration_id in (self._heartbeat_id, self._emcy_id):
                    self._node_message(message)
        except (can.CanError, OSError):
            pass

    def _node_message(self, message: Any) -> None:
        """The drive's heartbeat (NMT state) or EMCY (named by its error code)."""
        data = bytes(message.data)
        if message.arbitration_id == self._heartbeat_id:
            self._last_heartbeat = time.monotonic()
            self.nmt_state = data[0] if data else -1
        elif len(data) >= 2:
            code = data[0] | data[1] << 8
            self.emergency = f"EMCY 0x{code:04X} ({EMCY_CODES.get(code, 'device-specific')})"

    def start_exchange(self) -> None:
        """Set the drive's heartbeat consumer by SDO and start producing the runtime's heartbeat."""
        if self.params.heartbeat_consumer > 0.0 and self._bus is not None:
            self._set_heartbeat_consumer()
            self._producing = True
            self._next_master_heartbeat = 0.0
            self._produce_heartbeat()

    def _produce_heartbeat(self) -> bool:
        """The runtime's own heartbeat, when due (sent from the scan, so it stops when the runtime stops)."""
        now = time.monotonic()
        if not self._producing or now < self._next_master_heartbeat:
            return True
        self._next_master_heartbeat = now + self.params.heartbeat_period
        return self._send(HEARTBEAT + self.params.master_node, bytes((STATE_OPERATIONAL,)))

    def _set_heartbeat_consumer(self) -> None:
        """SDO download 0x1016:01 = master node << 16 | consumer time in ms; TransportError on abort or silence."""
        import can

        p = self.params
        milliseconds = max(1, round(p.heartbeat_consumer * 1e3))
        index, sub = HEARTBEAT_CONSUMER
        value = p.master_node << 16 | milliseconds
        request = struct.pack("<BHBI", SDO_DOWNLOAD_4, index, sub, value)
        if not self._send(SDO_REQUEST + p.node_id, request):
            raise TransportError(f"{self.describe()}: cannot send the SDO for the heartbeat consumer")
        give_up = time.monotonic() + self._step_timeout
        while (remaining := give_up - time.monotonic()) > 0.0:
            try:
                message = self._bus.recv(remaining)
            except (can.CanError, OSError) as error:
                raise TransportError(f"{self.describe()}: {error}") from None
            if message is None or message.arbitration_id != SDO_RESPONSE + p.node_id or len(message.data) < 8:
                continue
            command, got_index, got_sub, data = struct.unpack("<BHBI", bytes(message.data[:8]))
            if (got_index, got_sub) != (index, sub):
                continue
            if command == SDO_DOWNLOAD_OK:
                return
            if command == SDO_ABORT:
                raise TransportError(f"{self.describe()}: the drive refused its heartbeat consumer time "
                                     f"(SDO 0x{index:04X}:{sub:02X}): abort code 0x{data:08X}")
        raise TransportError(f"{self.describe()}: no SDO answer for the heartbeat consumer (0x{index:04X}:{sub:02X}) "
                             f"within {self._step_timeout:g} s")

    def _step(self, mask_value: tuple[int, int], controlword: int) -> bool:
        """Send ``controlword`` with SYNCs until the statusword shows the state or the step times out."""
        mask, value = mask_value
        self._controlword = controlword
        give_up = time.monotonic() + self._step_timeout
        while time.monotonic() < give_up:
            if not self.params.combined and not self._send_rpdos():
                return False
            if self._sync(None) == Status.OK and self.statusword & mask == value:
                return True
        return False

    def reconnect(self) -> bool:
        """Reconnect inside the scan: each enable step may take 10 I/O budgets, not ``enable_timeout``."""
        self._step_timeout = min(self.params.enable_timeout, 10.0 * self.timeout)
        try:
            return super().reconnect()
        finally:
            self._step_timeout = self.params.enable_timeout

    # -- hooks ----------------------------------------------------------------------
    def _open(self) -> None:
        self._bus = self._connect()
        try:
            self._enable()
        except TransportError:
            self._shutdown_bus()
            raise

    def _enable(self) -> None:
        self._last_heartbeat = time.monotonic()
        self.emergency = ""
        if self._producing:  # a reconnect: the drive may have restarted and lost its consumer time
            self._set_heartbeat_consumer()
        if not self._send(NMT, bytes((NMT_START, self.params.node_id))):
            raise TransportError(f"{self.describe()}: cannot send NMT start")
        self._sync(None)
        if self.statusword & STATUS_FAULT and not self._step((STATUS_FAULT, 0), CONTROL_FAULT_RESET):
            raise TransportError(f"{self.describe()}: drive fault does not reset (statusword 0x{self.statusword:04X})")
        for state, controlword, label in ((READY_TO_SWITCH_ON, CONTROL_SHUTDOWN, "shutdown"),
                                          (SWITCHED_ON, CONTROL_SWITCH_ON, "switch on"),
                                          (OPERATION_ENABLED, CONTROL_ENABLE, "enable operation")):
            if not self._step(state, controlword):
                raise TransportError(f"{self.describe()}: no answer to controlword {label} "
                                     f"(0x{controlword:04X}) within {self._step_timeout:g} s; "
                                     f"statusword 0x{self.statusword:04X}")
        self._last_heartbeat = time.monotonic()

    def _shutdown_bus(self) -> None:
        bus, self._bus = self._bus, None
        if bus is not None:
            try:
                bus.shutdown()
            except Exception:  # noqa: BLE001 - a broken bus must still close
                pass

    def _close(self) -> None:
        if self._bus is not None:
            if self.reconnecting:   # a broken link: one best-effort shutdown, no wait in the scan
                self._controlword = CONTROL_SHUTDOWN
                self._send_rpdos()
            else:
                self.shutdown = self._disable()
        self._shutdown_bus()

    def _disable(self) -> Shutdown:
        """RPDOs with the last (safe) outputs and controlword shutdown, SYNC until the statusword leaves
        operation enabled (ready to switch on, or fault), for up to ``DISABLE_TIME``."""
        started = time.monotonic()
        self._controlword = CONTROL_SHUTDOWN
        tries, status = 0, Status.TIMEOUT
        mask, enabled_value = OPERATION_ENABLED
        while time.monotonic() - started < DISABLE_TIME:
            tries += 1
            if not self._send_rpdos():
                status = Status.DISCONNECTED
                break
            status = self._sync(None)
            if status == Status.OK and self.statusword & mask != enabled_value:
                took = time.monotonic() - started
                return Shutdown(True, False, f"{self.describe()}: safe outputs and controlword shutdown (0x0006) "
                                             f"confirmed by the drive in {took * 1e3:.1f} ms ({tries} "
                                             f"{'try' if tries == 1 else 'tries'}); statusword 0x{self.statusword:04X}")
        enabled = self.statusword & mask == enabled_value
        return Shutdown(False, enabled, f"{self.describe()}: safe outputs and controlword shutdown (0x0006) NOT "
                                        f"confirmed by the drive within {DISABLE_TIME:g} s ({tries} "
                                        f"{'try' if tries == 1 else 'tries'}, last {status.name.lower()}); its last "
                                        f"statusword 0x{self.statusword:04X} says "
                                        f"{'operation enabled' if enabled else 'not enabled'}")

    def _read(self, t: float, raw_inputs: list[float]) -> Status:
        if self._bus is None:
            return Status.DISCONNECTED
        status = self._sync(raw_inputs)
        if status:
            return status
        if self.statusword & STATUS_FAULT:
            return Status.DEVICE_EXCEPTION
        timeout = self.params.heartbeat_timeout
        if timeout > 0.0 and time.monotonic() - self._last_heartbeat > timeout:
            return Status.STALE
        return Status.OK

    def _write(self, t: float, raw_outputs: Sequence[float]) -> Status:
        outputs = self._outputs
        for i, value in enumerate(raw_outputs):
            outputs[i] = value
        if self._bus is None:
            return Status.DISCONNECTED
        if self.params.combined:
            return Status.OK
        return Status.OK if self._send_rpdos() else Status.DISCONNECTED


_LIMITS = {"b": (-0x80, 0x7F), "B": (0, 0xFF), "h": (-0x8000, 0x7FFF), "H": (0, 0xFFFF),
           "i": (-0x80000000, 0x7FFFFFFF), "I": (0, 0xFFFFFFFF)}


def clamp_int(value: float, fmt: struct.Struct, position: int) -> int:
    low, high = _LIMITS[fmt.format[1 + position]]
    number = int(value + 0.5) if value >= 0.0 else -int(-value + 0.5)
    return low if number < low else high if number > high else number


def _slot(slots: dict[str, int], signal: str, pdo: Pdo, kind: str) -> int:
    try:
        return slots[signal]
    except KeyError:
        raise ConfigError(f"io.links.can.{kind}[{pdo.number}]: field {signal!r} is no channel signal; "
                          f"channels carry {sorted(slots)}") from None


def make(url: str, profile: Any) -> CanTransport:
    """Build from ``can://socketcand/HOST:PORT/CHANNEL``, ``can://socketcan/CHANNEL`` or ``can://virtual/CHANNEL``."""
    parts = parse_url(url, "can")
    params = link_params(profile, "can", Params, parts.query)
    if parts.host:
        import can

        if parts.host not in can.VALID_INTERFACES:
            raise ConfigError(f"io URL {url!r}: unknown CAN interface {parts.host!r}; expected socketcand, "
                              f"socketcan, virtual or another python-can interface")
        segments = [s for s in parts.path.split("/") if s]
        overrides: dict[str, Any] = {"interface": parts.host}
        if parts.host == "socketcand":
            if len(segments) != 2 or ":" not in segments[0]:
                raise ConfigError(f"io URL {url!r}: expected can://socketcand/HOST:PORT/CHANNEL")
            host, _, port = segments[0].rpartition(":")
            if not host:
                raise ConfigError(f"io URL {url!r}: expected a host before ':{port}' (can://socketcand/HOST:PORT/CHANNEL)")
            if not port.isdigit() or not 1 <= int(port) <= 65535:
                raise ConfigError(f"io URL {url!r}: socketcand port must be a number 1-65535, found {port!r}")
            overrides.update(host=host, port=int(port), channel=segments[1])
        elif segments:
            overrides["channel"] = segments[-1]
        params = dataclasses.replace(params, **overrides)
    from rtctl.scaling.linear import OutputStage

    transport = CanTransport(params, profile.io.inputs, profile.io.outputs, profile.scan.period,
                             OutputStage(profile.io.outputs).safe_raw())
    feasibility.check("can", transport.estimate(), profile.scan.period, params.io_budget)
    return transport
