"""CAN over socketcand: URL and handshake errors are one line with the right exit code, and the stream is a stream.

The emulated daemon (``rtctl_hil.socketcand_server``) on 127.0.0.1 with
quanser-rip's drive behind it; ``rtctl run`` as a process for the exit codes.
"""

from __future__ import annotations

import dataclasses
import socket
import subprocess
import sys
import threading

import can
import pytest

from rtctl.errors import ConfigError, TransportError
from rtctl.profile.loader import load_profile
from rtctl.scan.runtime import build_transport
from rtctl.transports.base import Status
from rtctl.transports.socketcand import SocketcandBus, SocketcandRefused

from rtctl_hil.loopback import LoopbackDevice

PROFILE = "quanser-rip"


@pytest.fixture
def device():
    made = LoopbackDevice(load_profile(PROFILE), "can")
    yield made
    made.stop()


def _server(device):
    return next(part for part in device._parts if type(part).__name__ == "SocketcandServer")


def _run(url: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rtctl", "run", "--profile", PROFILE, "--duration", "0.2",
                           "--no-status", "--no-hmi", "--io", url], capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("url, says", [
    ("can://socketcand/127.0.0.1:abc/can0", "port must be a number 1-65535"),
    ("can://socketcand/127.0.0.1:0/can0", "port must be a number 1-65535"),
    ("can://socketcand/127.0.0.1:70000/can0", "port must be a number 1-65535"),
    ("can://socketcand/:29536/can0", "expected a host"),
    ("can://socketcand/127.0.0.1/can0", "expected can://socketcand/HOST:PORT/CHANNEL"),
    ("can://nosuchbus/can0", "unknown CAN interface 'nosuchbus'"),
])
def test_a_bad_can_url_is_one_line_and_exit_2(url, says):
    with pytest.raises(ConfigError, match=says):
        build_transport(load_profile(PROFILE), url)
    run = _run(url)
    assert run.returncode == 2, run.stderr
    assert run.stderr.count("\n") == 1 and "Traceback" not in run.stderr and says in run.stderr, run.stderr


@pytest.mark.parametrize("port", [0, 65536, -1])
@pytest.mark.parametrize("where", ["profile", "url", "query"])
def test_socketcand_ports_outside_1_65535_fail_validate_wherever_they_are_given(tmp_path, port, where):
    """docs/bad-input.md: ports 0, 65536 and -1 are refused, whether in io.links.can, the URL or ?port=."""
    import yaml

    from tests import fuzzing

    data = fuzzing.profile_data(PROFILE)
    data["io"]["links"]["can"].update(interface="socketcand", **({"port": port} if where == "profile" else {}))
    data["io"]["backend"] = "can"
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(data))
    url = {"profile": [], "url": ["--io", f"can://socketcand/127.0.0.1:{port}/can0"],
           "query": ["--io", f"can://socketcand/127.0.0.1:29536/can0?port={port}"]}[where]
    outcome = fuzzing.call(["validate", str(path), *url])
    assert outcome.crash is None and outcome.code == 2 and outcome.err.count("\n") == 1, outcome.err
    assert ("port" in outcome.err and str(port) in outcome.err), outcome.err


def test_a_bus_name_the_daemon_refuses_is_one_line_and_exit_3(device):
    url = device.url.rsplit("/", 1)[0] + "/nosuchbus"
    with pytest.raises(TransportError, match="< error could not open bus >"):
        build_transport(load_profile(PROFILE), url).open()
    run = _run(url)
    assert run.returncode == 3, run.stderr
    assert run.stderr.count("\n") == 1 and "Traceback" not in run.stderr, run.stderr
    assert "answered < open nosuchbus > with '< error could not open bus >'" in run.stderr, run.stderr


def test_nothing_listening_is_one_line_and_exit_3():
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    run = _run(f"can://socketcand/127.0.0.1:{port}/can0")
    assert run.returncode == 3 and run.stderr.count("\n") == 1 and "Traceback" not in run.stderr, run.stderr


def test_a_frame_in_the_same_segment_as_ok_is_kept_as_a_frame(device):
    _server(device).frame_with_ok = True
    host, port = device.url.split("/")[3].split(":")
    bus = SocketcandBus(device.params.channel, host, int(port))
    try:
        message = bus.recv(2.0)
        assert message is not None and message.arbitration_id == 0x7E5 and bytes(message.data) == b"\x00"
    finally:
        bus.shutdown()
    # python-can's own client refuses the same handshake, which is why rtctl has its own
    with pytest.raises(can.CanError, match="Expected '< ok >'"):
        can.Bus(interface="socketcand", channel=device.params.channel, host=host, port=int(port)).shutdown()
    # and the whole link runs over it (a 100 ms scan: a roomy budget on a shared VM)
    profile = load_profile(PROFILE)
    profile = dataclasses.replace(profile, scan=dataclasses.replace(profile.scan, period=0.1))
    transport = build_transport(profile, device.url)
    with transport:
        assert transport.read(0.0, [0.0] * len(transport.input_names)) == Status.OK


def test_the_emulated_daemon_answers_echo(device):
    host, port = device.url.split("/")[3].split(":")
    with socket.create_connection((host, int(port)), timeout=5) as connection:
        assert connection.recv(64) == b"< hi >"
        connection.sendall(f"< open {device.params.channel} >".encode())
        assert connection.recv(64) == b"< ok >"
        connection.sendall(b"< rawmode >")
        assert connection.recv(64) == b"< ok >"
        connection.sendall(b"< echo >")
        assert connection.recv(64) == b"< echo >"


def test_a_refused_handshake_names_the_reply():
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen(1)
        port = listener.getsockname()[1]

        def greet_wrongly():
            daemon, _ = listener.accept()
            with daemon:
                daemon.sendall(b"< hello >")
                daemon.recv(64)   # until the client gives up and closes

        thread = threading.Thread(target=greet_wrongly, daemon=True)
        thread.start()
        with pytest.raises(SocketcandRefused, match="the greeting with '< hello >'"):
            SocketcandBus("can0", "127.0.0.1", port, timeout=5.0)
        thread.join(5.0)
