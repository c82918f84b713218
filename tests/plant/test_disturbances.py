"""Pulse timing, step, sine and parameter change at a time (seed 002 experiments 2-5)."""

from __future__ import annotations

import math

import pytest

from rtctl.errors import ConfigError
from rtctl.machines.cp1h_cart.servo_cart_pole import ServoCartPole
from rtctl.machines.quanser_rip.rotary_pendulum import RotaryPendulum
from rtctl.plant.disturbances import DisturbanceSet
from rtctl.profile.schema import Disturbance

PERIOD = 1e-3


def _offsets(dset, times, index=0):
    out = [7.0] * dset.input_count  # stale values must be overwritten
    values = []
    for t in times:
        dset.input_offsets(t, out)
        values.append(out[index])
    return values


def _scan_times(duration):
    return [n * PERIOD for n in range(int(round(duration / PERIOD)) + 1)]


def test_pulse_train_of_seed002_experiment2():
    # −5 V for 100 ms every 2 s from t = 1 s, until 7 s
    d = Disturbance(kind="pulse", target="voltage", start=1.0, amplitude=-5.0, width=0.1, interval=2.0, end=7.0)
    dset = DisturbanceSet([d], RotaryPendulum())
    times = _scan_times(10.0)
    values = _offsets(dset, times)
    on = [t for t, v in zip(times, values) if v != 0.0]
    assert set(values) == {0.0, -5.0}
    # three pulses (1, 3, 5 s; the one due at 7 s is at the end), 100 scans each
    assert len(on) == 300
    for first in (1.0, 3.0, 5.0):
        assert dset_value(dset, first) == -5.0
        assert dset_value(dset, first + 0.099) == -5.0
        assert dset_value(dset, first + 0.1) == 0.0
        assert dset_value(dset, first - PERIOD) == 0.0
    assert dset_value(dset, 7.0) == 0.0


def dset_value(dset, t, index=0):
    out = [0.0] * dset.input_count
    dset.input_offsets(t, out)
    return out[index]


def test_single_pulse_and_edges_at_accumulated_scan_times():
    d = Disturbance(kind="pulse", target="voltage", start=0.3, amplitude=2.0, width=0.1)
    dset = DisturbanceSet([d], RotaryPendulum())
    t = 0.0
    on = 0
    for _ in range(1000):  # t accumulates 0.001 a thousand times, rounding on the way
        out = [0.0]
        dset.input_offsets(t, out)
        on += out[0] != 0.0
        t += PERIOD
    assert on == 100
    assert dset_value(dset, 0.3 - 1e-12) == 2.0  # a rounding error before the edge counts as on it
    assert dset_value(dset, 5.0) == 0.0


def test_step_of_seed002_experiment3():
    d = Disturbance(kind="step", target="voltage", start=6.0, amplitude=-5.0)
    dset = DisturbanceSet([d], RotaryPendulum())
    assert dset_value(dset, 5.999) == 0.0
    assert dset_value(dset, 6.0) == -5.0
    assert dset_value(dset, 100.0) == -5.0
    bounded = DisturbanceSet([Disturbance(kind="step", target="voltage", start=1.0, amplitude=3.0, end=2.0)],
                             RotaryPendulum())
    assert [dset_value(bounded, t) for t in (0.5, 1.0, 1.5, 2.0)] == [0.0, 3.0, 3.0, 0.0]


def test_sine_of_seed002_experiment4():
    # d(t) = sin(20 π t): amplitude 1 V, 10 Hz
    d = Disturbance(kind="sine", target="voltage", start=0.0, amplitude=1.0, frequency=10.0)
    dset = DisturbanceSet([d], RotaryPendulum())
    for t in (0.0, 0.0125, 0.025, 0.0375, 0.3333):
        assert dset_value(dset, t) == pytest.approx(math.sin(20 * math.pi * t), abs=1e-12)
    late = DisturbanceSet([Disturbance(kind="sine", target="voltage", start=2.0, amplitude=0.5,
                                       frequency=1.0, end=3.0)], RotaryPendulum())
    assert dset_value(late, 1.9) == 0.0
    assert dset_value(late, 2.25) == pytest.approx(0.5)
    assert dset_value(late, 3.5) == 0.0


