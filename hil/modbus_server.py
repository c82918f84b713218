"""The emulated drive as a Modbus slave: TCP (pymodbus server) or RTU (:mod:`rtctl_hil.rtu_slave`, a pty).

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

The datastore is pymodbus 3.16's ``SimDevice``/``SimData`` (the API that
replaces the deprecated ``ModbusDeviceContext`` / ``ModbusSequentialDataBlock``
in 4.0, and takes register address 0); its ``action`` hook is where the
registers meet the plant (TCP).  Fault injection: latency in the action (the
reply waits), dropped / corrupted / suppressed replies in ``trace_packet``
(the bytes on the wire), a disconnect by shutting the server down and
starting it again; the RTU slave applies the same reply faults to its frames.

RTU is :mod:`rtctl_hil.rtu_slave` (framing, addressing and broadcast as an
RTU device does them) on a pty: the controller opens the path the URL names.
A pty has no baud timing, so RTU here is as fast as the host, not as slow as
the line would be: feasibility uses the arithmetic.  A pty also refuses
parity bits, so the emulated line is 8N1 (the URL it reports says
``parity=N``).
"""

from __future__ import annotations

import asyncio
import logging
import socket
import threading
from collections.abc import Callable, Sequence

from pymodbus.server import ModbusTcpServer
from pymodbus.simulator import DataType, SimData, SimDevice

from rtctl.transports import codecs
from rtctl.transports.modbus import Params, Register

from rtctl_hil.emulator import PlantEmulator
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
        self.start = min(a for a, _ in spans)
        self.count = max(a + w for a, w in spans) - self.start
        self._image = [0] * self.count
        if params.control_word is not None:
            emulator.set_enabled(False)
        self.requests = 0

    def device(self) -> SimDevice:
        """The register image as unit ``device_id``, for the pymodbus TCP server."""
        data = SimData(address=self.start, values=[0] * self.count, datatype=DataType.REGISTERS)
        return SimDevice(id=self.params.device_id, simdata=[data], action=self._action)

    async def _action(self, function_code: int, start_address: int, address: int, count: int,
                      registers: list[int], set_values: list[int] | list[bool] | None) -> None:
        offset = start_address - self.start
        self._request_seen()
        if set_values:
            if function_code != 23:   # a slow drive takes its time before it acts (FC23: in its read part)
                delay = self.emulator.faults.delay()
                if delay > 0.0:
                    await asyncio.sleep(delay)
            self._written(address, list(set_values))
            return None
        self.requests += 1
        delay = self.emulator.faults.delay()
        if delay > 0.0:
            await asyncio.sleep(delay)
        self._refresh()
        registers[offset:offset + self.count] = self._image
        return None

    def read(self, address: int, count: int) -> list[int] | None:
        """A valid read request: the registers ``address`` .. ``address + count - 1``, None outside the image."""
        if address < self.start or address + count > self.start + self.count:
            return None
        self._request_seen()
        self.requests += 1
        self._refresh()
        return self._image[address - self.start:address - self.start + count]

    def write(self, address: int, values: list[int]) -> bool:
        """A valid write request; False (nothing written) outside the image."""
        if address < self.start or address + len(values) > self.start + self.count:
            return False
        self._request_seen()
        self._written(address, values)
        return True

    def _request_seen(self) -> None:
        """Any valid request feeds the communication timeout, unless the drive supervises a life word."""
        if self.params.heartbeat is None:
            self.emulator.watchdog.feed()

    def _written(self, address: int, values: list[int]) -> None:
        image = self._image
        written = range(address - self.start, address - self.start + len(values))
        beat = self.params.heartbeat
        if beat is not None and beat - self.start in written:
            before = image[beat - self.start]
            if int(values[beat - address]) & 0xFFFF != before:
                self.emulator.watchdog.feed()   # the master itself scanned: its life word changed
        for i, value in enumerate(values):
            index = address + i - self.start
            if 0 <= index < self.count:
                image[index] = int(value) & 0xFFFF
        timeout = self.params.comm_timeout
        if timeout is not None and timeout.address - self.start in written:
            self.emulator.watchdog.arm(image[timeout.address - self.start] * timeout.resolution)
            if len(values) == 1:
                return
        raw = [float(codecs.decode(image, r.address - self.start, r.type, r.word_order)) for r in self._outputs]
        control = self.params.control_word
        if control is not None:
            word = image[control.address - self.start]
            if word & control.reset and word != control.enable:
                self.emulator.reset_fault()
            self.emulator.set_enabled(word == control.enable)
        self.emulator.command(raw)

    def _refresh(self) -> None:
        image, start = self._image, self.start
        for value, r in zip(self.emulator.raw_inputs(), self._inputs):
            codecs.encode(value, r.type, r.word_order, image, r.address - start)
        if self.params.status_word is not None:
            word = STATUS_ENABLED if self.emulator.enabled else STATUS_DISABLED
            if self.emulator.faulted:
                word |= self.params.status_word.fault_mask
            image[self.params.status_word.address - start] = word
        if self.params.counter is not None:
            image[self.params.counter - start] = self.emulator.counter


