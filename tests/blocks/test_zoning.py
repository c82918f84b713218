"""Region detection with hysteresis."""

import math

import pytest

from rtctl.blocks.zoning import INVERTED, PENDULUM, Zoning, wrap_angle
from rtctl.errors import ConfigError

deg = math.radians


def test_seed_regions_without_hysteresis():
    z = Zoning()
    assert z.update(deg(44.9)) == INVERTED
    assert z.update(deg(-45.1)) == PENDULUM
    assert z.update(deg(180)) == PENDULUM
    assert z.update(deg(-30)) == INVERTED
    assert (z.transitions, z.entries) == (2, 1)


def test_hysteresis_band_holds_the_region():
    z = Zoning(hysteresis=deg(4))  # enter below 43 deg, leave above 47 deg
    assert z.update(deg(90)) == PENDULUM
    assert z.update(deg(44)) == PENDULUM
    assert z.update(deg(42.9), t=1.5) == INVERTED and z.last_transition == 1.5
    assert z.update(deg(46.9)) == INVERTED
    assert z.update(deg(-47.1)) == PENDULUM
    assert z.transitions == 2


def test_noise_at_the_boundary_chatters_without_hysteresis_only():
    samples = [deg(45 + (0.3 if i % 2 else -0.3)) for i in range(20)]
    plain, band = Zoning(), Zoning(hysteresis=deg(2))
    for s in samples:
        plain.update(s)
        band.update(s)
    assert plain.transitions == 19 and band.transitions == 0


def test_wrap_for_unwrapped_encoders():
    assert wrap_angle(2 * math.pi + 0.1) == pytest.approx(0.1)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    z = Zoning()
    assert z.update(4 * math.pi + deg(10)) == INVERTED


def test_bad_settings():
    with pytest.raises(ConfigError, match="boundary"):
        Zoning(boundary=0.0)
    with pytest.raises(ConfigError, match="hysteresis"):
        Zoning(hysteresis=deg(100))
