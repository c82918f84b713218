"""PID(190) emulation against hand-computed sequences."""

import math

import pytest

from rtctl.blocks.pid190 import Pid190
from rtctl.blocks.pid190_words import NO_INTEGRAL, Pid190Words, gains_from_words, words_from_gains
from rtctl.errors import ConfigError


def block(**kw):
    base = dict(set_value=2000, proportional_band=1000, integral_constant=NO_INTEGRAL,
                derivative_constant=0, sampling_period=1, bits=12)
    base.update(kw)
    return Pid190Words(**base)


def run(pid, pvs, dt=0.01):
    return [pid.execute(True, pv, dt) for pv in pvs]


def test_proportional_step_in_pv_and_clamp_at_zero():
    pid = Pid190(block(proportional_band=500))  # Kp = 2
    assert pid.execute(True, 2000, 0.01) == 0.0  # edge: e = 0, MV0 = 0 %
    assert run(pid, [1900, 1950, 2100]) == [200.0, 100.0, 0.0]
    assert pid.mv_below and not pid.mv_above


def test_proportional_clamp_at_full_scale_sets_greater_than_flag():
    pid = Pid190(block(proportional_band=100))  # Kp = 10
    pid.execute(True, 2000, 0.01)
    assert run(pid, [1000]) == [4095.0]
    assert pid.mv_above and not pid.mv_below


def test_integral_adds_e_h_over_ti_each_execution():
    # Kp = 1, Tik = 10 x 10 ms -> Ti = 0.1 s; e = 100 -> +10 counts per 10 ms
    pid = Pid190(block(set_value=1100, integral_constant=10))
    assert pid.execute(True, 1000, 0.01) == 100.0  # edge: P only, no integration yet
    assert run(pid, [1000, 1000, 1000]) == [110.0, 120.0, 130.0]


def test_derivative_on_pv_reverse_and_forward():
    # Kp = 1, Tdk = 5 -> Td = 0.05 s, MV 50 % at zero deviation (2047.5)
    for operation, expected in (("reverse", [1988.0, 2038.0]), ("forward", [2108.0, 2058.0])):
        pid = Pid190(block(set_value=1000, derivative_constant=5, zero_deviation_mv="50%",
                           operation=operation))
        assert pid.execute(True, 1000, 0.01) == 2048.0
        # PV 1000 -> 1010: e = -/+10, D = -/+ 0.05 * 10 / 0.01 = -/+50
        assert run(pid, [1010, 1010]) == expected


def test_reverse_rises_when_pv_below_sv_forward_falls():
    rev = Pid190(block(set_value=2000, zero_deviation_mv="50%"))
    fwd = Pid190(block(set_value=2000, zero_deviation_mv="50%", operation="forward"))
    for pid in (rev, fwd):
        pid.execute(True, 2000, 0.01)
    assert rev.execute(True, 1900, 0.01) == 2148.0  # 2047.5 + 100
    assert fwd.execute(True, 1900, 0.01) == 1948.0  # 2047.5 - 100


def test_sampling_period_accumulation_scan_6ms_period_10ms():
    # e = 100 constant, Ti = 0.1 s: each execution adds 1000 * h counts, h = actual interval
    pid = Pid190(block(set_value=1100, integral_constant=10))
    assert pid.execute(True, 1000, 0.006) == 100.0
    mvs, executed = [], []
    for _ in range(10):
        mvs.append(pid.execute(True, 1000, 0.006))
        executed.append(pid.executed)
    # accumulated 6, 12|2, 8, 14|4, 10|0, 6, 12|2, 8, 14|4, 10|0 ms: runs at scans 2, 4, 5, 7, 9, 10
    assert executed == [False, True, False, True, True, False, True, False, True, True]
    assert mvs == pytest.approx([100, 112, 112, 124, 130, 130, 142, 142, 154, 160])
    assert not pid.sampling_error


def test_period_shorter_than_scan_runs_every_scan_and_flags_over_twice():
    pid = Pid190(block(set_value=1100, integral_constant=10))
    pid.execute(True, 1000, 0.015)
    assert run(pid, [1000, 1000], dt=0.015) == [115.0, 130.0]
    assert not pid.sampling_error  # 15 ms <= 2 x 10 ms
    pid.execute(True, 1000, 0.025)
    assert pid.executed and pid.sampling_error  # 25 ms > 20 ms: error flag, PID still runs
    assert pid.mv == 155.0


def test_mv_limits_and_conditional_integration():
    pid = Pid190(block(set_value=1100, integral_constant=10, mv_limit_control=True,
                       mv_lower_limit=50, mv_upper_limit=120))
    pid.execute(True, 1000, 0.01)
    assert run(pid, [1000, 1000, 1000]) == [110.0, 120.0, 120.0]
    assert pid.mv_above
    assert pid.integral == pytest.approx(20.0)  # the third step would have pushed further out: not taken
    assert run(pid, [1200]) == [50.0]  # e = -100 + I 20 = -80 -> below the lower limit
    assert pid.mv_below