def _trace(emulator: PlantEmulator) -> Callable[[bool, bytes], bytes]:
    faults = emulator.faults

    def trace_packet(sending: bool, data: bytes) -> bytes:
        if not sending:
            return data
        if faults.suppress_reply(emulator.now()):
            return b""
        # Modbus TCP has no CRC: damage the MBAP length so the frame cannot decode
        return faults.damage(data, 4, 6)

    return trace_packet


async def serve_tcp(drive: ModbusDrive, host: str, port: int, stop: asyncio.Event,
                    ready: Callable[[str], None]) -> None:
    """Serve until ``stop`` is set; a planned disconnect shuts the server down and restarts it."""
    logging.getLogger("pymodbus.logging").setLevel(logging.CRITICAL)
    emulator = drive.emulator

    async def start() -> ModbusTcpServer:
        server = ModbusTcpServer(drive.device(), address=(host, port), trace_packet=_trace(emulator))
        await server.serve_forever(background=True)
        return server

    server: ModbusTcpServer | None = await start()
    ready(f"modbus-tcp://{host}:{port}")
    while not stop.is_set():
        try:
            await asyncio.wait_for(stop.wait(), timeout=0.01)
        except asyncio.TimeoutError:
            pass
        down = emulator.faults.link_down(emulator.now())
        if down and server is not None:
            await server.shutdown()
            server = None
            emulator.faults.report_link(True)
        elif not down and server is None:
            server = await start()
            emulator.faults.report_link(False)
    if server is not None:
        await server.shutdown()


async def serve_rtu(drive: ModbusDrive, stop: asyncio.Event, ready: Callable[[str], None],
                    baud: int = 115200) -> None:
    """Serve as an RTU slave (:class:`rtctl_hil.rtu_slave.RtuSlave`) on a pty; the controller opens its path."""
    slave = RtuSlave(drive, baud)
    try:
        ready(f"modbus-rtu://{slave.path}?baud={baud}&parity=N")
        await stop.wait()
    finally:
        slave.stop()


def free_port(host: str) -> int:
    """A TCP port on ``host`` nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind((host, 0))
        return probe.getsockname()[1]


class SlaveThread:
    """The Modbus slave on its own asyncio loop in a background thread.

    For tests and benchmarks that keep the device in their own process;
    ``url`` is what the controller's ``--io`` takes.
    """

    def __init__(self, drive: ModbusDrive, kind: str, host: str = "127.0.0.1", port: int = 0) -> None:
        self.drive = drive
        self.url = ""
        self._ready = threading.Event()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        port = port or free_port(host)
        self._thread = threading.Thread(target=asyncio.run, args=(self._main(kind, host, port),),
                                        name="modbus-slave", daemon=True)
        self._thread.start()
        if not self._ready.wait(10.0):
            raise RuntimeError("the Modbus slave did not start within 10 s")

    def _announce(self, url: str) -> None:
        self.url = url
        self._ready.set()

    async def _main(self, kind: str, host: str, port: int) -> None:
        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        if kind == "modbus-tcp":
            await serve_tcp(self.drive, host, port, self._stop, self._announce)
        else:
            await serve_rtu(self.drive, self._stop, self._announce, self.drive.params.baud)

    def stop(self) -> None:
        if self._loop is not None and self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(timeout=5.0)


def serve(emulator: PlantEmulator, params: Params, kind: str, host: str, port: int,
          ready: Callable[[str], None], stop_signals: Sequence[int] = ()) -> None:
    """Run the Modbus slave (``kind`` ``"modbus-tcp"`` or ``"modbus-rtu"``) until a stop signal."""
    drive = ModbusDrive(emulator, params)
    port = port or free_port(host)

    async def main() -> None:
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for signum in stop_signals:
            loop.add_signal_handler(signum, stop.set)
        if kind == "modbus-tcp":
            await serve_tcp(drive, host, port, stop, ready)
        else:
            await serve_rtu(drive, stop, ready, params.baud)

    asyncio.run(main())
