"""The RTU emulator against a master rtctl did not write (minimalmodbus), over a pty.

Checks the device model of :mod:`rtctl_hil.rtu_slave`: its own address only,
broadcast writes applied without a reply, an unknown function code answered
with exception 1 and the next request answered at once, a bad CRC dropped.
"""

from __future__ import annotations

import minimalmodbus
import pytest
import serial

from rtctl.profile.loader import load_profile
from rtctl.transports.link import link_params
from rtctl.transports.modbus import Params

from rtctl_hil.emulator import PlantEmulator
from rtctl_hil.modbus_server import ModbusDrive, SlaveThread
from rtctl_hil.rtu_slave import with_crc


@pytest.fixture
def line():
    profile = load_profile("cp1h-cart")
    emulator = PlantEmulator(profile)
    emulator.start()
    slave = SlaveThread(ModbusDrive(emulator, link_params(profile, "modbus-rtu", Params, {})), "modbus-rtu")
    port = serial.Serial(slave.url.split("://")[1].split("?")[0], 115200, parity=serial.PARITY_NONE, timeout=0.3)
    try:
        yield emulator, port
    finally:
        port.close()
        slave.stop()
        emulator.stop()


def instrument(port: serial.Serial, address: int) -> minimalmodbus.Instrument:
    master = minimalmodbus.Instrument(port.port, address, close_port_after_each_call=False)
    master.serial.close()
    master.serial = port
    return master


def test_minimalmodbus_reads_and_writes_the_drive(line):
    emulator, port = line
    drive = instrument(port, 1)
    words = drive.read_registers(0, 6)
    assert words[2] == int(emulator.raw_inputs()[1]), "pendulum angle word"
    assert words[4] == 0x0021, "status word: disabled until the control word enables it"
    drive.write_registers(10, [1000, 0, 1, 0x000F])
    assert emulator.commanded == (1000.0, 1.0) and emulator.enabled


def test_only_its_own_address_and_broadcast_writes_without_a_reply(line):
    emulator, port = line
    with pytest.raises(minimalmodbus.NoResponseError):
        instrument(port, 2).read_registers(0, 6)
    broadcast = instrument(port, 0)  # minimalmodbus waits for no reply at address 0
    broadcast.write_registers(10, [2500, 0, 0, 0x000F])
    assert port.read(8) == b"", "a broadcast is never answered"
    assert emulator.commanded == (2500.0, 0.0), "... but applied"
    assert instrument(port, 1).read_registers(10, 4) == [2500, 0, 0, 0x000F]


def test_unknown_function_code_is_exception_1_and_the_next_request_is_answered(line):
    _, port = line
    port.write(with_crc(bytes((1, 0x41))))
    assert port.read(5) == with_crc(bytes((1, 0xC1, 0x01)))
    port.write(with_crc(bytes.fromhex("01 03 0000 0000")))   # quantity 0
    assert port.read(5) == with_crc(bytes((1, 0x83, 0x03)))
    port.write(with_crc(bytes.fromhex("01 03 0000 0002"))[:-1] + b"\x00")   # a bad CRC: dropped
    assert port.read(7) == b""
    assert len(instrument(port, 1).read_registers(0, 2)) == 2, "answered on the first try"


def test_a_refused_fc23_writes_nothing(line):
    emulator, port = line
    instrument(port, 1).write_registers(10, [1000, 0, 1, 0x000F])
    # read range outside the image (registers 200..205): exception 2, and its write part is not applied either
    port.write(with_crc(bytes.fromhex("01 17 00c8 0006 000a 0004 08 0bb8 0000 0000 000f")))
    assert port.read(5) == with_crc(bytes((1, 0x97, 0x02)))
    assert emulator.commanded == (1000.0, 1.0)
    assert instrument(port, 1).read_registers(10, 4) == [1000, 0, 1, 0x000F]
