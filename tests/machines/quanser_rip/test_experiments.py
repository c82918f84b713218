import math

import numpy as np
import pytest

from rtctl.machine import SimOptions
from rtctl.machines.quanser_rip import experiments as seed002
from rtctl.profile.loader import load_profile


@pytest.fixture(scope="module")
def profile():
    return load_profile("quanser-rip")


def test_kbm_definitions_on_a_known_signal():
    t = np.arange(0, 10, 1e-3)
    alpha = np.where(t >= 6.0, np.radians(20.0), 0.0) + np.radians(2.0) * np.sin(2 * math.pi * t) * (t >= 7.0)
    # rod: 3 deg spike decaying after each pulse onset at 2 and 6 s
    theta = np.full_like(t, math.pi)
    for onset in (2.0, 6.0):
        after = t >= onset
        theta[after] += np.radians(3.0) * np.exp(-(t[after] - onset) / 0.1)
    voltage = np.where((t >= 2.0) & (t < 2.1), -5.0, 1.0)
    scene = seed002.Scenario(0.0, (), pulses=(2.0, 6.0), step_time=6.0, disturbance_start=2.0)
    k = seed002.kbms(t, alpha, theta, voltage, scene, resolution=1e-6)
    assert k["os_theta"] == pytest.approx(3.0, rel=1e-3)
    # |e| = 3 exp(-t/0.1) leaves 10 % of its peak at t = 0.1 ln 10
    assert k["t_set_theta"] == pytest.approx(0.1 * math.log(10), abs=2e-3)
    assert k["alpha_off"] == pytest.approx(20.0, abs=0.05)
    assert k["alpha_pp"] == pytest.approx(4.0, abs=0.01)
    assert k["msv"] == pytest.approx(0.99 * 1.0 + 0.01 * 25.0, rel=1e-6)
    assert k["v_peak"] == -5.0
    assert k["e_alpha_rms"] == pytest.approx(np.sqrt(np.mean(np.degrees(alpha) ** 2)))


def test_scenarios_use_the_schema_disturbances():
    kinds = {name: [d.kind for d in seed002.scenario(name).disturbances] for name in seed002.EXPERIMENTS}
    assert kinds == {"1": [], "2": ["pulse"], "3": ["step"], "4": ["sine"], "5": ["parameter"]}
    pulse = seed002.scenario("2").disturbances[0]
    assert (pulse.amplitude, pulse.width, pulse.target) == (-5.0, 0.1, "voltage")
    sine = seed002.scenario("4").disturbances[0]
    assert sine.frequency == 10.0 and sine.amplitude == 1.0      # sin(20 pi t)
    mass = seed002.scenario("5").disturbances[0]
    assert (mass.target, mass.amplitude, mass.start) == ("pendulum_mass", 0.1, 6.0)


def test_experiment_2_table_for_lqr(profile):
    result = seed002.run(profile, "2", ["lqr"], SimOptions(duration=6.5))
    assert result.ok
    measured = result.data["measured"]["lqr"]
    assert set(seed002.SEED_TABLE_III["2"]) <= set(measured)
    assert 0.5 < measured["os_theta"] < 5.0                      # deg: the pulse tips the rod
    assert "|OS_theta|" in result.text and "9.81" in result.text  # seed's MSV_m beside the measured one


def test_experiment_5_mass_change_is_applied(profile):
    result, values = seed002.run_one(profile, "5", "fo-lqr", duration=7.0)
    assert result.fault is None
    assert values["e_theta_rms"] < 1.0


def test_literal_afo_lqr_falls_under_the_pulse_train(profile):
    """Pins the finding reported in docs/folqr.md: the literal AFO-LQR does not survive experiment 2."""
    result, _ = seed002.run_one(profile, "2", "afo-lqr")
    assert result.fault is not None
