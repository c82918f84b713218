"""The settling verdict on known signals: first-order approach, overshoot, never settling, limits."""

from __future__ import annotations

import math

import pytest

from rtctl.log.settle import SettleVerdict
from rtctl.profile.schema import SettleWatch

PERIOD = 0.001


def _feed(watch: SettleWatch, signal, duration: float, setpoint=None) -> SettleVerdict:
    verdict = SettleVerdict(watch, unit="m", period=PERIOD)
    for k in range(int(round(duration / PERIOD)) + 1):
        t = k * PERIOD
        verdict.update(t, signal(t), watch.setpoint if setpoint is None else setpoint(t))
    return verdict


def test_a_first_order_approach_settles_at_t_ln_50_for_a_2_percent_band():
    tau = 0.4
    verdict = _feed(SettleWatch(signal="input:level", setpoint="0.5 m"), lambda t: 0.5 * (1 - math.exp(-t / tau)), 5.0)
    r = verdict.result()
    assert r["settled"] and r["overshoot"] == 0.0
    assert r["settling_time_s"] == pytest.approx(tau * math.log(50), abs=PERIOD)
    last_second_mean = 0.5 * tau * (math.exp(-4.0 / tau) - math.exp(-5.0 / tau))   # of 0.5 exp(-t / tau)
    assert r["steady_state_error"] == pytest.approx(last_second_mean, rel=0.01)
    assert verdict.text().startswith("settles in 1.56 s (±2 % of the 0.5 m step to 0.5 m), overshoot 0 %")


def test_overshoot_is_the_peak_past_the_setpoint_as_a_fraction_of_the_step():
    zeta, wn = 0.3, 5.0
    wd, phi = wn * math.sqrt(1 - zeta ** 2), math.acos(zeta)

    def step(t: float) -> float:   # underdamped second-order step from 0 to 1
        return 1 - math.exp(-zeta * wn * t) * math.sin(wd * t + phi) / math.sqrt(1 - zeta ** 2)

    watch = SettleWatch(signal="input:x", setpoint=1.0, band="5 %", overshoot=0.2, settling_time=2.0)
    r = _feed(watch, step, 6.0).result()
    assert r["overshoot"] == pytest.approx(math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2)), abs=1e-4)
    assert r["settled"]
    assert r["misses"] == [f"settling time {r['settling_time_s']:.3g} s > 2 s",
                           f"overshoot {100 * r['overshoot']:.3g} % > 20 %"]


def test_a_signal_that_never_enters_the_band_does_not_settle():
    verdict = _feed(SettleWatch(signal="input:level", setpoint=0.5, band="1 cm"), lambda t: 0.4, 2.0)
    r = verdict.result()
    assert not r["settled"] and r["settling_time_s"] is None
    assert r["steady_state_error"] == pytest.approx(0.1)
    assert verdict.text() == ("does not settle within ±0.01 m to 0.5 m by 2.00 s (error 0.1 m at the end), "
                              "overshoot 0 %")


def test_a_downward_step_a_judged_start_and_a_trace_setpoint():
    watch = SettleWatch(signal="input:level", setpoint="trace:target", start=1.0)
    target = lambda t: 0.8 if t < 1.0 else 0.2   # noqa: E731
    level = lambda t: 0.8 if t < 1.0 else 0.2 + 0.6 * math.exp(-(t - 1.0) / 0.1)  # noqa: E731
    r = _feed(watch, level, 3.0, setpoint=target).result()
    assert r["step"] == pytest.approx(-0.6) and r["settled"]
    assert r["settling_time_s"] == pytest.approx(0.1 * math.log(50), abs=2 * PERIOD)


def test_a_fault_ends_the_verdict():
    verdict = _feed(SettleWatch(signal="input:level", setpoint=0.5), lambda t: 0.5, 1.0)
    verdict.fault = "level transmitter lost"
    assert verdict.result()["outcome"] == "fault"
    assert "stopped by a fault" in verdict.text()
