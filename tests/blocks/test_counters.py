"""CTU, CTD, CTUD against IEC 61131-3 table 45: counting on rising edges, R and LD, limits, outputs."""

import pytest

from rtctl.blocks import CTD, CTU, CTUD
from rtctl.errors import ConfigError


def test_ctu_counts_rising_edges_resets_and_signals_at_pv():
    counter = CTU(3)
    qs = [counter.update(cu, r) for cu, r in ((1, 0), (1, 0), (0, 0), (1, 0), (0, 0), (1, 0), (0, 0), (1, 1), (1, 0))]
    # CU already on at the first call counts (R_EDGE memory starts false); held CU counts once
    assert qs == [False, False, False, False, False, True, True, False, False]
    assert counter.cv == 0  # R dominated, and CU held on after it is no new edge


def test_ctu_stops_at_the_top_of_its_range():
    counter = CTU(2, cv_max=2)
    for _ in range(4):
        counter.update(True)
        counter.update(False)
    assert counter.cv == 2


def test_ctd_loads_pv_counts_down_and_signals_at_zero():
    counter = CTD(2)
    assert counter.update(False, True) is False and counter.cv == 2
    assert [counter.update(cd) for cd in (1, 0, 1, 0, 1, 0)] == [False, False, True, True, True, True]
    assert counter.cv == -1  # counts on below zero to the range's bottom, Q stays on


def test_ctud_counts_both_ways_ignores_simultaneous_edges_and_reset_beats_load():
    counter = CTUD(2)
    counter.update(True, False)
    counter.update(False, False)
    counter.update(True, False)
    assert (counter.cv, counter.qu, counter.qd) == (2, True, False)
    counter.update(False, False)
    counter.update(True, True)  # both edges at once: no count
    assert counter.cv == 2
    counter.update(False, False)
    counter.update(False, True)
    assert (counter.cv, counter.qu, counter.qd) == (1, False, False)
    counter.update(False, False, r=True, ld=True)
    assert (counter.cv, counter.qd) == (0, True)
    counter.update(False, False, ld=True)
    assert counter.cv == 2


def test_pv_is_online_and_cv_retained_both_checked():
    counter = CTU(10, name="bottles")
    counter.update(True)
    assert counter.parameters() == {"preset_value": 10.0}
    assert counter.retained() == {"cv": 1.0}
    counter.set_parameter("preset_value", 1)
    assert counter.q is True or counter.update(False) is True
    for bad in (1.5, 40000, float("nan")):
        with pytest.raises(ConfigError, match="bottles: preset_value expected a whole number"):
            counter.set_parameter("preset_value", bad)
    fresh = CTU(10)
    fresh.restore({"cv": 7})
    assert fresh.cv == 7 and isinstance(fresh.cv, int)
    with pytest.raises(ConfigError, match="cv"):
        fresh.restore({"cv": 1e6})
    assert fresh.cv == 7
    with pytest.raises(ConfigError, match="cv_min < 0 < cv_max"):
        CTU(1, cv_min=0)


def test_outputs_follow_an_online_preset_and_a_restored_value_at_once():
    up = CTU(0)
    assert up.q is True  # CV = 0 >= PV = 0 before any count
    up.set_parameter("preset_value", 2)
    assert up.q is False
    up.restore({"cv": 2})
    assert up.q is True
    both = CTUD(3)
    both.restore({"cv": 3})
    assert (both.qu, both.qd) == (True, False)
    both.set_parameter("preset_value", 5)
    assert both.qu is False
