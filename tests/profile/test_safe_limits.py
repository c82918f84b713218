"""Set points' writable ranges inside the machine's limits, and the travel guard's settings, refused at validate."""

from __future__ import annotations

import pytest

from rtctl.errors import ConfigError
from rtctl.profile.loader import load_profile
from rtctl.scan.runtime import build_program
from tests.conftest import REPO
from tests.test_cli import one_line_error, run

CP1H_CART = (REPO / "firmware_profiles" / "cp1h-cart.yaml").read_text()
CART_SV = "minimum: -100 mm, maximum: 100 mm"
ANGLE_SV = "minimum: -0.05 deg, maximum: 0.05 deg"


def _variant(write_profile, old: str, new: str):
    assert old in CP1H_CART
    return write_profile(CP1H_CART.replace(old, new, 1))


@pytest.mark.parametrize("old, new, expected", [
    (CART_SV, "minimum: -100 mm, maximum: 250 mm",
     "hmi.registers[17].maximum: expected a m value inside the travel limit ±0.24 m of cart_position"),
    (CART_SV, "minimum: -240 mm, maximum: 100 mm",
     "hmi.registers[17].minimum: expected a m value inside the travel limit ±0.24 m of cart_position"),
    (CART_SV, "maximum: 100 mm", "hmi.registers[17].minimum: expected a m value inside the travel limit"),
    (ANGLE_SV, "minimum: -0.05 deg, maximum: 45 deg",
     "hmi.registers[12].maximum: expected a rad value inside the balance region 0 ± 0.523599 rad"),
    ('within: "travel:cart_position"', "within: travel:pendulum_angle",
     "hmi.registers[17].within: expected travel:CHANNEL of an axis of the profile's travel (travel:cart_position)"),
    ("within: balance", "within: the-moon", "hmi.registers[12].within: expected travel:CHANNEL or balance"),
    ("  - position: cart_position\n", "  - position: pendulum_angle\n",
     "travel[0].position: expected an input channel in m, once (cart_position)"),
])
def test_a_range_outside_the_machine_is_refused_with_its_file_line_and_key(write_profile, old, new, expected):
    with pytest.raises(ConfigError) as info:
        load_profile(str(_variant(write_profile, old, new)))
    assert expected in str(info.value) and "variant.yaml:" in str(info.value)


@pytest.mark.parametrize("old, new, expected", [
    ("deceleration: 50 m/s^2", "deceleration: 300 m/s^2",
     "travel[0].deceleration 300 m/s^2 (cart_position) is more than the drive can do: force_limit 150 N"),
    ("    limit: 240 mm\n", "    limit: 250 mm\n", "travel[0].limit 250 mm (cart_position) is not inside the plant's end stops"),
])
def test_a_guard_the_plant_cannot_honour_is_refused_when_the_flow_is_built(write_profile, old, new, expected):
    with pytest.raises(ConfigError) as info:
        build_program(load_profile(str(_variant(write_profile, old, new))), "plc-flow")
    assert expected in str(info.value)


def test_rtctl_validate_says_it_in_one_line_and_exits_2(rtctl_cmd, write_profile):
    bad = _variant(write_profile, CART_SV, "minimum: 0, maximum: 65535")
    line = one_line_error(run(rtctl_cmd, "validate", str(bad)))
    assert "hmi.registers[17].maximum" in line and "travel limit" in line and "found 65535" in line
