"""``rtctl run`` keeps quanser-rip's gains across restarts: written through the real HMI server, killed mid-write.

Each run is a real ``rtctl run`` subprocess at 1 kHz on the simulated plant
(the profile with its watchdog relaxed for this shared VM), its HMI server on a
free loopback port, its retain file under a temporary ``RTCTL_STATE_DIR``.
"""

from __future__ import annotations

import os
import signal
import socket
import struct
import subprocess
import sys

from pymodbus.client import ModbusTcpClient

from rtctl.retain.file import PAUSE_VARIABLE, RetainFileError, read_record, temp_path
from tests.conftest import REPO, tolerant_copy
from tests.hmi.harness import wait_for
from tests.processes import housekeeping_pid

FLOAT32 = ModbusTcpClient.DATATYPE.FLOAT32
NAMES = ("k_arm", "k_pendulum", "k_arm_rate", "k_pendulum_rate", "voltage_limit")
SEED = (-6.21, 130.56, -4.22, 17.83)


class Runtime:
    """One ``rtctl run`` of the test profile; its stderr read line by line."""

    def __init__(self, tmp_path, *extra, pause: float | None = None) -> None:
        env = dict(os.environ, RTCTL_STATE_DIR=str(tmp_path / "state"))
        env.pop(PAUSE_VARIABLE, None)
        if pause is not None:
            env[PAUSE_VARIABLE] = str(pause)
        self.process = subprocess.Popen(
            [sys.executable, "-m", "rtctl", "run", "--profile", tolerant_copy("quanser-rip", tmp_path),
             "--override", str(_override(tmp_path)), "--no-status", "--no-rt", "--duration", "60", *extra],
            cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.err: list[str] = []

    def port(self) -> int:
        """The HMI server's port, from the line ``rtctl run`` prints once it listens."""
        for line in self.process.stdout:
            if line.startswith("hmi: Modbus TCP server on 127.0.0.1:"):
                return int(line.split("127.0.0.1:")[1].split()[0])
        raise AssertionError("no HMI server line: " + self.process.stderr.read())

    def wait_line(self, prefix: str) -> str:
        """The next stderr line that starts with ``prefix``."""
        for line in self.process.stderr:
            self.err.append(line)
            if line.startswith(prefix):
                return line.rstrip("\n")
        raise AssertionError(f"no stderr line {prefix!r}: {''.join(self.err)}")

    def finish(self, signum=signal.SIGTERM) -> tuple[str, str]:
        self.process.send_signal(signum)
        out, err = self.process.communicate(timeout=60)
        self.err.append(err)
        return out, "".join(self.err)

    def __enter__(self) -> Runtime:
        return self

    def __exit__(self, *exc) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.communicate(timeout=30)


def _override(tmp_path):
    path = tmp_path / "retain-override.yaml"
    path.write_text("hmi:\n  port: 0\nretain:\n  names: [" + ", ".join(NAMES) + "]\n")
    return path


def _client(port: int) -> ModbusTcpClient:
    client = ModbusTcpClient("127.0.0.1", port=port, timeout=5, retries=0)
    assert client.connect()
    wait_for(lambda: client.read_input_registers(0, count=1).registers == [1], 20.0, "state active (1)")
    return client


def _words(gains) -> list[int]:
    return [w for g in gains for w in ModbusTcpClient.convert_to_registers(g, FLOAT32)]


def _complete(path) -> bool:
    try:
        read_record(path)
    except (FileNotFoundError, RetainFileError):
        return False
    return True


def _write_frame(address: int, words: list[int]) -> bytes:
    """A Modbus TCP write-multiple-registers (FC16) request, unit 1."""
    pdu = struct.pack(f">BHHB{len(words)}H", 16, address, len(words), 2 * len(words), *words)
    return struct.pack(">HHHB", 1, 0, len(pdu) + 1, 1) + pdu


def _gains(client) -> list[float]:
    return [client.convert_from_registers(client.read_holding_registers(100 + 2 * i, count=2).registers, FLOAT32)
            for i in range(4)]


def test_an_hmi_change_survives_a_restart_and_a_kill_during_the_write_keeps_the_previous_set(tmp_path):
    file = tmp_path / "state" / "quanser-rip.lqr.retain.json"
    first, second = (-6.0, 120.0, -4.0, 17.0), (-5.0, 110.0, -3.5, 15.0)
    # 1. the operator retunes the gain group over Modbus; the change is written at once, and again at the stop
    with Runtime(tmp_path) as run:
        assert run.wait_line("retain: ") == f"retain: no {file} yet: starting from the profile's values"
        client = _client(run.port())
        try:
            assert not client.write_registers(100, _words(first)).isError()
        finally:
            client.close()
        assert run.wait_line("retain: wrote").startswith(f"retain: wrote 5 values to {file} (online change, cycle ")
        _, err = run.finish()
    assert run.process.returncode == 0, err
    assert f"retain: wrote 5 values to {file} (stopped, cycle " in err
    assert [read_record(file)["values"][n] for n in NAMES] == [*first, 18.0]
    complete = file.read_bytes()

    # 2. the next start restores them; a second change is killed (SIGKILL) between the temp file and the rename
    #    (the housekeeping process writes it, the HMI bridge's: both processes of the run are killed)
    with Runtime(tmp_path, pause=120) as run:
        line = run.wait_line("retain: ")
        assert line.startswith(f"retain: restored 5 values from {file} (written ") and line.endswith(
            "stopped): k_arm=-6.0, k_pendulum=120.0, k_arm_rate=-4.0, k_pendulum_rate=17.0, voltage_limit=18.0"), line
        port = run.port()
        _client(port).close()                                  # the runtime is active
        with socket.create_connection(("127.0.0.1", port), timeout=5) as connection:
            connection.sendall(_write_frame(100, _words(second)))   # answered after the retain write: not waited for
            assert run.wait_line("rtctl hmi: applied").endswith("k_pendulum_rate 17 -> 15")
        temp = temp_path(file)
        wait_for(lambda: _complete(temp), 30.0, "the write's complete temp file")   # fsynced; the writer pauses
        in_flight = [read_record(temp)["values"][n] for n in NAMES]
        os.kill(housekeeping_pid(run.process.pid), signal.SIGKILL)
        _, err = run.finish(signal.SIGKILL)
    assert in_flight == [*second, 18.0], err
    assert run.process.returncode == -signal.SIGKILL
    assert file.read_bytes() == complete                   # the previous complete set, untouched

    # 3. the start after the kill restores that previous set, removes the dead write's temp file, and runs with it
    with Runtime(tmp_path) as run:
        line = run.wait_line("retain: ")
        assert "k_arm=-6.0, k_pendulum=120.0, k_arm_rate=-4.0, k_pendulum_rate=17.0" in line, line
        assert line.endswith(f"; removed {temp.name}, an incomplete write of an interrupted run"), line
        client = _client(run.port())
        try:
            assert _gains(client) == list(first)           # float32 words of the restored gains
        finally:
            client.close()
        _, err = run.finish()
    assert run.process.returncode == 0, err
    assert not temp.exists() and not list(file.parent.glob("*.bad-*"))


def test_no_retain_neither_reads_nor_writes_the_file(tmp_path):
    file = tmp_path / "state" / "quanser-rip.lqr.retain.json"
    with Runtime(tmp_path, "--no-hmi", "--duration", "0.3") as run:
        _, err = run.finish(0)
    assert f"retain: wrote 5 values to {file} (stopped" in err, err
    written = file.read_bytes()
    with Runtime(tmp_path, "--no-hmi", "--duration", "0.3", "--no-retain") as run:
        _, err = run.finish(0)
    assert run.process.returncode == 0, err
    assert [line for line in err.splitlines() if line.startswith("retain:")] == [
        f"retain: --no-retain: {file} is neither read nor written"]
    assert file.read_bytes() == written


def test_a_name_the_running_program_lacks_is_one_line_and_exit_2(tmp_path):
    with Runtime(tmp_path, "--controller", "stand-in") as run:
        out, err = run.process.communicate(timeout=60)
    assert run.process.returncode == 2, err
    assert err.splitlines() == [f"rtctl run: error: {tolerant_copy('quanser-rip', tmp_path)}: retain.names[0]: expected "
                                "an online parameter (none) or a block state (none) of state-feedback, found 'k_arm'"]
    assert not (tmp_path / "state").exists()                 # nothing started, nothing written
