"""The identification rung (ω0² online) against a synthetic pendulum, its fallback, and where the estimate shows."""

import math

import numpy as np
import pytest

from rtctl.blocks.zoning import INVERTED
from rtctl.errors import ConfigError
from rtctl.machines.cp1h_cart.cart_outcomes import HANGING, with_noise, with_plant
from rtctl.machines.cp1h_cart.pendulum_frequency import FrequencyRung
from rtctl.profile.loader import load_profile
from rtctl.scan.runtime import build_program
from rtctl.scan.session import simulate

G = 9.81
NOMINAL = 7.672 ** 2
H = 0.01
WORD = 2.0 * math.pi / 4095  # the 12-bit angle word's count, rad


def synthetic_swing(omega0_sq, seconds, accel=3.0, cart_hz=1.0):
    """θ̈ = ω0²(sin θ − cos θ ẍ/g) from hanging at rest under a cart shaking at ẍ = accel·sin(2π f t), RK4 at
    0.5 ms, sampled every 10 ms: the angle as the 12-bit word reads it, the cart as its 4 µm counter reads it."""
    w = 2.0 * math.pi * cart_hz
    state = np.array([math.pi, 0.0])
    step, per_scan = 5e-4, int(round(H / 5e-4))

    def f(t, s):
        return np.array([s[1], omega0_sq * (math.sin(s[0]) - math.cos(s[0]) * accel * math.sin(w * t) / G)])

    t, samples = 0.0, []
    for _ in range(int(round(seconds / H))):
        x = accel / (w * w) * (w * t - math.sin(w * t))  # x(0) = ẋ(0) = 0
        angle = math.remainder(round(state[0] / WORD) * WORD, 2.0 * math.pi)
        samples.append((angle, round(x / 4e-6) * 4e-6))
        for _ in range(per_scan):
            k1 = f(t, state)
            k2 = f(t + step / 2, state + step / 2 * k1)
            k3 = f(t + step / 2, state + step / 2 * k2)
            k4 = f(t + step, state + step * k3)
            state = state + step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            t += step
    return samples


def rung():
    return FrequencyRung(NOMINAL, G, 0.01, 10.0, (0.5, 2.0))


@pytest.mark.parametrize("length", [0.6, 0.8, 1.0, 1.2, 1.6])
def test_within_one_and_a_half_percent_of_the_rods_own_omega0_sq_after_one_and_a_half_seconds(length):
    """Shaken at the pump's 3 m/s² limit: used (trusted) and within 1.5 % of the rod's ω0² after 1.5 s."""
    true = NOMINAL / length  # a uniform rod: ω0² = 3 g / (2 L)
    identify = rung()
    for angle, x in synthetic_swing(true, 1.5):
        used = identify.update(angle, x, H)
    assert identify.trusted and used == identify.estimate
    assert abs(used / true - 1.0) < 0.015


def test_the_nominal_value_until_the_estimate_is_trustworthy():
    identify = rung()
    used = []
    for angle, x in synthetic_swing(NOMINAL / 0.8, 1.5):
        used.append(identify.update(angle, x, H))
        assert identify.trusted == (identify.rls.excitation >= 10.0 and 0.5 <= identify.estimate / NOMINAL <= 2.0)
        assert used[-1] == (identify.estimate if identify.trusted else NOMINAL)
    assert used[0] == NOMINAL and used[50] == NOMINAL and used[-1] != NOMINAL
    identify.reset()
    assert identify.omega0_sq == NOMINAL and not identify.trusted


def test_an_estimate_outside_the_bounds_falls_back_to_the_nominal_value():
    identify = FrequencyRung(NOMINAL * 3.0, G, 0.01, 10.0, (0.5, 2.0))  # a nominal value 3x the rod's
    for angle, x in synthetic_swing(NOMINAL, 1.5):
        used = identify.update(angle, x, H)
    assert identify.rls.excitation > 10.0 and abs(identify.estimate / NOMINAL - 1.0) < 0.015
    assert not identify.trusted and used == NOMINAL * 3.0
    swapped = load_profile("cp1h-cart", {"controllers": {"plc-flow": {"params": {"identify": {"bounds": [2, 0.5]}}}}})
    with pytest.raises(ConfigError, match=r"plc-flow identify: bounds expected \(low, high\) with low < high"):
        build_program(swapped, None)


def test_the_estimate_is_a_trace_signal_an_hmi_word_and_a_dashboard_value():
    profile = load_profile("cp1h-cart")
    program = build_program(profile, None)
    assert {"omega0", "omega0_trusted"} <= set(program.trace_names)
    word = next(r for r in profile.hmi.registers if r.source == "trace:omega0")
    assert word.unit == "rad/s" and not word.writable
    assert any(entry.source == "trace:omega0" for entry in profile.status)
    assert program.params.pendulum_frequency == pytest.approx(7.672)  # the start value and the fallback


