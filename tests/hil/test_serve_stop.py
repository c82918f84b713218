"""``rtctl hil serve --duration D`` ends at a signal as it does without one: the duration's timer keeps nothing alive."""

import signal
import subprocess


def test_a_serve_with_a_duration_exits_at_sigterm_with_its_summary(rtctl_cmd):
    # a signal long before the duration: the serve stops, prints its summary and exits then, not
    # when the duration's timer would have fired (the timer was a non-daemon thread that outlived the stop)
    serve = subprocess.Popen([*rtctl_cmd, "hil", "serve", "--profile", "cp1h-cart", "--link", "modbus-tcp",
                              "--priority", "0", "--duration", "600"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = serve.stdout.readline()
        assert line.startswith("READY "), line + serve.stderr.read()
        serve.send_signal(signal.SIGTERM)
        out, err = serve.communicate(timeout=60)
    finally:
        if serve.poll() is None:
            serve.kill()
            serve.communicate()
    assert serve.returncode == 0, err
    assert any(row.startswith("SUMMARY ") for row in out.splitlines()), out + err
