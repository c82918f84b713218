"""cp1h-cart's braking-distance travel guard: the cart driven at the drive's 2 m/s toward the rail stops before it.

The scenario is the fuzzing round's (issue 24): the angle PID(190)'s SV word
set to 0 or 65535 (now refused at the HMI, here set on the program itself),
the pendulum falls, the summed MV saturates at frequency_max = 2 m/s and the
cart runs for the rail.  The position threshold alone faulted at 240 mm with
the cart at ~1.5 m/s and let it reach the end stop at 250 mm.  The guard trips
while the stopping distance still fits, brakes at the profile's deceleration
and faults; the plant, left on the safe outputs, must stay inside 240 mm.
"""

import math

import pytest

import rtctl.testing
from rtctl.blocks.travel_guard import TRAVEL_GUARD

#: half a second of the plant on the safe outputs after the fault, s
COAST = 0.5


def _coast(session) -> float:
    """Largest |cart position| (m) while the plant runs COAST s on the safe outputs (0 Hz) from its state now."""
    plant = session.plant
    x = [session.states[name] for name in plant.state_names]
    peak = abs(x[0])
    step = 1e-4
    for _ in range(int(COAST / step)):
        d = plant.derivatives(0.0, x, [0.0, 0.0])
        x = plant.constrain([a + step * b for a, b in zip(x, d)])
        peak = max(peak, abs(x[0]))
    assert abs(x[2]) < 0.1       # stopped (the falling pendulum still rocks the cart a little)
    return peak


@pytest.mark.parametrize("word", [0, 65535])
def test_the_cart_chasing_a_falling_pendulum_at_2_m_s_stops_inside_the_travel(word):
    with rtctl.testing.session("cp1h-cart") as s:
        s.step_for(6.0)                            # balanced
        s.set_parameters(**{"angle.set_value": word})
        assert s.step_for(4.0) < 400              # it faulted
        assert s.state == "fault" and TRAVEL_GUARD in s.fault
        guard = s.program.guard
        assert abs(guard.trip_speed) > 1.5          # it was running at the drive's speed when it tripped
        assert abs(s.states["cart_velocity"]) < abs(guard.trip_speed) / 2    # and braking when it went safe
        assert math.isfinite(guard.trip_position) and abs(guard.trip_position) < 0.2
        assert _coast(s) < 0.24                   # stopped before the 240 mm limit, 10 mm before the end stops
