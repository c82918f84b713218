"""The disable at close is confirmed on every link: the run's last line says so, and a silent drive is a named warning.

Real processes on loopback (``rtctl hil serve`` and ``rtctl run``), each
shipped profile on its link with the watchdogs relaxed (tests/conftest.py:
tolerant_copy), so that this VM's host stalls do not end the run early.
"""

from __future__ import annotations

import pytest

from rtctl_hil.closed_loop import run_closed_loop
from rtctl_hil.faults import FaultPlan
from tests.conftest import tolerant_copy

LINKS = [("cp1h-cart", "modbus-tcp"), ("cp1h-cart", "modbus-rtu"), ("quanser-rip", "can"), ("gobilda-cart", "serial")]
IDS = [link for _, link in LINKS]


def _last_line(text: str) -> str:
    return text.strip().splitlines()[-1]


@pytest.mark.parametrize("name, link", LINKS, ids=IDS)
def test_the_drive_confirms_the_disable_and_is_left_disabled(name, link, tmp_path):
    loop = run_closed_loop(tolerant_copy(name, tmp_path), link, 1.0)
    last = _last_line(loop.run_stdout)
    assert last.startswith("disable: ") and "confirmed by the" in last and "NOT" not in last, \
        loop.run_stdout[-1500:] + loop.run_stderr[-1500:]
    assert loop.stats["disable"]["confirmed"] is True and loop.stats["disable"]["enabled"] is False
    assert loop.emulator["enabled"] is False, loop.emulator


@pytest.mark.parametrize("name, link", LINKS, ids=IDS)
def test_a_drive_silent_at_the_stop_is_the_warning_disable_not_confirmed_and_exit_4(name, link, tmp_path):
    # silent from the disable command on: the disable at close gets no answer (a fixed time before the
    # stop, on the emulator's clock, came after the stop in a loaded run: the runtime's clock starts earlier)
    loop = run_closed_loop(tolerant_copy(name, tmp_path), link, 1.0, FaultPlan(silent_at_disable=True))
    assert loop.returncode == 4, loop.run_stdout[-1500:] + loop.run_stderr[-1500:]
    assert loop.stats["disable"]["confirmed"] is False, loop.stats["disable"]
    warnings = [w for w in loop.stats["warnings"] if w.startswith("disable not confirmed: ")]
    assert len(warnings) == 1 and "NOT confirmed by the" in warnings[0], loop.stats["warnings"]
    assert "NOT confirmed" in _last_line(loop.run_stdout)
