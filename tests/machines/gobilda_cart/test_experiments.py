"""Seed 001 metrics on signals with known answers, and the table-ii experiment."""

import json
import math

import numpy as np
import pytest

from rtctl.machine import SimOptions
from rtctl.machines.gobilda_cart import experiments as seed001, performance as metrics
from rtctl.profile.loader import load_profile

T = np.arange(0.0, 30.0, 1e-3)


def test_first_order_step():
    tau, final = 2.0, 0.5
    y = final * (1.0 - np.exp(-T / tau))
    assert metrics.settling_time(T, y, final) == pytest.approx(tau * math.log(20.0), abs=2e-3)
    assert metrics.rise_time(T, y, final) == pytest.approx(tau * math.log(9.0), abs=2e-3)
    assert metrics.overshoot(y, final) == pytest.approx(-final * math.exp(-T[-1] / tau))
    assert metrics.steady_state_error(y, final) == pytest.approx(-final * math.exp(-T[-1] / tau))


def test_second_order_overshoot():
    zeta, wn = 0.5, 1.0
    wd = wn * math.sqrt(1 - zeta ** 2)
    y = 1 - np.exp(-zeta * wn * T) * (np.cos(wd * T) + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * T))
    assert metrics.overshoot(y, 1.0) == pytest.approx(math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2)), abs=1e-6)


def test_rise_is_timed_after_a_wrong_way_start():
    y = np.where(T < 1.0, -0.1 * T, np.minimum(1.0, -0.1 + (T - 1.0)))   # dips to -0.1, then a ramp
    # 10 % (0.1) is reached at t = 1.2 s, 90 % at t = 2.0 s
    assert metrics.rise_time(T, y, 1.0) == pytest.approx(0.8, abs=2e-3)


def test_zero_final_value_uses_the_peak_excursion_and_has_no_rise_time():
    y = 0.04 * np.exp(-T) * np.sin(5 * T)
    peak = np.abs(y).max()
    settle = metrics.settling_time(T, y, 0.0)
    after = np.abs(y[T >= settle])
    assert after.max() <= 0.05 * peak and np.abs(y[T < settle]).max() > 0.05 * peak
    assert metrics.rise_time(T, y, 0.0) is None


def test_never_settling_is_inf_and_always_inside_is_t0():
    assert metrics.settling_time(T, np.sin(T) + 0.5, 0.5) == math.inf
    assert metrics.settling_time(T, np.full_like(T, 0.5), 0.5) == 0.0


def test_power_and_cost_of_transport():
    power = np.where(T < 10.0, 3.0, 0.0)
    assert metrics.average_power(T, power) == pytest.approx(1.0, abs=1e-3)   # 3 W for 10 of 30 s
    # P / (g (M + m) r / t_settle) = 2 / (10 * 0.8 * 0.5 / 4)
    assert metrics.cost_of_transport(2.0, 0.8, 10.0, 0.5, 4.0) == pytest.approx(2.0)
    assert metrics.cost_of_transport(2.0, 0.8, 10.0, 0.5, math.inf) == math.inf


def test_table_ii_for_the_lqr():
    profile = load_profile("gobilda-cart")
    result = seed001.run(profile, "table-ii", ["lqr"], SimOptions())
    assert result.ok
    figures = result.data["controllers"]["lqr"]
    x = figures["states"]["x"]
    assert abs(x["steady_state_error"]) <= 0.02 and x["settling_time"] <= 16.0
    assert all(figures["objectives"]["x"].values()) and all(figures["objectives"]["θ"].values())
    assert figures["mean_power"] > 0.0 and figures["compute"] > 0.0
    assert "15.3" in result.text and "80" in result.text            # the seed's figures beside ours
    assert set(result.series) == {"lqr"}
    json.dumps(result.data, default=float)
    assert seed001.EXPERIMENTS and next(iter(seed001.EXPERIMENTS)) == "table-ii"
