"""The emulated drive as a Modbus RTU slave on a pty, framed as a device frames RTU.

The device model (what a real RTU slave on an RS-485 line does):

* it answers only its own address (``device_id``); a frame for another
  slave is ignored (no reply), as the other slave on the line answers it;
* address 0 is broadcast: writes (FC 6, FC 16) are applied and never
  answered; other broadcast requests are ignored;
* a frame ends where its function code says (FC 3, 4, 6: 8 bytes; FC 16 and
  23: by their byte count) or, for any other function code, at the silent
  interval (3.5 characters, 1.75 ms above 19200 baud): a valid-CRC frame with a
  function code it does not serve is answered with exception 1 and the next
  request is answered at once;
* a frame that fails its CRC is dropped without a reply (the master times
  out), as the serial line spec says;
* the requests are :class:`rtctl_hil.pdu_server.PduServer`'s (FC 3, 6, 16,
  23 and their exceptions), the same as the TCP slave's.

The register image and its meaning (control word, communication timeout,
status word, sample counter) are :class:`rtctl_hil.modbus_server.ModbusDrive`'s.
A pty has no baud timing, so replies come as fast as the host copies them.
"""

from __future__ import annotations

import os
import select
import struct
import threading
import time

from rtctl.transports.feasibility import modbus_rtu_silent_interval

from rtctl_hil.pdu_server import PduServer
from rtctl_hil.pty_pair import Pty

BROADCAST = 0


def crc16(data: bytes) -> int:
    """Modbus RTU CRC-16 (poly 0xA001 reflected, init 0xFFFF); sent low byte first."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
    return crc


def with_crc(frame: bytes) -> bytes:
    return frame + struct.pack("<H", crc16(frame))


def frame_length(buffer: bytes) -> int | None:
    """Length of the request at the start of ``buffer``; None when it cannot tell yet.

    From the function code for the served ones; for any other function code,
    the shortest start of the buffer that ends in its own valid CRC (a slave
    that knows the function would know its length; one that does not waits
    for the silent interval, which this ends early when the frame is whole).
    """
    if len(buffer) < 2:
        return None
    function = buffer[1]
    if function in (3, 6):
        return 8
    if function == 16:
        return 9 + buffer[6] if len(buffer) > 6 else None
    if function == 23:
        return 13 + buffer[10] if len(buffer) > 10 else None
    return next((n for n in range(4, len(buffer) + 1)
                 if crc16(buffer[:n - 2]) == struct.unpack_from("<H", buffer, n - 2)[0]), None)


class RtuSlave:
    """Serves ``drive`` (a :class:`~rtctl_hil.modbus_server.ModbusDrive`) on a fresh pty; clients open :attr:`path`."""

    def __init__(self, drive, baud: int = 115200) -> None:
        self.drive = drive
        self.server = PduServer(drive)
        self.address = drive.params.device_id
        self.gap = modbus_rtu_silent_interval(baud, 10)
        self.pty = Pty()
        self.path = self.pty.path
        #: frames answered, ignored (another address or a broadcast read), dropped (CRC), broadcast writes applied
        self.counts = {"answered": 0, "ignored": 0, "dropped": 0, "broadcast": 0}
        self._running = True
        self._thread = threading.Thread(target=self._run, name="rtu-slave", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        fd, buffer = self.pty.master, b""
        while self._running:
            ready = select.select((fd,), (), (), self.gap if buffer else 0.05)[0]
            if not ready:
                if buffer:  # the silent interval ended the frame
                    self._frame(buffer)
                    buffer = b""
                continue
            try:
                buffer += os.read(fd, 4096)
            except OSError:
                time.sleep(0.01)  # no client has the port open
                buffer = b""
                continue
            while (length := frame_length(buffer)) is not None and len(buffer) >= length:
                self._frame(buffer[:length])
                buffer = buffer[length:]

    def _frame(self, frame: bytes) -> None:
        if len(frame) < 4 or crc16(frame[:-2]) != struct.unpack("<H", frame[-2:])[0]:
            self.counts["dropped"] += 1
            return
        address, pdu = frame[0], frame[1:-2]
        if address not in (self.address, BROADCAST):
            self.counts["ignored"] += 1
            return
        emulator = self.drive.emulator
        if address == BROADCAST:
            if pdu[0] in (6, 16) and not self.server.answer(pdu)[0] & 0x80:
                self.counts["broadcast"] += 1
            else:
                self.counts["ignored"] += 1
            return
        reply = self.server.answer(pdu)
        if emulator.faults.hold_reply(emulator.now()):
            return
        self.counts["answered"] += 1
        try:
            os.write(self.pty.master, emulator.faults.damage(with_crc(bytes((address,)) + reply)))
        except OSError:
            pass

    def stop(self) -> None:
        self._running = False
        self._thread.join(timeout=1.0)
        self.pty.close()

