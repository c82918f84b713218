"""cp1h-cart's fused RK4 step (ServoCartPole.step) against the generic rk4_step over its derivatives, bit for bit."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from rtctl.machines.cp1h_cart.servo_cart_pole import ServoCartPole
from rtctl.plant.model import PlantModel, rk4_step

MODEL = ServoCartPole()
HALF = MODEL.params.travel_half_range
#: pulse frequency at which the commanded speed reaches the motor's limit, Hz (50 kHz with the default gear)
LIMIT_HZ = MODEL.speed_limit / MODEL.speed_per_hz

POSITION = st.one_of(st.floats(-0.3, 0.3), st.sampled_from([HALF, -HALF, 0.0, -0.0]))
ANGLE = st.floats(-7.0, 7.0)
VELOCITY = st.one_of(st.floats(-3.0, 3.0), st.sampled_from([0.0, -0.0]))
RATE = st.floats(-60.0, 60.0)
FREQUENCY = st.one_of(st.floats(0.0, 120_000.0), st.sampled_from([0.0, LIMIT_HZ, 7_500.0]))
DIRECTION = st.one_of(st.sampled_from([0.0, 1.0, 0.5]), st.floats(0.0, 1.0))
STEP = st.one_of(st.sampled_from([1e-3, 1e-4, 2.5e-3, 1e-3 / 3.0]), st.floats(1e-6, 5e-3))
#: pivot damping (N·m·s/rad): 0 by default, which would hide the order of its product
DAMPING = st.sampled_from([0.0, 1e-3, 0.37])


def _bits(x: list[float]) -> list[str]:
    return [v.hex() for v in x]   # tells 0.0 from -0.0, which == does not


def _model(damping: float) -> ServoCartPole:
    model = ServoCartPole()
    assert type(model).step is not PlantModel.step, "no fused step: rk4_step would be compared with itself"
    model.set_parameter("pivot_damping", damping)
    return model


@settings(max_examples=400, deadline=None, derandomize=True)
@given(x=st.tuples(POSITION, ANGLE, VELOCITY, RATE), u=st.tuples(FREQUENCY, DIRECTION), h=STEP, damping=DAMPING)
def test_one_fused_step_is_bit_identical_to_rk4_over_derivatives(x, u, h, damping):
    model = _model(damping)
    expected = rk4_step(model, 0.0, list(x), list(u), h)
    state = list(x)
    got = model.step(0.0, state, list(u), h)
    assert got == expected and _bits(got) == _bits(expected)
    assert type(got) is list and all(type(v) is float for v in got)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(x=st.tuples(POSITION, ANGLE, VELOCITY, RATE), u=st.tuples(FREQUENCY, DIRECTION), h=STEP, damping=DAMPING)
def test_a_trajectory_into_an_end_stop_and_back_is_bit_identical(x, u, h, damping):
    """200 steps under ``u``, then 200 with the direction reversed: the stops' clamp and momentum transfer included."""
    model = _model(damping)
    generic, fused = list(x), list(x)
    back = [u[0], 1.0 - u[1]]
    for n in range(400):
        held = list(u) if n < 200 else back
        generic = rk4_step(model, n * h, generic, held, h)
        fused = model.step(n * h, fused, held, h)
        assert _bits(fused) == _bits(generic), f"step {n}"


def test_driven_into_the_stop_the_fused_step_clamps_as_the_generic_one():
    model = _model(0.0)
    generic, fused = [0.2, 0.3, 0.0, 0.0], [0.2, 0.3, 0.0, 0.0]
    for n in range(500):   # 0.5 s at 100 kHz (clamped to 2 m/s) toward +x, then the force limit back
        held = [100_000.0, 0.0 if n < 300 else 1.0]
        generic = rk4_step(model, n * 1e-3, generic, held, 1e-3)
        fused = model.step(n * 1e-3, fused, held, 1e-3)
        assert _bits(fused) == _bits(generic), f"step {n}"
        if n == 299:
            assert fused[0] == HALF and fused[2] == 0.0
    assert fused[0] < HALF
