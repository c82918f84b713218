"""``rtctl hil serve`` / ``rtctl hil test`` bad arguments: one line, exit 2, before any emulator or process starts.

In this process, with the start stubbed (:func:`tests.fuzzing.hil_not_started`): an argument list that
reached the start was not refused first.
"""

from __future__ import annotations

import pytest

from tests import fuzzing

SERVE = ["hil", "serve", "--profile", "cp1h-cart", "--link", "modbus-tcp", "--priority", "0"]
TEST = ["hil", "test", "--profile", "cp1h-cart", "--link", "modbus-tcp", "--duration", "0.5"]


def _refused(argv: list[str], message: str) -> None:
    with fuzzing.hil_not_started() as started:
        outcome = fuzzing.call(argv)
    assert outcome.crash is None, f"{type(outcome.crash).__name__}: {outcome.crash}"
    assert not started, "the emulator would have started"
    assert outcome.code == 2 and outcome.err.count("\n") == 1 and message in outcome.err, outcome.err
    assert "Traceback" not in outcome.err and outcome.out == ""


@pytest.mark.parametrize("flag, value, message", [
    ("--port", "65536", "argument --port: expected a whole number 0-65535, found '65536'"),
    ("--port", "-1", "argument --port: expected a whole number 0-65535, found '-1'"),
    ("--host", "no.such.host.invalid", "argument --host: expected an IPv4 loopback address"),
    ("--host", "", "argument --host: expected an IPv4 loopback address"),
    ("--host", "0.0.0.0", "argument --host: expected an IPv4 loopback address"),
    ("--host", "::1", "IPv6 is not served"),
    ("--cpu", "99", "argument --cpu: expected a CPU this process may run on"),
    ("--cpu", "-1", "argument --cpu: expected a CPU this process may run on"),
    ("--oversample", "nan", "argument --oversample: expected a finite number >= 1, found 'nan'"),
    ("--record", "/proc/x.npz", "--record /proc/x.npz: not writable"),
    ("--drop", "2", "argument --drop: expected a finite number >= 0 and <= 1, found '2'"),
    ("--drop", "nan", "argument --drop: expected a finite number >= 0 and <= 1"),
    ("--corrupt", "-0.5", "argument --corrupt: expected a finite number >= 0 and <= 1"),
    ("--corrupt", "nan", "argument --corrupt: expected a finite number >= 0 and <= 1"),
    ("--latency", "-1", "argument --latency: expected a finite number >= 0, found '-1'"),
    ("--latency", "nan", "argument --latency: expected a finite number >= 0"),
    ("--late-by", "-0.1", "argument --late-by: expected a finite number >= 0"),
    ("--late-every", "-3", "argument --late-every: expected a whole number >= 0"),
    ("--freeze-at", "nan", "argument --freeze-at: expected a finite number >= 0"),
    ("--freeze-at", "inf", "argument --freeze-at: expected a finite number >= 0"),
    ("--disconnect-at", "-1", "argument --disconnect-at: expected a finite number >= 0"),
    ("--disconnect-for", "-1", "argument --disconnect-for: expected a finite number >= 0 (or inf)"),
    ("--disconnect-for", "nan", "argument --disconnect-for: expected a finite number >= 0 (or inf)"),
    ("--silent-at", "-1", "argument --silent-at: expected a finite number >= 0"),
    ("--silent-for", "nan", "argument --silent-for: expected a finite number >= 0 (or inf)"),
])
def test_bad_serve_arguments_are_refused_before_the_emulator_starts(flag, value, message):
    _refused(SERVE + [flag, value], message)


@pytest.mark.parametrize("flag, value, message", [
    ("--json", "/proc/x.json", "--json /proc/x.json: not writable"),
    ("--oversample", "0", "argument --oversample: expected a finite number >= 1, found '0'"),
    ("--drop", "2", "argument --drop: expected a finite number >= 0 and <= 1, found '2'"),
    ("--cpu", "99", "argument --cpu: expected a CPU this process may run on"),
    ("--tolerance", "-1", "argument --tolerance: expected a finite number >= 0, found '-1'"),
    ("--tolerance", "nan", "argument --tolerance: expected a finite number >= 0"),
    ("--late-by", "nan", "argument --late-by: expected a finite number >= 0"),
    ("--silent-for", "-2", "argument --silent-for: expected a finite number >= 0 (or inf)"),
])
def test_bad_test_arguments_are_refused_before_anything_starts(flag, value, message):
    _refused(TEST + [flag, value], message)


@pytest.mark.parametrize("argv", [
    SERVE + ["--host", "localhost", "--port", "0", "--cpu", "0", "--disconnect-at", "1", "--disconnect-for", "inf",
             "--silent-at", "2 s", "--silent-for", "500 ms", "--drop", "0.1", "--corrupt", "1", "--latency", "0"],
    SERVE + ["--host", "127.0.0.2", "--port", "65535", "--oversample", "4", "--freeze-at", "0"],
    TEST + ["--tolerance", "0.01", "--oversample", "1", "--late-every", "5", "--late-by", "2 ms"],
])
def test_good_arguments_reach_the_start_with_their_values(argv):
    import math

    with fuzzing.hil_not_started() as started:
        outcome = fuzzing.call(argv)
    assert outcome.code == 0 and outcome.crash is None and len(started) == 1, outcome.err
    args = started[0]
    if "--disconnect-for" in argv:
        assert args.disconnect_for == math.inf and args.silent_at == 2.0 and args.silent_for == 0.5
    if "--late-by" in argv:
        assert args.late_by == 0.002 and args.late_every == 5 and args.tolerance == 0.01


@pytest.mark.parametrize("link", ["modbus-tcp", "can"])
def test_a_port_another_server_listens_on_is_one_line_and_exit_3_before_the_emulator_starts(link):
    import socket

    with socket.socket() as other:
        other.bind(("127.0.0.1", 0))
        other.listen(1)
        port = other.getsockname()[1]
        with fuzzing.hil_not_started() as started:
            outcome = fuzzing.call(["hil", "serve", "--profile", "quanser-rip", "--link", link, "--priority", "0",
                                    "--port", str(port)])
    assert outcome.crash is None and not started, outcome.err
    assert outcome.code == 3 and outcome.err.count("\n") == 1, outcome.err
    assert f"--port {port}: cannot listen there (Address already in use)" in outcome.err
