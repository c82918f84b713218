"""cp1h-cart's set points over Modbus: the word range is not the machine's (issue 24, item 1).

HR 100 (angle_SV) and HR 110 (cart_SV) are the PID(190) SV words, 0..65535
over -180..180 deg and -250..250 mm.  Writing 0 or 65535 used to be applied
(the pendulum fell and the cart ran into its end stop); now the profile's safe
range refuses them at the HMI, and a step larger than ``max_step`` is refused
when the scan would apply it.  Run on the simulated clock.
"""

from __future__ import annotations

import dataclasses
import math

import pytest
from pymodbus.client import ModbusTcpClient

import rtctl.testing
from rtctl.errors import ConfigError
from rtctl.hmi.register_map import WriteRefused
from rtctl.hmi.server import HmiServer
from rtctl.profile.loader import load_profile
from rtctl.scan.runtime import build_program
from tests.hmi.harness import Run, wait_for

#: the PID(190) SV word of 0 deg / 0 mm (mid-scale of the 16-bit PV)
CENTRE = 32768


def _angle_word(degrees: float) -> int:
    return round((math.radians(degrees) + math.pi) / (2 * math.pi / 65535))


def _cart_word(metres: float) -> int:
    return round((metres + 0.25) / (0.5 / 65535))


def _cp1h_cart():
    profile = load_profile("cp1h-cart")
    hmi = dataclasses.replace(profile.hmi, port=0)
    return dataclasses.replace(profile, hmi=hmi), HmiServer(hmi, where="cp1h-cart", controller="plc-flow")


def test_angle_sv_words_0_and_65535_are_refused_at_the_hmi_and_counted():
    profile, server = _cp1h_cart()
    with Run([server], simulated=True, profile=profile, program=build_program(profile, None)) as run:
        client = ModbusTcpClient("127.0.0.1", port=server.port, timeout=5)
        assert client.connect()
        try:
            for word in (0, 65535):
                answer = client.write_register(100, word)
                assert answer.isError() and answer.exception_code == 3, word
            assert run.program.pids[0].words.set_value == CENTRE
            wait_for(lambda: server.figures()["refused_by_code"].get("3") == 2, 10.0, "the two refusals counted")
            for word in (0, 65535):   # cart_SV: the end stops
                assert client.write_register(110, word).exception_code == 3
            assert run.program.pids[1].words.set_value == CENTRE
        finally:
            client.close()


def test_a_set_point_inside_the_range_applies_and_a_step_past_max_step_is_refused():
    profile, server = _cp1h_cart()
    with Run([server], simulated=True, profile=profile, program=build_program(profile, None)) as run:
        client = ModbusTcpClient("127.0.0.1", port=server.port, timeout=5)
        assert client.connect()
        try:
            assert not client.write_register(100, _angle_word(0.04)).isError()
            assert run.program.pids[0].words.set_value == _angle_word(0.04)
            assert not client.write_register(110, _cart_word(0.04)).isError()      # +40 mm
            assert run.program.pids[1].words.set_value == _cart_word(0.04)
            step = client.write_register(110, _cart_word(-0.04))   # 80 mm: max_step is 50 mm
            assert step.isError() and step.exception_code == 3
            assert run.program.pids[1].words.set_value == _cart_word(0.04)
            assert "max_step" in server.refusals[-1].reason
        finally:
            client.close()


def test_the_dashboards_check_refuses_the_same_values_by_name():
    profile, server = _cp1h_cart()
    for name, value in (("angle_SV", -math.pi), ("angle_SV", math.radians(1.0)), ("cart_SV", 0.25)):
        with pytest.raises(WriteRefused) as info:
            server.map.decode_values({name: value})
        assert info.value.code == 3 and name in info.value.reason
    assert server.map.decode_values({"cart_SV": 0.05}) == (("setpoint.cart", pytest.approx(0.05, abs=4e-6)),)


def test_max_step_holds_for_every_writer_of_the_mailbox():
    with rtctl.testing.session("cp1h-cart") as s:
        s.set_parameters(**{"setpoint.cart": 0.05})
        with pytest.raises(ConfigError, match=r"cart_SV: a step of \+0\.05.* larger than its max_step 0\.05 m"):
            s.set_parameters(**{"setpoint.cart": 0.1000001})
        assert s.parameters()["setpoint.cart"] == pytest.approx(0.05, abs=4e-6)
