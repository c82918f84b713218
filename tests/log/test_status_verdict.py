"""What a person watches: the profile's live-status figures, the end-of-run verdict, the figure beside a log."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from rtctl.errors import ConfigError
from rtctl.log.plots import png_size
from rtctl.log.status import LiveStatus, StatusFigures
from rtctl.log.verdict import BalanceVerdict
from rtctl.profile.loader import load_profile
from rtctl.profile.schema import BalanceWatch
from rtctl.scan.runtime import build_executor, build_program
from rtctl.transports.sim import SimTransport
from tests.conftest import REPO


def _ran(name: str, controller: str | None, duration: float):
    """The real executor on the simulated clock, after ``duration`` s: (profile, executor, program)."""
    profile = load_profile(name)
    program = build_program(profile, controller)
    transport = SimTransport(profile)
    executor = build_executor(profile, program, transport, simulated=True, duration_s=duration)
    with transport:
        executor.run()
    return profile, executor, program


def test_cp1h_cart_status_shows_region_degrees_millimetres_and_signed_pulse_frequency():
    profile, executor, program = _ran("cp1h-cart", "plc-flow", 1.0)
    image = executor.image
    shown = StatusFigures(profile.status, profile, image, program).values()
    assert list(shown) == ["region", "θ", "x", "f", "ω0"]
    assert shown["ω0"] == pytest.approx(program.trace[program.trace_names.index("omega0")])   # rad/s
    assert shown["region"] == ("pendulum", "inverted")[int(program.trace[program.trace_names.index("region")])]
    assert shown["θ"] == pytest.approx(math.degrees(image.inputs[image.input_index("pendulum_angle")]))
    assert shown["x"] == pytest.approx(1e3 * image.inputs[image.input_index("cart_position")])
    frequency = image.outputs[image.output_index("pulse_frequency")]
    toward_minus_x = image.outputs[image.output_index("direction")] >= 0.5
    assert shown["f"] == pytest.approx(-frequency if toward_minus_x else frequency)
    line = LiveStatus(executor, program, None, figures=StatusFigures(profile.status, profile, image, program)).line()
    assert f"region={shown['region']}" in line and " deg" in line and " mm" in line and " Hz" in line


def test_a_trace_the_running_program_lacks_is_left_out():
    profile, executor, program = _ran("cp1h-cart", "lqr-reference", 0.1)
    shown = StatusFigures(profile.status, profile, executor.image, program).values()
    assert "region" not in shown and {"θ", "x", "f"} <= set(shown)


def test_quanser_rip_status_shows_the_angle_from_upright_wrapped():
    profile, executor, program = _ran("quanser-rip", None, 0.5)
    image = executor.image
    shown = StatusFigures(profile.status, profile, image, program).values()
    measured = image.inputs[image.input_index("pendulum_angle")]  # 0 hanging, pi upright
    assert measured == pytest.approx(math.pi, abs=0.1)
    assert shown["θ"] == pytest.approx(math.degrees(measured - math.pi))
    assert shown["mode"] == "balance"


@pytest.mark.parametrize("field, needle", [
    ('{source: "input:pendulum_angle", display_unit: mm}', "status[0].display_unit: expected a unit of rad"),
    ('{source: "input:pendulum_anlge"}', "status[0].source: expected input:NAME or output:NAME"),
])
def test_status_fields_are_checked_when_the_profile_loads(tmp_path, field, needle):
    text = (REPO / "firmware_profiles" / "cp1h-cart.yaml").read_text()
    start = text.index("\nstatus:\n")
    end = text.index("\nbalance:")
    path = tmp_path / "bad.yaml"
    path.write_text(text[:start] + f"\nstatus:\n  - {field}" + text[end:])
    with pytest.raises(ConfigError, match=r"bad\.yaml:\d+: " + needle.replace("[", r"\[").replace("]", r"\]")):
        load_profile(str(path))


def _verdict(samples, upright=0.0, fault=None):
    verdict = BalanceVerdict(BalanceWatch(angle="a", upright=upright, region=math.radians(30), position="x"),
                             period=0.01)
    for t, angle, x in samples:
        verdict.update(t, math.radians(angle), x)
    verdict.fault = fault
    return verdict.result(), verdict.text()


def test_verdict_catch_balance_fall_and_never():
    # swings through the region once (a pass, not yet the catch), then is caught at 2.0 s and stays
    samples = [(0.0, 180, 0.0), (0.5, 20, 0.05), (0.6, 40, 0.06), (2.0, 25, 0.01), (3.0, 2, -0.08), (4.0, 1, 0.02)]
    result, text = _verdict(samples)
    assert result["outcome"] == "balanced" and result["last_catch_s"] == 2.0 and result["falls"] == 0
    assert result["balanced_s"] == pytest.approx(2.01)
    assert result["max_angle_rad"] == pytest.approx(math.radians(25)) and result["max_position"] == 0.08
    assert text.startswith("balanced for 2.01 s (caught at 2.00 s") and "|x| 80.0 mm" in text
    # the peaks from 2 s after the catch: what the balancing holds, not the region's edge it came in at
    assert result["settled_angle_rad"] == pytest.approx(math.radians(1)) and result["settled_position"] == 0.02
    assert "; from 2 s after it: largest |θ| 1.00°, |x| 20.0 mm" in text
    assert _verdict(samples[:-1])[0]["settled_angle_rad"] is None and "after it" not in _verdict(samples[:-1])[1]
    result, text = _verdict(samples + [(5.0, 35, 0.3)])
    assert result["outcome"] == "fell" and result["fell_at_s"] == 5.0 and result["balanced_s"] == 3.0
    assert text.startswith("fell at 5.00 s after balancing 3.00 s")
    result, text = _verdict([(0.0, 180, 0.0), (1.0, 90, 0.0)])
    assert result["outcome"] == "never balanced" and "closest 90.0°" in text
    # upright at pi, a reading unwrapped by whole turns, and a fault while upright
    result, text = _verdict([(0.0, 180 + 3 - 720, 0.0), (1.0, 181, 0.0)], upright=math.pi, fault="travel limit")
    assert result["outcome"] == "fault" and result["max_angle_rad"] == pytest.approx(math.radians(3))
    assert "stopped by a fault at 1.00 s" in text and "travel limit" in text


def _rtctl(*args, env=None, timeout=120):
    return subprocess.run([sys.executable, "-m", "rtctl", *args], cwd=REPO, capture_output=True, text=True,
                          timeout=timeout, env=env)


def test_run_prints_the_verdict_writes_it_to_json_and_draws_the_log(tmp_path):
    log, stats = tmp_path / "run.csv", tmp_path / "stats.json"
    result = _rtctl("run", "--profile", "quanser-rip", "--fast", "--duration", "2", "--log", str(log),
                    "--stats-json", str(stats))
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert any(line.startswith("verdict: balanced for 2.00 s (caught at 0.00 s") for line in lines)
    verdict = json.loads(stats.read_text())["verdict"]
    assert verdict["outcome"] == "balanced" and verdict["max_angle_rad"] < math.radians(5)
    figure = tmp_path / "run.png"
    assert f"figure: {figure}" in lines
    width, height = png_size(str(figure))
    assert width > 400 and height > 400


def test_without_matplotlib_the_run_says_how_to_get_the_figure(tmp_path):
    blocker = tmp_path / "blocked" / "matplotlib"
    blocker.mkdir(parents=True)
    (blocker / "__init__.py").write_text("raise ImportError('matplotlib is blocked for this test')\n")
    import os

    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(blocker.parent), str(REPO)]))
    log = tmp_path / "run.rlog"
    result = _rtctl("run", "--profile", "gobilda-cart", "--fast", "--duration", "0.5", "--log", str(log), env=env)
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr + result.stdout
    assert (f"figure: not drawn, matplotlib is not installed: pip install 'rtctl[plot]', then rtctl report {log}"
            in result.stdout.splitlines())
    assert not (tmp_path / "run.png").exists()


def test_sim_prints_a_verdict_per_run(tmp_path):
    out = tmp_path / "sim.json"
    result = _rtctl("sim", "--profile", "quanser-rip", "--experiment", "1", "--controller", "lqr", "--duration", "1",
                    "--json", str(out))
    assert result.returncode == 0, result.stderr
    assert "verdict lqr: balanced for 1.00 s" in result.stdout
    assert json.loads(out.read_text())["1"]["verdicts"]["lqr"]["outcome"] == "balanced"
