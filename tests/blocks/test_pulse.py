"""MV word -> pulse frequency + direction per region, CP1H limits."""

import pytest

from rtctl.errors import ConfigError
from rtctl.blocks.pulse import PulseScaling


def test_inverted_region_0_to_7500_hz_around_mid_scale():
    out = PulseScaling(4095, 0.0, 7500.0)
    assert out.update(2047.5) == 0.0 and out.direction == 1.0
    assert out.update(4095) == 7500.0 and out.direction == 1.0
    assert out.update(0) == 7500.0 and out.direction == 0.0
    assert out.update(2047.5 + 2047.5 / 2) == 3750.0
    assert out.update(2047.5 - 2047.5 / 4) == 1875.0 and out.direction == 0.0


def test_pendulum_region_never_below_4000_hz():
    out = PulseScaling(4095, 4000.0, 9500.0)
    assert out.update(2047.5) == 4000.0
    assert out.update(4095) == 9500.0
    assert out.update(-100) == 9500.0 and out.direction == 0.0  # clamped to full deviation


def test_reverse_swaps_direction_and_inverse_map():
    out = PulseScaling(4095, 0.0, 7500.0, reverse=True)
    out.update(3000)
    assert out.direction == 0.0
    mv = out.mv_for(out.frequency, out.direction)
    assert mv == pytest.approx(3000, abs=0.3)


def test_unipolar_mv():
    out = PulseScaling(4095, 0.0, 7500.0, centre=0.0)
    assert out.update(4095) == 7500.0 and out.update(0) == 0.0 and out.direction == 1.0


def test_cp1h_output_limits():
    with pytest.raises(ConfigError, match="30000 Hz"):
        PulseScaling(4095, 0.0, 50_000.0, output=2)
    PulseScaling(4095, 0.0, 100_000.0, output=0)
    with pytest.raises(ConfigError, match="0-3"):
        PulseScaling(4095, 0.0, 1000.0, output=4)
    with pytest.raises(ConfigError, match="frequency_min"):
        PulseScaling(4095, 9500.0, 4000.0)
