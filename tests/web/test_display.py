"""Trend signals shown as the profile's ``status:`` entries say: label, display unit, reference, wrap, names, sign."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
import time
import urllib.request

import numpy as np
import pytest

from rtctl.log.status import display_factor
from rtctl.log.status import shown as status_shown
from rtctl.profile.loader import load_profile
from rtctl.profile.schema import StatusField
from rtctl.web.display import display_of, shown, with_signs
from tests.hmi.harness import PROFILE
from tests.web.browser import free_port, wait_until_served


def _shown(values, display):
    """One signal's SI values as displayed, alone among the trend signals."""
    return shown(np.asarray(values, dtype=float)[:, None], with_signs([{"source": "-", **display}]))[0]


@pytest.fixture(scope="module")
def profile():
    base = load_profile(str(PROFILE))
    return dataclasses.replace(base, status=(
        StatusField(source="input:pendulum_angle", label="θ", display_unit="deg", reference=math.pi, wrap=True),
        StatusField(source="output:voltage", label="u", display_unit="mV"),
        StatusField(source="trace:gain", names=("low", "high")),
    ))


def test_an_angle_from_upright_in_degrees_wrapped(profile):
    display = display_of("input:pendulum_angle", "input", "pendulum_angle", "rad", profile)
    assert display["label"] == "θ" and display["unit"] == "deg" and display["from_status"]
    values = _shown([math.pi, 3.0, -3.1, 2 * math.pi], display)
    expected = [0.0, math.degrees(3.0 - math.pi), math.degrees(math.remainder(-3.1 - math.pi, 2 * math.pi)), 180.0]
    assert np.allclose(np.abs(values[:3]), np.abs(expected[:3])) and np.allclose(values[:3], expected[:3])
    assert abs(values[3]) == pytest.approx(180.0)         # ±180 is the same angle


def test_units_codes_and_signals_without_an_entry(profile):
    volts = display_of("output:voltage", "output", "voltage", "V", profile)
    assert volts["unit"] == "mV" and _shown([1.5], volts)[0] == pytest.approx(1500.0)
    codes = display_of("trace:gain", "trace", "gain", "1", profile)
    assert codes["names"] == ["low", "high"] and codes["unit"] == "" and _shown([1.0], codes)[0] == 1.0
    plain = display_of("input:arm_angle", "input", "arm_angle", "rad", profile)
    assert plain == {"label": "arm_angle", "unit": "rad", "factor": 1.0, "reference": 0.0, "wrap": False,
                     "names": [], "negative_when": None, "from_status": False}


def test_a_signed_value_is_negated_where_its_sign_signal_reads_one(profile):
    signed = dataclasses.replace(profile, status=(
        StatusField(source="output:voltage", label="u", display_unit="mV", negative_when="trace:gain"),))
    volts = {"source": "output:voltage", **display_of("output:voltage", "output", "voltage", "V", signed)}
    gain = {"source": "trace:gain", **display_of("trace:gain", "trace", "gain", "1", signed)}
    signals = with_signs([volts, gain])
    assert signals[0]["sign"] == 1 and signals[0]["label"] == "u" and signals[1]["sign"] is None
    columns = np.array([[1.5, 0.0], [1.5, 0.49], [1.5, 0.5], [2.0, 1.0]])
    assert list(shown(columns, signals)[0]) == pytest.approx([1500.0, 1500.0, -1500.0, -2000.0])
    alone = with_signs([volts])[0]                       # web.signals without the sign: unsigned, and says so
    assert alone["sign"] is None and "unsigned: web.signals leaves out trace:gain" in alone["label"]


def _get(url: str):
    with urllib.request.urlopen(url, timeout=10) as answer:
        return json.loads(answer.read())


def test_cp1h_carts_pulse_frequency_is_signed_in_the_trends_as_on_the_status_line(tmp_path):
    """A real run: f (output:pulse_frequency) is negative exactly while output:direction is 1, as on the status line."""
    profile = load_profile("cp1h-cart")
    field = next(f for f in profile.status if f.negative_when)
    assert (field.source, field.negative_when) == ("output:pulse_frequency", "output:direction")
    override = tmp_path / "watchdog.yaml"          # a loaded VM stalls the scan: the browser tests' watchdog
    override.write_text("scan:\n  watchdog: {sensitivity: 1000, hard_limit: 10 s}\n")
    port = free_port()
    url = f"http://127.0.0.1:{port}/api/"
    process = subprocess.Popen([sys.executable, "-m", "rtctl", "run", "--profile", "cp1h-cart", "--override",
                                str(override), "--no-hmi", "--no-status", "--duration", "60", "--web",
                                f"127.0.0.1:{port}", "--web-linger", "0"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL)
    try:
        wait_until_served(url + "session", process)
        signals = _get(url + "session")["signals"]
        f = next(i for i, s in enumerate(signals) if s["source"] == field.source)
        direction = next(i for i, s in enumerate(signals) if s["source"] == field.negative_when)
        assert signals[f]["label"] == "f" and signals[f]["unit"] == "Hz" and signals[f]["sign"] == direction
        deadline = time.monotonic() + 45
        while True:
            samples = _get(url + "history")["samples"]
            values = [v for v in zip(samples["values"][f], samples["values"][direction]) if None not in v]
            toward = sum(d >= 0.5 and v != 0 for v, d in values)
            if (toward and sum(d < 0.5 and v != 0 for v, d in values)) or time.monotonic() > deadline:
                break
            time.sleep(0.5)
    finally:
        process.terminate()
        process.wait(30)
    assert toward, "the cart never moved toward -x (direction 1) with a pulse frequency"
    factor = display_factor(field, profile)
    # the word holds the frequency unsigned; the status line's rule signs it by the direction output
    for value, sign in values:
        assert value == status_shown(field, factor, abs(value) * factor, sign >= 0.5)
