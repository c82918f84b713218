"""cp1h-cart's cart_SV with ``on_large_step: ramp`` over Modbus: the read-back is the present ramped value.

A 100 mm write (max_step 50 mm) is applied as a ramp at 50 mm/s: the audit
line says "ramping from A to B at R/s", holding register 110 reads the set
point the program has now (not the target) and reaches the target's word
when the ramp ends.  Wall clock, loopback.
"""

from __future__ import annotations

import dataclasses
import io

from pymodbus.client import ModbusTcpClient

from rtctl.hmi.server import HmiServer
from rtctl.profile.loader import load_profile
from rtctl.scan.runtime import build_program
from tests.conftest import REPO
from tests.hmi.harness import Run, wait_for

#: the cart PID(190)'s SV word of 0 mm and of +100 mm (0..65535 over -250..250 mm)
CENTRE, PLUS_100 = 32768, round(0.35 / (0.5 / 65535))


def test_a_ramped_write_reads_back_the_present_value_and_is_audited_as_a_ramp(write_profile):
    text = (REPO / "firmware_profiles" / "cp1h-cart.yaml").read_text()
    assert "max_step: 50 mm, within" in text
    path = write_profile(text.replace("max_step: 50 mm, within", "max_step: 50 mm, on_large_step: ramp, within", 1))
    profile = load_profile(str(path))
    profile = dataclasses.replace(profile, hmi=dataclasses.replace(profile.hmi, port=0))
    server = HmiServer(profile.hmi, where="cp1h-cart", controller="plc-flow")
    server.audit = audit = io.StringIO()
    with Run([server], profile=profile, program=build_program(profile, None)) as run:
        client = ModbusTcpClient("127.0.0.1", port=server.port, timeout=5)
        assert client.connect()
        try:
            assert not client.write_register(110, PLUS_100).isError()
            line = next(x for x in audit.getvalue().splitlines() if "applied" in x)
            assert "setpoint.cart 3.81476e-06 -> 0.0999962" in line and line.endswith(
                "; cart_SV: ramping from 3.81476e-06 to 0.0999962 m at 0.05 m/s"), line
            first = client.read_holding_registers(110, count=1).registers[0]
            assert CENTRE <= first < PLUS_100                       # the present value, not the target
            assert run.program.pids[1].words.set_value < PLUS_100
            wait_for(lambda: client.read_holding_registers(110, count=1).registers[0] == PLUS_100, 30.0,
                     "the ramp to reach the target")
        finally:
            client.close()
