"""cp1h-cart's shipped hmi section against the default flow, with the real executor and a pymodbus client."""

from __future__ import annotations

import argparse
import dataclasses
import json

from pymodbus.client import ModbusTcpClient

from rtctl.commands import hmi as hmi_command
from rtctl.hmi.server import HmiServer
from rtctl.profile.loader import load_profile
from rtctl.scan.runtime import build_program
from tests.hmi.harness import Run, wait_for


def test_rtctl_hmi_map_prints_the_pid190_words_of_both_blocks_and_the_swing_up(capsys):
    args = argparse.Namespace(profile="cp1h-cart", json=True, hmi_command="map")
    assert hmi_command.main(args) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)["registers"]}
    for block, base in (("angle", 100), ("cart", 110)):
        assert [rows[f"{block}_{w}"]["address"] for w in ("SV", "P", "Tik", "Tdk", "period")] == list(
            range(base, base + 5))
    assert {rows[n]["table"] for n in ("region", "pendulum_angle", "cart_position", "pulse_frequency")} == {"input"}
    assert "swing_gain" in rows and "state" in rows and "fault" in rows and "cycle" in rows


def test_an_operator_reads_the_region_and_writes_a_pid190_block():
    profile = load_profile("cp1h-cart")
    hmi = dataclasses.replace(profile.hmi, port=0)
    profile = dataclasses.replace(profile, hmi=hmi)
    server = HmiServer(hmi, where="cp1h-cart")
    with Run([server], profile=profile, program=build_program(profile, None)) as run:
        client = ModbusTcpClient("127.0.0.1", port=server.port, timeout=5)
        assert client.connect()
        try:
            wait_for(lambda: client.read_input_registers(2, count=2).registers != [0, 0], what="cycles")
            assert client.read_holding_registers(101, count=3).registers == [258, 13, 0]
            assert client.read_input_registers(4, count=1).registers[0] in (0, 1)  # region
            bad = client.write_registers(111, [1022, 9000, 0])  # Tik 9000: PID(190) refuses
            assert bad.isError() and bad.exception_code == 3
            assert not client.write_registers(111, [1100, 150, 0]).isError()
            words = run.program.pids[1].words
            assert (words.proportional_band, words.integral_constant) == (1100, 150)
        finally:
            client.close()
