"""TON, TOF, TP against IEC 61131-3's timing diagrams, sampled on a 10 ms scan (first scan included)."""

import pytest

from rtctl.blocks import TOF, TON, TP
from rtctl.errors import ConfigError

H = 0.01


def run(timer, inputs):
    """Q and ET per scan for an input sequence, at t = k·H (ns-derived like the executor's clock)."""
    qs, ets = [], []
    for k, value in enumerate(inputs):
        qs.append(timer.update(value, k * 10_000_000 * 1e-9))
        ets.append(round(timer.et, 9))
    return qs, ets


def test_ton_q_rises_pt_after_in_and_falls_with_in():
    #        IN on for 6 scans, off 2, on 2 (shorter than PT), off
    inputs = [1, 1, 1, 1, 1, 1, 0, 0, 1, 1, 0]
    qs, ets = run(TON(0.03), inputs)
    assert qs == [False, False, False, True, True, True, False, False, False, False, False]
    assert ets == [0.0, 0.01, 0.02, 0.03, 0.03, 0.03, 0.0, 0.0, 0.0, 0.01, 0.0]


def test_ton_first_scan_with_in_on_starts_timing_and_pt_zero_follows_in():
    assert run(TON(0.0), [1, 1, 0, 1])[0] == [True, True, False, True]
    timer = TON(0.3)
    qs, _ = run(timer, [1] * 31)
    assert qs.index(True) == 30  # 30 × 10 ms, although 30 × 0.01 is 0.29999999999999993 in floats


def test_tof_q_falls_pt_after_in_falls_and_et_holds():
    inputs = [0, 1, 1, 0, 0, 0, 0, 0, 1, 0, 1]
    qs, ets = run(TOF(0.03), inputs)
    assert qs == [False, True, True, True, True, True, False, False, True, True, True]
    assert ets == [0.0, 0.0, 0.0, 0.0, 0.01, 0.02, 0.03, 0.03, 0.0, 0.0, 0.0]


def test_tof_first_scan_with_in_on_is_on_at_once():
    assert run(TOF(0.02), [1, 0, 0, 0])[0] == [True, True, True, False]
    assert run(TOF(0.0), [1, 0])[0] == [True, False]


def test_tp_pulse_is_pt_long_not_retriggered_and_not_cut_short():
    # rising edge, IN drops during the pulse, re-rises during it (ignored), stays on after it
    inputs = [1, 0, 1, 1, 1, 1, 0, 1, 1, 0]
    qs, ets = run(TP(0.03), inputs)
    assert qs == [True, True, True, False, False, False, False, True, True, True]
    # after the pulse ET holds PT while IN is on, back to 0 once IN is off
    assert ets == [0.0, 0.01, 0.02, 0.03, 0.03, 0.03, 0.0, 0.0, 0.01, 0.02]


def test_tp_pulse_ending_with_in_off_resets_et_in_the_same_scan():
    qs, ets = run(TP(0.02), [1, 0, 0, 0, 1])
    assert qs == [True, True, False, False, True]
    assert ets == [0.0, 0.01, 0.0, 0.0, 0.0]


def test_timers_run_on_the_time_they_are_given_not_a_wall_clock():
    timer = TON(5.0)
    assert timer.update(True, 100.0) is False
    assert timer.update(True, 104.999) is False
    assert timer.update(True, 105.0) is True  # no real time passed at all


def test_preset_time_is_an_online_parameter_refusing_a_negative_or_nan_time():
    timer = TON(1.0, name="pump delay")
    assert timer.parameters() == {"preset_time": 1.0}
    timer.set_parameter("preset_time", 2.5)
    assert timer.preset_time == 2.5
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ConfigError, match="pump delay: preset_time expected"):
            timer.set_parameter("preset_time", bad)
    assert timer.preset_time == 2.5
    with pytest.raises(ConfigError, match="no online parameter 'pt'"):
        timer.set_parameter("pt", 1.0)
    with pytest.raises(ConfigError, match="preset_time"):
        TP(-0.1)
    assert timer.retained() == {}


def test_a_longer_preset_set_online_while_on_retimes_from_the_same_start():
    timer = TON(0.02)
    qs = [timer.update(True, k * 0.01) for k in range(3)]
    assert qs == [False, False, True]
    timer.set_parameter("preset_time", 0.05)
    assert [timer.update(True, k * 0.01) for k in range(3, 7)] == [False, False, True, True]
