"""The seed's literal flow (``plc-flow-seed``) runs the profile's travel guard too (issue 24, same helper).

Seed 000's Fig. 5 flow never swings the pendulum up on this rail: from
hanging at rest its pendulum-region PID(190) drives the cart to the rail.
The position threshold (``travel_limit``, 240 mm) used to fault there; now
the cart axis's TravelGuard trips first, on its stopping point, brakes the
pulses and faults, and the plant on the safe outputs stays inside 240 mm.
"""

import rtctl.testing
from rtctl.blocks.travel_guard import TRAVEL_GUARD
from tests.machines.cp1h_cart.test_travel_guard import _coast


def test_the_seed_flow_runs_into_the_travel_guard_not_the_position_threshold():
    with rtctl.testing.session("cp1h-cart", "plc-flow-seed") as s:
        assert s.program.travel_axes() == ("cart_position",)
        s.step_for(20.0)
        assert s.state == "fault" and s.fault == TRAVEL_GUARD
        guard = s.program.guard
        assert guard.tripped and abs(guard.trip_position) < 0.24 and abs(guard.trip_speed) > 0.1
        assert _coast(s) < 0.24