def test_offsets_sum_per_input():
    model = ServoCartPole()
    dset = DisturbanceSet([
        Disturbance(kind="step", target="pulse_frequency", start=0.0, amplitude=100.0),
        Disturbance(kind="step", target="pulse_frequency", start=1.0, amplitude=50.0),
        Disturbance(kind="pulse", target="direction", start=0.5, amplitude=1.0, width=0.2),
    ], model)
    out = [9.0, 9.0]
    dset.input_offsets(0.6, out)
    assert out == [100.0, 1.0]
    dset.input_offsets(1.5, out)
    assert out == [150.0, 0.0]
    assert dset.has_input_offsets


def test_parameter_change_of_seed002_experiment5():
    model = RotaryPendulum()
    d = Disturbance(kind="parameter", target="pendulum_mass", start=6.0, amplitude=0.1)
    dset = DisturbanceSet([d], model)
    assert not dset.has_input_offsets
    assert dset_value(dset, 7.0) == 0.0  # a parameter change is no input offset
    changes = [t for t in _scan_times(10.0) if dset.apply_parameter_changes(t)]
    assert changes == [6.0]
    assert model.parameter("pendulum_mass") == pytest.approx(0.127)
    assert not dset.apply_parameter_changes(11.0)


def test_parameter_change_restored_at_end():
    model = RotaryPendulum()
    dset = DisturbanceSet([Disturbance(kind="parameter", target="arm_damping", start=1.0,
                                       amplitude=1e-3, end=2.0)], model)
    assert not dset.apply_parameter_changes(0.5)
    assert dset.apply_parameter_changes(1.0)
    assert model.parameter("arm_damping") == 1e-3
    assert not dset.apply_parameter_changes(1.5)
    assert dset.apply_parameter_changes(2.0)
    assert model.parameter("arm_damping") == 0.0
    assert not dset.apply_parameter_changes(3.0)


def test_parameter_change_applied_and_restored_in_one_late_call():
    model = RotaryPendulum()
    dset = DisturbanceSet([Disturbance(kind="parameter", target="pendulum_mass", start=1.0,
                                       amplitude=0.1, end=2.0)], model)
    assert dset.apply_parameter_changes(5.0)
    assert model.parameter("pendulum_mass") == 0.027


@pytest.mark.parametrize("d, message", [
    (Disturbance(kind="step", target="torque", amplitude=1.0), "expected a rotary-pendulum input .voltage., found 'torque'"),
    (Disturbance(kind="parameter", target="pendulum_colour", amplitude=1.0), "expected a rotary-pendulum parameter"),
    (Disturbance(kind="parameter", target="pendulum_mass", amplitude=-1.0), "pendulum_mass: expected > 0.0"),
    (Disturbance(kind="pulse", target="voltage", width=0.0), "expected width > 0 s"),
    (Disturbance(kind="pulse", target="voltage", width=0.2, interval=0.1), "expected interval 0 or >= width"),
    (Disturbance(kind="sine", target="voltage", amplitude=1.0), "expected frequency > 0 Hz"),
    (Disturbance(kind="step", target="voltage", start=2.0, end=1.0), "expected end after start"),
])
def test_bad_disturbances_are_config_errors(d, message):
    with pytest.raises(ConfigError, match=message):
        DisturbanceSet([Disturbance(kind="step", target="voltage"), d], RotaryPendulum())
    with pytest.raises(ConfigError, match=r"plant.disturbances\[1\]"):
        DisturbanceSet([Disturbance(kind="step", target="voltage"), d], RotaryPendulum())
