"""A frozen runtime's drive goes safe while a second Modbus client polls it, when the drive supervises a life word.

Real processes on loopback, as tests/hil/test_drive_watchdogs.py: ``rtctl hil
serve`` and ``rtctl run``, the runtime frozen by SIGSTOP; beside them a second
client (an HMI or SCADA poller, pymodbus) reads the drive every 10 ms the
whole time.  A communication timeout alone is fed by that poller's requests and
never lapses; a life word (``heartbeat``: a register the runtime increments
every scan, which the drive checks for change) stops changing when the runtime
stops, whoever else polls.
"""

from __future__ import annotations

import threading
import time

from pymodbus.client import ModbusTcpClient

from rtctl.profile.loader import load_profile

from rtctl_hil.closed_loop import run_stalled
from tests.conftest import tolerant_copy


class Poller:
    """A second Modbus TCP client reading the drive's input registers every 10 ms, in a thread."""

    def __init__(self, url: str) -> None:
        host, port = url.split("//", 1)[1].split("?")[0].rsplit(":", 1)
        self.client = ModbusTcpClient(host, port=int(port), timeout=1)
        self.answers = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._poll, daemon=True)
        self._thread.start()

    def _poll(self) -> None:
        self.client.connect()
        while not self._stop.is_set():
            try:
                if not self.client.read_holding_registers(0, count=6).isError():
                    self.answers += 1
            except Exception:  # noqa: BLE001 - a poller rides out a busy server
                pass
            time.sleep(0.01)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5.0)
        self.client.close()


def _profile(tmp_path, life_word: bool) -> str:
    """cp1h-cart with the drive's 90 ms watchdog kept; with ``life_word`` the drive supervises register 14."""
    path = tolerant_copy("cp1h-cart", tmp_path, drive_watchdogs=True)
    text = open(path, encoding="utf-8").read()
    if life_word:   # register 14, next to the outputs 10-13 (one contiguous write block)
        marker = "      control_word: {address: 13, enable: 0x000F, disable: 0x0006}\n"
        assert text.count(marker) >= 1
        text = text.replace(marker, marker + "      heartbeat: 14\n", 1)
    open(path, "w", encoding="utf-8").write(text)
    return path


def _stall_with_poller(path: str):
    pollers: list[Poller] = []

    def beside(url: str):
        pollers.append(Poller(url))
        return pollers[-1].stop

    try:
        stall = run_stalled(path, "modbus-tcp", after=0.5, stop_for=0.5, duration=3.0, beside=beside)
    finally:
        for poller in pollers:
            poller.stop()
    return stall, pollers[0]


def test_a_frozen_runtime_goes_safe_while_a_second_client_polls_its_drive(tmp_path):
    path = _profile(tmp_path, life_word=True)
    assert load_profile(path).io.links["modbus-tcp"].heartbeat == 14
    stall, poller = _stall_with_poller(path)
    watchdog = stall.watchdog
    assert poller.answers > 20, "the second client was answered throughout"
    assert watchdog.get("trips") == 1, (watchdog, stall.run_stderr[-2000:])
    assert stall.stopped_at < watchdog["tripped_at"] < stall.continued_at, "safe while the runtime was frozen"
    assert watchdog["enables_after_trip"] == 0
    assert stall.returncode == 4 and "status word 0x" in stall.stats.get("fault", ""), stall.stats