def test_a_rod_cut_20_percent_short_is_swung_up_and_balanced_on_its_own_frequency():
    """Before the identification rung this rod never reached the region (the energy rung's nominal ω0)."""
    profile = load_profile("cp1h-cart")
    rod = profile.plant.params
    short = with_plant(profile, pendulum_length=0.8 * rod.pendulum_length,
                       pendulum_com_distance=0.8 * rod.pendulum_com_distance,
                       pendulum_inertia=0.64 * rod.pendulum_inertia)
    result = simulate(short, duration=6.0, initial=HANGING)
    assert result.fault is None and result.trace["region"][-1] == INVERTED
    assert result.trace["transitions"][-1] == 1  # caught once, never fell
    assert result.trace["omega0_trusted"][-1] == 1.0
    assert abs(result.trace["omega0"][-1] ** 2 / (NOMINAL / 0.8) - 1.0) < 0.015


def test_a_held_rung_keeps_its_estimate_and_starts_over_from_its_next_sample():
    """A gap in the scans is no second difference: after hold() two scans prime it again, the third is a sample."""
    samples = synthetic_swing(NOMINAL / 0.8, 2.0)
    identify = rung()
    for angle, x in samples[:100]:
        identify.update(angle, x, H)
    held, excitation = identify.omega0_sq, identify.rls.excitation
    for _ in range(5):
        assert identify.hold() == held
    assert all(lag.y == 0.0 for lag in identify.lags)
    for angle, x in samples[150:152]:  # 0.5 s later: priming the angle and the rates, no sample yet
        assert identify.update(angle, x, H) == held
    assert identify.rls.excitation == excitation
    for angle, x in samples[152:]:
        used = identify.update(angle, x, H)
    assert identify.rls.excitation > excitation
    assert identify.trusted and abs(used / (NOMINAL / 0.8) - 1.0) < 0.015


def test_the_flow_holds_its_estimate_while_it_balances():
    """In balance the regression drifted (+4 % in 60 s with 0.1° noise before it was held): the catch's estimate."""
    profile = with_noise(load_profile("cp1h-cart"), "pendulum_angle", math.radians(0.1))
    result = simulate(profile, duration=60.0, initial=HANGING, seed=1)
    region, omega0 = result.trace["region"], result.trace["omega0"]
    assert result.fault is None and result.trace["transitions"][-1] == 1
    caught = int(np.argmax(region == INVERTED))
    assert np.all(omega0[caught + 1:] == omega0[caught + 1])
    assert abs(omega0[-1] ** 2 / NOMINAL - 1.0) < 0.005


class _Calls:
    """A FrequencyRung that logs which of update/hold each scan called (the flow's wiring, not the rung's maths)."""

    def __init__(self, real: FrequencyRung, log: list[str]) -> None:
        self.real, self.log = real, log

    def update(self, angle, position, h):
        self.log.append("update")
        return self.real.update(angle, position, h)

    def hold(self):
        self.log.append("hold")
        return self.real.hold()

    def __getattr__(self, name):
        return getattr(self.real, name)


def test_the_flow_samples_while_it_swings_and_holds_once_on_entering_the_inverted_region():
    """The previous scan's region decides: a sample after a pendulum-region scan; entering the inverted region (the
    first scan of a run started upright too) holds the rung once, and no scan in balance calls it again."""
    from rtctl.scaling.linear import ChannelScaling
    from rtctl.scan.runtime import new_image

    profile = load_profile("cp1h-cart")
    program = build_program(profile, None)
    image = new_image(profile)
    program.bind(image)
    log: list[str] = []
    program.frequency_rung = _Calls(program.frequency_rung, log)
    channel = next(c for c in profile.io.inputs if c.name == "pendulum_angle")
    to_raw = ChannelScaling(channel.scaling, channel.name).to_raw
    program.start(0.0)
    per_scan = []
    for t, degrees in enumerate([0.0, 1.0, 0.5, 120.0, 121.0, 122.0, 0.0, 0.2]):  # upright, a fall, caught
        image.raw_inputs[program.angle_index] = float(to_raw(math.radians(degrees)))
        image.inputs[program.position_index] = 0.0
        del log[:]
        assert program.scan(t * H, H, image) is None
        per_scan.append(tuple(log))
    assert per_scan == [("update", "hold"), (), (), (), ("update",), ("update",), ("update", "hold"), ()]
    omega0 = program.trace[program.trace_names.index("omega0")]
    assert omega0 == math.sqrt(program.frequency_rung.omega0_sq)
