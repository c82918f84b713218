"""The disable's status read-back behind a slow drive: a fresh word or "not read back", never a stale one."""

from __future__ import annotations

import time

import pytest
from pyModbusTCP.server import ModbusServer

from rtctl.profile.loader import load_profile
from rtctl.scan.runtime import build_transport
from rtctl.transports.base import Status

from rtctl_hil.modbus_server import free_port

#: cp1h-cart's map: counts, angle, end stop, status word (enabled), counter
INPUT_WORDS = [0x2345, 0x0001, 2048, 0, 0x0027, 7]
STATUS_ADDRESS, DISABLED = 4, 0x0021


@pytest.mark.parametrize("status_after, enabled, said", [
    (1.05, False, "status word 0x0021: disabled"),           # queued behind the retries: read within its own 1 s
    (5.0, None, "status word not read back within 1 s"),     # never within it: said so, not the stale 0x0027
])
def test_the_disables_read_back_behind_a_backlog_is_a_fresh_word_or_said_missing(status_after, enabled, said):
    # a drive with a backlog: the disable is answered 0.85 s after the first try, the status read status_after s
    # after it, past the write's own 1 s; the drive has applied the disable by then (its status word says disabled)
    host, port = "127.0.0.1", free_port("127.0.0.1")
    server = ModbusServer(host=host, port=port, no_block=True)
    server.start()
    try:
        server.data_bank.set_holding_registers(0, INPUT_WORDS)
        transport = build_transport(load_profile("cp1h-cart"), f"modbus-tcp://{host}:{port}")
        raw = [0.0] * 3
        with transport:
            transport.start_exchange()
            assert transport.read(0.0, raw) == Status.OK   # the cyclic exchange: status word 0x0027, enabled
            wire = transport._wire
            real, first = wire.transact, []

            def backlogged(device_id, pdu, timeout):
                now = time.monotonic()
                t0 = first[0] if first else first.append(now) or now
                ready = t0 + (0.85 if pdu[0] == 16 else status_after)
                if now + timeout < ready:
                    time.sleep(timeout)
                    return Status.TIMEOUT, None
                time.sleep(max(0.0, ready - now))
                status, reply = real(device_id, pdu, timeout)
                if pdu[0] == 16:
                    server.data_bank.set_holding_registers(STATUS_ADDRESS, [DISABLED])
                return status, reply

            wire.transact = backlogged
    finally:
        server.stop()
    shutdown = transport.shutdown
    assert shutdown.confirmed and shutdown.enabled is enabled, shutdown.text
    assert said in shutdown.text and "says still enabled" not in shutdown.text, shutdown.text
