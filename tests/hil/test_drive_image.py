"""The emulated drive's register image while its samples and conversions are reused (no sockets).

The drive encodes a sample into the image only when the sample is new and
decodes the output words only when one changed; the emulator converts a
command only when it differs from the one it holds.  These tests pin what a
request sees either way: a read after a write into the input words, a
command after a disable, a one-word write of an output.
"""

from __future__ import annotations

import struct

import pytest

from rtctl.profile.loader import load_profile
from rtctl.transports.link import link_params
from rtctl.transports.modbus import Params

from rtctl_hil.emulator import PlantEmulator
from rtctl_hil.modbus_server import ModbusDrive
from rtctl_hil.pdu_server import PduServer

ENABLE, DISABLE = 0x000F, 0x0006


def fc23(frequency: int, direction: int = 0, control: int = ENABLE) -> bytes:
    """Read registers 0-5, write 10-13 (pulse frequency low word first, direction, control word)."""
    return struct.pack(">BHHHHB4H", 23, 0, 6, 10, 4, 8, frequency & 0xFFFF, frequency >> 16, direction, control)


@pytest.fixture
def drive():
    profile = load_profile("cp1h-cart")
    drive = ModbusDrive(PlantEmulator(profile), link_params(profile, "modbus-tcp", Params, {}))
    drive.emulator.resolution = 1e9   # no integration: the plant stays where it is, its sample too
    return drive


def test_a_write_into_the_input_words_is_overwritten_by_the_next_read(drive):
    server = PduServer(drive)
    first = server.answer(fc23(1000))[2:]
    assert server.answer(struct.pack(">BHHB4H", 16, 0, 4, 8, 0xDEAD, 0xBEEF, 0x0ABC, 7)) == bytes((16, 0, 0, 0, 4))
    assert server.answer(struct.pack(">BHH", 3, 0, 6))[2:] == first, "the same sample, encoded again"
    assert drive._image[:4] == list(struct.unpack(">4H", first[:8]))


def test_each_command_reaches_the_plant_input_as_it_changes(drive):
    server, emulator = PduServer(drive), drive.emulator
    for frequency in (1000, 1000, 2500, 2500, 1000):
        server.answer(fc23(frequency, direction=1))
        assert emulator.commanded == (float(frequency), 1.0)
        assert emulator.u == [float(frequency), 1.0]
    server.answer(struct.pack(">BHH", 6, 10, 3000))   # the frequency's low word alone
    assert emulator.commanded == (3000.0, 1.0) and emulator.u == [3000.0, 1.0]


def test_a_held_command_applies_again_after_a_disable_and_an_enable(drive):
    server, emulator = PduServer(drive), drive.emulator
    server.answer(fc23(1500))
    server.answer(fc23(1500, control=DISABLE))
    assert not emulator.enabled and emulator.u == [0.0, 0.0]
    server.answer(fc23(1500, control=DISABLE))
    assert emulator.u == [0.0, 0.0], "the same command while disabled applies nothing"
    server.answer(fc23(1500))
    assert emulator.enabled and emulator.u == [1500.0, 0.0]
    server.answer(fc23(1500))
    assert emulator.u == [1500.0, 0.0]
