"""SEL, MUX, LIMIT, MIN, MAX: the results, and NaN whatever the argument order."""

import math

from rtctl.blocks import limit, maximum, minimum, mux, select


def test_sel_and_mux_pick_and_mux_clamps_k():
    assert select(False, 1.0, 2.0) == 1.0 and select(True, 1.0, 2.0) == 2.0
    table = (10.0, 20.0, 30.0)
    assert [mux(k, table) for k in (-1, 0, 2, 7)] == [10.0, 10.0, 30.0, 30.0]


def test_min_max_limit_propagate_nan_in_any_position_unlike_pythons():
    nan = math.nan
    assert math.isnan(min(nan, 1.0)) and min(1.0, nan) == 1.0  # Python's depend on the order
    for a, b in ((nan, 1.0), (1.0, nan)):
        assert math.isnan(minimum(a, b)) and math.isnan(maximum(a, b))
    assert minimum(1.0, 2.0) == 1.0 and maximum(1.0, 2.0) == 2.0 and minimum(2.0, 2.0) == 2.0
    assert limit(0.0, 5.0, 1.0) == 1.0 and limit(0.0, -5.0, 1.0) == 0.0 and math.isnan(limit(0.0, nan, 1.0))
