"""Register codecs, serial framing and link URLs: exact values, no I/O."""

from __future__ import annotations

import random

import pytest

from rtctl.errors import ConfigError
from rtctl.transports import codecs, framing
from rtctl.transports.link import StaleCounter, parse_url


@pytest.mark.parametrize("kind, order, value, words", [
    ("int16", "big", -2, [0xFFFE]),
    ("uint16", "big", 65535, [0xFFFF]),
    ("int32", "big", -2, [0xFFFF, 0xFFFE]),
    ("int32", "little", -2, [0xFFFE, 0xFFFF]),
    ("int32", "big", 0x12345678, [0x1234, 0x5678]),
    ("int32", "little", 0x12345678, [0x5678, 0x1234]),
    ("uint32", "little", 100000, [100000 & 0xFFFF, 100000 >> 16]),
])
def test_register_codecs_round_trip(kind, order, value, words):
    layout = codecs.RegisterLayout([(0, kind, order)])
    out = [0] * codecs.width(kind)
    layout.encode([value], out)
    assert out == words
    raw = [0.0]
    layout.decode(out, raw)
    assert raw == [value]


def test_a_layout_codes_each_channel_at_its_own_offset_in_channel_order():
    # channels listed out of address order, a gap between them, 32-bit values in both word orders
    layout = codecs.RegisterLayout([(5, "int16", "big"), (0, "int32", "little"), (2, "uint32", "big")])
    words = [0] * 6
    layout.encode([-3.0, -70000.0, 0x12345678], words)
    assert words == [(-70000) & 0xFFFF, ((-70000) >> 16) & 0xFFFF, 0x1234, 0x5678, 0, 0xFFFD]
    raw = [0.0] * 3
    layout.decode(words, raw)
    assert raw == [-3.0, -70000.0, float(0x12345678)]
    assert layout.span == (0, 6)


def test_encoding_rounds_and_saturates_instead_of_wrapping():
    assert codecs.saturate(2.5, "int16") == 3
    assert codecs.saturate(-2.5, "int16") == -3
    assert codecs.saturate(40000.0, "int16") == 32767
    assert codecs.saturate(-1.0, "uint16") == 0
    assert codecs.saturate(-3e9, "int32") == -0x80000000


def test_unknown_register_type_is_a_config_error():
    with pytest.raises(ConfigError, match="int16, uint16, int32, uint32"):
        codecs.width("float32")


def test_crc16_ccitt_check_value():
    assert framing.crc16_ccitt(b"123456789") == 0x29B1


def test_cobs_round_trip_and_no_zero_bytes():
    rng = random.Random(1)
    for size in (0, 1, 253, 254, 255, 300):
        for data in (bytes(size), bytes(rng.randrange(256) for _ in range(size)), b"\x01" * size):
            encoded = framing.cobs_encode(data)
            assert 0 not in encoded
            assert framing.cobs_decode(encoded) == data


def test_frame_layout_is_as_documented():
    frame = framing.encode_frame(7, framing.COMMAND, b"\x01\x02")
    assert frame[-1] == 0
    body = framing.cobs_decode(frame[:-1])
    assert body[:3] == bytes((2, 7, framing.COMMAND)) and body[3:5] == b"\x01\x02"
    assert int.from_bytes(body[5:7], "big") == framing.crc16_ccitt(body[:5])
    assert len(frame) == framing.wire_size(2)
    assert framing.decode_frame(frame[:-1]) == (framing.FrameError.NONE, 7, framing.COMMAND, b"\x01\x02")


def test_damaged_frames_are_rejected():
    frame = bytearray(framing.encode_frame(1, framing.SAMPLE, b"abcdef")[:-1])
    for index in range(len(frame)):
        for bit in range(8):
            damaged = bytearray(frame)
            damaged[index] ^= 1 << bit
            for chunk in bytes(damaged).split(b"\x00"):
                if chunk:
                    assert framing.decode_frame(chunk)[0] != framing.FrameError.NONE


def test_frame_reader_splits_a_stream_and_keeps_partial_frames():
    a, b = framing.encode_frame(1, 1, b"x"), framing.encode_frame(2, 1, b"yz")
    reader = framing.FrameReader()
    stream = b"garbage\x00" + a + b
    chunks = reader.feed(stream[:12]) + reader.feed(stream[12:])
    decoded = [framing.decode_frame(c) for c in chunks]
    assert [d[1] for d in decoded if d[0] == framing.FrameError.NONE] == [1, 2]


def test_link_urls():
    url = parse_url("modbus-tcp://127.0.0.1:5020", "modbus-tcp")
    assert (url.host, url.port) == ("127.0.0.1", 5020)
    url = parse_url("serial:///dev/pts/5?baud=115200", "serial")
    assert url.path == "/dev/pts/5" and url.query == {"baud": "115200"}
    url = parse_url("can://socketcand/127.0.0.1:29536/can0", "can")
    assert url.host == "socketcand" and url.path == "/127.0.0.1:29536/can0"
    with pytest.raises(ConfigError, match="expected scheme 'serial'"):
        parse_url("modbus-tcp://x:1", "serial")


def test_stale_counter_flags_a_value_that_stops_changing():
    stale = StaleCounter(3)
    assert [stale.update(v) for v in (1, 2, 2, 2, 2, 3)] == [False, False, False, False, True, False]
