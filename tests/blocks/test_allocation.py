"""The blocks allocate nothing in the scan: tracemalloc over 10,000 calls of each (allocation, never time).

What is asserted: nothing kept (at most 256 bytes after 10,000 calls, less than a
byte a call: a list that grows, a history, a log line would hold kilobytes) and no
buffer built on the way (peak at most 512 bytes above the start: the loop itself
and a number object or two).
"""

import math
import tracemalloc

import pytest

from rtctl.blocks import (CTD, CTU, CTUD, F_TRIG, RS, SR, TOF, TON, TP, Deadband, Derivative, FirstOrderLag,
                          Hysteresis, Integral, LeastSquares, Limit, LimitAlarm, LinearScale, MovingAverage, Pid,
                          Pid190, Pid190Words, PulseScaling, R_TRIG, Ramp, Zoning, limit, maximum, minimum, mux, select)

SCANS = 10_000
H = 0.01

CALLS = {
    "TON": lambda: (TON(0.05).update, lambda k: (k % 20 < 12, k * H)),
    "TOF": lambda: (TOF(0.05).update, lambda k: (k % 20 < 5, k * H)),
    "TP": lambda: (TP(0.05).update, lambda k: (k % 20 < 3, k * H)),
    "R_TRIG": lambda: (R_TRIG().update, lambda k: (k % 3 == 0,)),
    "F_TRIG": lambda: (F_TRIG().update, lambda k: (k % 3 == 0,)),
    "SR": lambda: (SR().update, lambda k: (k % 5 == 0, k % 7 == 0)),
    "RS": lambda: (RS().update, lambda k: (k % 5 == 0, k % 7 == 0)),
    "CTU": lambda: (CTU(100).update, lambda k: (k % 2 == 0, k % 1000 == 0)),
    "CTD": lambda: (CTD(100).update, lambda k: (k % 2 == 0, k % 1000 == 0)),
    "CTUD": lambda: (CTUD(100).update, lambda k: (k % 2 == 0, k % 3 == 0, k % 1000 == 0, False)),
    "HYSTERESIS": lambda: (Hysteresis(-0.5, 0.5).update, lambda k: (math.sin(0.01 * k),)),
    "LIMIT": lambda: (Limit(-0.5, 0.5).update, lambda k: (math.sin(0.01 * k),)),
    "LIMITALARM": lambda: (LimitAlarm(-0.5, 0.5).update, lambda k: (math.sin(0.01 * k),)),
    "DEADBAND": lambda: (Deadband(0.1).update, lambda k: (math.sin(0.01 * k),)),
    "RAMP": lambda: (Ramp(1.0, 2.0).update, lambda k: (math.sin(0.01 * k), H)),
    "LAG": lambda: (FirstOrderLag(0.1).update, lambda k: (math.sin(0.01 * k), H)),
    "MOVING_AVERAGE": lambda: (MovingAverage(16).update, lambda k: (math.sin(0.01 * k),)),
    "INTEGRAL": lambda: (Integral(1.0, low=-1.0, high=1.0).update, lambda k: (math.sin(0.01 * k), H)),
    "DERIVATIVE": lambda: (Derivative(1.0, 0.02).update, lambda k: (math.sin(0.01 * k), H)),
    "RLS": lambda: (LeastSquares(1.0, forgetting=0.99, prior_weight=1.0).update,
                    lambda k: (math.sin(0.01 * k), 2.0 * math.sin(0.01 * k))),
    "PID": lambda: (Pid(gain=2.0, integral_time=0.5, derivative_time=0.05, derivative_filter=10.0, output_low=-1.0,
                        output_high=1.0, anti_windup="back-calculation").update,
                    lambda k: (1.0, math.sin(0.01 * k), H, 0.1)),
    "PID(190)": lambda: (Pid190(Pid190Words(set_value=2048, proportional_band=500, integral_constant=100,
                                            derivative_constant=5)).execute,
                         lambda k: (k % 2000 > 10, 2048.0 + 500.0 * math.sin(0.01 * k), H)),
    "SCL": lambda: (LinearScale(0.0, 0.0, 4095.0, 10.0, result_range=(0.0, 10.0)).update,
                    lambda k: (4095.0 * math.sin(0.01 * k),)),
    "pulse": lambda: (PulseScaling(4095.0, 0.0, 7500.0).update, lambda k: (2048.0 + 2000.0 * math.sin(0.01 * k),)),
    "zoning": lambda: (Zoning(math.pi / 4, 0.05).update, lambda k: (2.0 * math.sin(0.01 * k), k * H)),
    "SEL": lambda: (select, lambda k: (k % 2 == 0, 1.0, 2.0)),
    "MUX": lambda: (mux, lambda k: (k % 4, (1.0, 2.0, 3.0))),
    "LIMIT()": lambda: (limit, lambda k: (-0.5, math.sin(0.01 * k), 0.5)),
    "MIN": lambda: (minimum, lambda k: (math.sin(0.01 * k), 0.0)),
    "MAX": lambda: (maximum, lambda k: (math.sin(0.01 * k), 0.0)),
}


@pytest.mark.parametrize("name", sorted(CALLS))
def test_block_allocates_nothing_per_scan(name):
    call, arguments = CALLS[name]()
    inputs = [arguments(k) for k in range(SCANS)]  # prepared before measuring
    for args in inputs[:100]:
        call(*args)  # warm: any first-call set-up happens here
    tracemalloc.start()
    try:
        before, _ = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        for args in inputs:
            call(*args)
        after, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert after - before <= 256, f"{name} kept {after - before} bytes over {SCANS} scans"
    assert peak - before <= 512, f"{name} needed {peak - before} bytes at once"