def test_off_holds_mv_and_edge_reinitialises_without_bumpless():
    pid = Pid190(block(set_value=1100, integral_constant=10))
    pid.execute(True, 1000, 0.01)
    run(pid, [1000, 1000])
    assert pid.mv == 120.0
    assert pid.execute(False, 500, 0.01) == 120.0  # OFF: MV held, nothing computed
    pid.track(300.0)  # manual MV written while OFF
    assert pid.execute(True, 1000, 0.01) == 100.0  # edge: work area cleared, P only: jump
    bumpless = Pid190(block(set_value=1100, integral_constant=10), bumpless=True)
    bumpless.track(300.0)
    assert bumpless.execute(True, 1000, 0.01) == 300.0  # first MV equals the MV present
    assert bumpless.execute(True, 1000, 0.01) == 310.0


def test_parameters_taken_on_edge_unless_constant_change_enabled():
    pid = Pid190(block(set_value=1100))
    pid.execute(True, 1000, 0.01)
    pid.write_words(pid.words.replace(proportional_band=500, set_value=1200))
    assert pid.execute(True, 1000, 0.01) == 200.0  # SV taken at once, Kp still 1
    pid.execute(False, 1000, 0.01)
    assert pid.execute(True, 1000, 0.01) == 400.0  # edge: Kp = 2 now
    enabled = Pid190(block(set_value=1100, constant_change_enable=True))
    enabled.execute(True, 1000, 0.01)
    enabled.write_words(enabled.words.replace(proportional_band=500))
    assert enabled.execute(True, 1000, 0.01) == 200.0


def test_two_pid_alpha_filters_set_value_changes_only():
    # alpha = 0.65 -> SV weight 0.35 on P for a step in SV; Ti = 1 s
    pid = Pid190(block(set_value=1000, integral_constant=100))
    pid.execute(True, 1000, 0.01)
    pid.write_words(pid.words.replace(set_value=1100))
    lag = 1000 + 100 * 0.01 / 1.01
    target = 0.35 * 1100 + 0.65 * lag
    expected = (target - 1000) + (target - 1000) * 0.01 / 1.0
    assert pid.execute(True, 1000, 0.01) == float(math.floor(expected + 0.5))
    plain = Pid190(block(set_value=1000, integral_constant=100, alpha=0x100))  # alpha = 0.00
    plain.execute(True, 1000, 0.01)
    plain.write_words(plain.words.replace(set_value=1100))
    assert plain.execute(True, 1000, 0.01) == 101.0  # full step: 100 + 100 * 0.01


def test_words_round_trip_and_layout():
    w = block(operation="forward", constant_change_enable=True, zero_deviation_mv="50%", alpha=0x132,
              time_unit="100ms", mv_limit_control=True, mv_lower_limit=10, mv_upper_limit=4000)
    raw = w.words()
    assert raw[5] == 0x132B and raw[6] == 0x1494
    assert Pid190Words.from_words(raw) == w
    assert w.alpha_value == pytest.approx(0.5)


def test_gain_conversions_both_ways():
    pend = words_from_gains(10.0, 0.1, 20.0, sampling_period=0.01)
    assert (pend.proportional_band, pend.integral_constant, pend.derivative_constant) == (100, 10, 2000)
    inv = words_from_gains(3.0, 1.0, 2.0, sampling_period=0.01, time_unit="100ms")
    assert (inv.proportional_band, inv.integral_constant, inv.derivative_constant) == (333, 10, 20)
    kp, ti, td = gains_from_words(inv)
    assert kp == pytest.approx(1000 / 333) and ti == pytest.approx(1.0) and td == pytest.approx(2.0)
    none = words_from_gains(1.0, None, 0.0)
    assert none.integral_constant == NO_INTEGRAL and gains_from_words(none)[1] == math.inf


@pytest.mark.parametrize("args, field", [
    ((10.0, 0.1, 100.0), "derivative_constant"),   # 10000 x 10 ms
    ((10.0, 0.001, 1.0), "integral_constant"),      # rounds to 0
    ((10.0, 90.0, 1.0), "integral_constant"),       # 9000 > 8191
    ((0.05, 1.0, 1.0), "proportional_band"),        # P = 20000
])
def test_conversion_range_errors_name_the_field(args, field):
    with pytest.raises(ConfigError, match=field):
        words_from_gains(*args, sampling_period=0.01)


@pytest.mark.parametrize("change, field", [
    (dict(proportional_band=0), "proportional_band"),
    (dict(integral_constant=8192), "integral_constant"),
    (dict(derivative_constant=-1), "derivative_constant"),
    (dict(sampling_period=0), "sampling_period"),
    (dict(bits=17), "bits"),
    (dict(set_value=4096), "set_value"),
    (dict(alpha=0x164), "alpha"),
    (dict(mv_limit_control=True, mv_lower_limit=200, mv_upper_limit=100), "mv_upper_limit"),
])
def test_block_validation_names_the_field(change, field):
    with pytest.raises(ConfigError, match=field):
        Pid190(block(**change))
    pid = Pid190(block())
    with pytest.raises(ConfigError, match=field):
        pid.write_words(block(**change))
    assert pid.words == block()  # nothing changed
