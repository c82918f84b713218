"""An emulator and its device server inside the calling process, over real sockets and ptys.

For the transport contract tests and the link benchmarks, which need the
device at hand (to switch faults on and off, to compare what it holds with
what the transport reports).  ``rtctl hil serve`` runs the same pieces in a
process of their own.
"""

from __future__ import annotations

import os
from typing import Any

from rtctl import plugins
from rtctl.transports.link import link_params

from rtctl_hil.emulator import PlantEmulator
from rtctl_hil.faults import FaultPlan

#: link names: the transports' plus ``can-virtual`` (the drive on python-can's in-process bus)
LINKS = ("modbus-tcp", "modbus-rtu", "can", "can-virtual", "serial")


class LoopbackDevice:
    """The profile's plant behind ``link``; :attr:`url` is what ``--io`` takes."""

    def __init__(self, profile: Any, link: str, faults: FaultPlan | None = None, oversample: float = 2.0) -> None:
        transport = "can" if link == "can-virtual" else link
        self.link = link
        self.params = link_params(profile, transport, plugins.params_type("transport", transport, profile.path), {})
        self.emulator = PlantEmulator(profile, oversample=oversample, faults=faults)
        self.faults = self.emulator.faults
        self.emulator.start()
        self._parts: list[Any] = []
        self.drive: Any = None
        try:
            self.url = self._start(profile)
        except BaseException:
            self.stop()
            raise

    def _start(self, profile: Any) -> str:
        if self.link in ("modbus-tcp", "modbus-rtu"):
            from rtctl_hil.modbus_server import ModbusDrive, SlaveThread

            slave = SlaveThread(ModbusDrive(self.emulator, self.params), self.link)
            self._parts.append(slave)
            return slave.url
        if self.link == "serial":
            from rtctl_hil.serial_device import SerialBoard

            board = SerialBoard(self.emulator, self.params)
            self._parts.append(board)
            return f"serial://{board.path}?baud={self.params.baud}"
        from rtctl_hil.cia402_drive import Cia402Drive

        channel = f"rtctl-loopback-{os.getpid()}-{id(self)}"
        self.drive = Cia402Drive(self.emulator, self.params, channel)
        self._parts.append(self.drive)
        if self.link == "can-virtual":
            return f"can://virtual/{channel}"
        from rtctl_hil.socketcand_server import SocketcandServer

        server = SocketcandServer(self.emulator, "127.0.0.1", 0, self.params.channel, channel, self.drive.service)
        self._parts.insert(0, server)
        return server.url()

    def truth(self) -> tuple[float, ...]:
        """The raw inputs the device would report now."""
        return self.emulator.raw_inputs()

    def stop(self) -> None:
        for part in self._parts:
            part.stop()
        self._parts.clear()
        self.emulator.stop()
