"""R_TRIG, F_TRIG, SR and RS against IEC 61131-3's tables 43 and 44, first call included."""

import pytest

from rtctl.blocks import F_TRIG, R_TRIG, RS, SR
from rtctl.errors import ConfigError


def test_r_trig_is_true_for_one_scan_per_rising_edge_and_on_a_first_scan_with_clk_on():
    edge = R_TRIG()
    assert [edge.update(c) for c in (1, 1, 0, 1, 1, 0, 0, 1)] == [True, False, False, True, False, False, False, True]
    assert [R_TRIG().update(c) for c in (0,)] == [False]


def test_f_trig_follows_the_standard_definition_including_its_first_scan():
    edge = F_TRIG()
    # M starts FALSE: Q := NOT CLK AND NOT M is TRUE on a first call with CLK off (IEC 61131-3 table 44)
    assert [edge.update(c) for c in (0, 0, 1, 1, 0, 0, 1, 0)] == [True, False, False, False, True, False, False, True]
    edge = F_TRIG()
    assert [edge.update(c) for c in (1, 0)] == [False, True]


def test_sr_is_set_dominant_and_rs_reset_dominant():
    #            S  R
    sequence = [(0, 0), (1, 0), (0, 0), (1, 1), (0, 1), (0, 0), (1, 1)]
    sr, rs = SR(), RS()
    assert [sr.update(s, r) for s, r in sequence] == [False, True, True, True, False, False, True]
    assert [rs.update(s, r) for s, r in sequence] == [False, True, True, False, False, False, False]


def test_latch_output_is_retained_and_restored_checked():
    keep = RS(name="KEEP pump")
    keep.update(True, False)
    assert keep.retained() == {"q": 1.0}
    other = RS()
    other.restore({"q": 1.0})
    assert other.q is True
    for bad in ({"q": 0.5}, {"q": 2.0}, {"cv": 1.0}):
        with pytest.raises(ConfigError):
            other.restore(bad)
    assert other.q is True
    assert SR().parameters() == {} and R_TRIG().retained() == {}
