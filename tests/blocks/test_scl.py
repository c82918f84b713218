"""SCL-style scaling: the instruction's formula, rounding, clamping, BCD variant."""

import math

import pytest

from rtctl.errors import ConfigError
from rtctl.blocks.scl import LinearScale, from_bcd, require_binary, signed_word, to_bcd


def test_manual_example_analog_input_to_degrees():
    # 1-5 V as 0000..0FA0 hex scaled to 50..200 C
    scl = LinearScale(0x0000, 50, 0x0FA0, 200, result_range=(0, 9999))
    assert scl(0) == 50 and scl(0x0FA0) == 200
    assert scl(2000) == 125.0
    assert scl(2001) == 125.0  # 125.0375 rounds down
    assert scl(2012) == 125.0 and scl(2014) == 126.0  # 125.45 -> 125, 125.525 -> 126


def test_rounding_half_up_and_reverse_slope():
    scl = LinearScale(0, 0, 10, 5, result_range=(0, 100))
    assert [scl(x) for x in (0, 1, 2, 3)] == [0.0, 1.0, 1.0, 2.0]  # 0.5 -> 1, 1.5 -> 2
    rev = LinearScale(0, 100, 100, 0, result_range=(0, 100))
    assert rev(25) == 75.0


def test_clamping_to_result_range():
    scl = LinearScale(0, 0, 3000, 4095, result_range=(0, 4095))
    assert scl(-10) == 0.0 and scl(3001) == 4095.0 and scl(6000) == 4095.0


def test_round_trip_signed_angle_word_to_pid_range_and_back():
    # signed word +-3000 <-> +-180 deg; then angle onto the 12-bit PID range
    to_angle = LinearScale(-3000, -math.pi, 3000, math.pi, rounding=False)
    to_pv = LinearScale(-math.pi, 0, math.pi, 4095, result_range=(0, 4095))
    back = to_pv.inverse()
    for word in range(-3000, 3001, 37):
        pv = to_pv(to_angle(word))
        assert 0 <= pv <= 4095 and pv == int(pv)
        assert abs(back(pv) - to_angle(word)) <= math.pi / 4095 + 1e-12  # within half a count
    assert to_pv(0.0) == 2048.0  # 2047.5 rounds up
    assert to_angle.inverse()(to_angle(1234)) == pytest.approx(1234)


def test_signed_word_two_complement():
    assert signed_word(0xF448) == -3000 and signed_word(0x0BB8) == 3000
    assert signed_word(0xFFFF) == -1 and signed_word(-5) == -5
    assert signed_word(0x800, bits=12) == -2048


def test_signed_word_every_width():
    for bits in range(1, 54):  # every word a float holds exactly (53-bit mantissa)
        top = 1 << bits
        assert signed_word(float(top // 2), bits) == -float(top // 2)  # the sign bit alone: the most negative
        assert signed_word(float(top - 1), bits) == -1.0
        assert signed_word(float(top // 2 - 1), bits) == float(top // 2 - 1)  # the largest positive, unchanged
    assert signed_word(2.0 ** 63, 64) == -(2.0 ** 63)


def test_bcd_variant_is_flagged_and_refused_for_pid():
    bcd = LinearScale(0, 0, 4095, 9999, bcd=True, name="angle (SCL(194))")
    assert not bcd.binary
    assert bcd.word(4095) == 0x9999 and bcd.word(2048) == to_bcd(5001)
    assert from_bcd(0x1234) == 1234
    with pytest.raises(ValueError):
        from_bcd(0x12A4)
    with pytest.raises(ConfigError, match="BCD"):
        require_binary(bcd)
    require_binary(LinearScale(0, 0, 1, 1))
    with pytest.raises(ConfigError, match="0..9999"):
        LinearScale(0, 0, 1, 1, bcd=True, result_range=(-1, 10))


def test_equal_source_points_is_an_error():
    with pytest.raises(ConfigError, match="As != Bs"):
        LinearScale(5, 0, 5, 10)
