"""End stops, measurement conventions, the drive, motor current and online parameter changes."""

from __future__ import annotations

import dataclasses
import math

import pytest

from rtctl.errors import ConfigError
from rtctl.machines.cp1h_cart.servo_cart_pole import ServoCartPole
from rtctl.machines.gobilda_cart.motor_cart_pole import MotorCartPole
from rtctl.machines.quanser_rip.rotary_pendulum import RotaryPendulum
from rtctl.plant.model import integrate, rk4_step

MODELS = (ServoCartPole, MotorCartPole, RotaryPendulum)


# ---------------------------------------------------------------- servo cart

def test_cart_driven_into_the_end_stop_stops_there_and_reports_it():
    model = ServoCartPole()
    half = model.params.travel_half_range
    x = [0.0, 0.0, 0.0, 0.0]
    u = [100_000.0, 0.0]  # 0.4 m/s toward +x
    t = 0.0
    for _ in range(2000):  # 2 s: 0.8 m of command, far past the 0.25 m stop
        x = integrate(model, t, x, u, 1e-3, 1e-3)
        t += 1e-3
        assert x[0] <= half
    assert x[0] == half
    assert x[2] == 0.0
    assert model.measure(x, u)[2] == 1.0
    # driven back, it leaves the stop
    for _ in range(100):
        x = integrate(model, t, x, [100_000.0, 1.0], 1e-3, 1e-3)
        t += 1e-3
    assert x[0] < half and x[2] < 0.0
    assert model.measure(x, u)[2] == 0.0


def test_negative_end_stop_and_the_alternative_rail_reading():
    model = ServoCartPole(ServoCartPole.Params(travel_half_range=(0.500 - 0.300) / 2))
    x = integrate(model, 0.0, [0.0, 0.0, 0.0, 0.0], [100_000.0, 1.0], 1.0, 1e-3)
    assert x[0] == -0.1 and x[2] == 0.0
    assert model.measure(x, [0.0, 0.0])[2] == 1.0


def test_end_stop_impact_keeps_the_pendulum_generalised_momentum():
    model = ServoCartPole()
    p = model.params
    half = p.travel_half_range
    x = [half + 1e-4, 0.3, 0.2, -0.5]  # just past the stop, moving into it
    ml, j = p.pendulum_mass * p.pendulum_com_distance, p.pendulum_inertia + p.pendulum_mass * p.pendulum_com_distance ** 2
    before = j * x[3] + ml * math.cos(x[1]) * x[2]
    after_state = model.constrain(list(x))
    assert after_state[0] == half and after_state[2] == 0.0
    assert j * after_state[3] == pytest.approx(before, rel=1e-12)
    # moving away from the stop: only the position is clamped
    away = model.constrain([half + 1e-4, 0.3, -0.2, -0.5])
    assert away == [half, 0.3, -0.2, -0.5]


def test_drive_force_is_limited():
    model = ServoCartPole()
    # full speed forward (2 m/s, the motor's limit) while the cart runs backward at 1.5 m/s: 3.5 m/s × 97.8 N·s/m > 150 N
    assert model.drive_force([0.0, 0.0, -1.5, 0.0], [100_000.0, 0.0]) == model.params.force_limit
    assert model.drive_force([0.0, 0.0, 1.5, 0.0], [100_000.0, 1.0]) == -model.params.force_limit
    small = model.drive_force([0.0, 0.0, 0.0, 0.0], [100.0, 0.0])
    assert small == pytest.approx(model.drive_gain * 100.0 * 0.04 / 1000, rel=1e-12)


def test_commanded_speed_stops_at_the_motor_speed_limit():
    model = ServoCartPole()
    assert model.speed_limit == pytest.approx(3000 / 60 * 0.04)  # 2 m/s
    assert model.commanded_speed([40_000.0, 0.0]) == pytest.approx(1.6)
    assert model.commanded_speed([100_000.0, 0.0]) == pytest.approx(2.0)
    assert model.commanded_speed([100_000.0, 1.0]) == pytest.approx(-2.0)


def test_cart_follows_the_commanded_speed_with_the_drive_time_constant():
    model = ServoCartPole(ServoCartPole.Params(pendulum_mass=1e-6, cart_friction=0.0))
    u = [500.0, 0.0]  # 0.02 m/s
    tau = model.params.drive_time_constant
    x = integrate(model, 0.0, [0.0, 0.0, 0.0, 0.0], u, tau, 1e-4)
    assert x[2] == pytest.approx(0.02 * (1 - math.exp(-1)), rel=1e-3)


@pytest.mark.parametrize("theta, wrapped", [
    (0.1, 0.1), (math.pi, math.pi), (-math.pi, math.pi), (1.5 * math.pi, -0.5 * math.pi),
    (-1.5 * math.pi, 0.5 * math.pi), (4 * math.pi + 0.2, 0.2), (-3.0, -3.0)])
def test_servo_cart_angle_is_wrapped_like_an_absolute_sensor(theta, wrapped):
    measured = ServoCartPole().measure([0.01, theta, 0.0, 0.0], [0.0, 0.0])
    assert measured[0] == 0.01
    assert measured[1] == pytest.approx(wrapped, abs=1e-12)
    assert -math.pi < measured[1] <= math.pi
    assert measured[2] == 0.0


# ---------------------------------------------------------------- rotary pendulum

def test_rotary_measured_pendulum_angle_is_state_plus_pi_unwrapped():
    model = RotaryPendulum()
    for theta in (0.0, 0.05, -0.05, 3.5, -7.0):
        measured = model.measure([0.3, theta, 1.0, 2.0], [5.0])
        assert measured[1] == theta + math.pi
        assert measured[0] == 0.3 and measured[2] == 1.0 and measured[3] == 2.0
    assert model.measure([0.0, 0.0, 0.0, 0.0], [0.0])[1] == math.pi  # upright reads π


def test_rotary_hanging_is_stable_and_upright_falls():
    model = RotaryPendulum()
    hanging = integrate(model, 0.0, [0.0, math.pi - 0.1, 0.0, 0.0], [0.0], 2.0, 1e-3)
    assert abs(hanging[1] - math.pi) < 0.2
    upright = integrate(model, 0.0, [0.0, 0.05, 0.0, 0.0], [0.0], 1.0, 1e-3)
    assert abs(upright[1]) > 1.0


def test_rotary_motor_current_and_torque_direction():
    model = RotaryPendulum()
    assert model.measure([0.0, 0.0, 10.0, 0.0], [5.0])[4] == pytest.approx((5.0 - 0.028 * 10.0) / 3.30)
    assert model.motor_current([0.0, 0.0, 10.0, 0.0], [5.0]) == pytest.approx((5.0 - 0.28) / 3.30)
    # positive voltage accelerates the arm positively (b1 > 0)
    assert model.derivatives(0.0, [0.0, 0.0, 0.0, 0.0], [1.0])[2] > 0


# ---------------------------------------------------------------- motor cart

def test_motor_cart_current_uses_the_motor_shaft_speed():
    model = MotorCartPole()
    x = [0.0, 0.0, 0.1, 0.0]
    emf = 0.0186 * 26.9 * 0.1 / 0.006
    assert model.motor_current(x, [12.0]) == pytest.approx((12.0 - emf) / 1.3, rel=1e-12)
    assert model.measure(x, [12.0])[4] == model.motor_current(x, [12.0])
    assert model.electrical_power(x, [12.0]) == pytest.approx(12.0 * (12.0 - emf) / 1.3, rel=1e-12)
    assert model.measure(x, [12.0])[:4] == x


def test_motor_cart_no_load_speed_matches_the_gobilda_rating():
    # 12 V, pendulum hanging and still: steady speed b u / c, about the 223 rpm rating
    model = MotorCartPole()
    x = integrate(model, 0.0, [0.0, math.pi, 0.0, 0.0], [12.0], 0.5, 1e-3)
    rpm = x[2] / 0.006 * 60 / (2 * math.pi)
    assert rpm == pytest.approx(12.0 / (0.0186 * 26.9) * 60 / (2 * math.pi), rel=1e-3)
    assert 200 < rpm < 240
    # the undamped hanging pendulum still sways a little: a few mA of a 9 A stall current
    assert model.motor_current(x, [12.0]) == pytest.approx(0.0, abs=1e-2)


# ---------------------------------------------------------------- parameters

@pytest.mark.parametrize("cls", MODELS)
def test_every_parameter_can_change_online(cls):
    model = cls()
    x, u = [0.01, 0.2, 0.1, -0.3], [1000.0, 0.0][: len(cls.input_names)]
    for field in dataclasses.fields(cls.Params):
        old = model.parameter(field.name)
        new = old * 1.25 if old else 0.01
        before = model.derivatives(0.0, x, u)
        model.set_parameter(field.name, new)
        assert model.parameter(field.name) == new
        assert getattr(model.params, field.name) == new
        fresh = cls(dataclasses.replace(model.params))
        assert model.derivatives(0.0, x, u) == fresh.derivatives(0.0, x, u)
        assert model.linear_model()[0].tolist() == fresh.linear_model()[0].tolist()
        model.set_parameter(field.name, old)
        assert model.derivatives(0.0, x, u) == before


def test_pendulum_mass_change_changes_the_rotary_dynamics():
    model = RotaryPendulum()
    before = model.derivatives(0.0, [0.0, 0.1, 0.0, 0.0], [0.0])
    model.set_parameter("pendulum_mass", model.parameter("pendulum_mass") + 0.1)
    assert model.parameter("pendulum_mass") == pytest.approx(0.127)
    assert model.derivatives(0.0, [0.0, 0.1, 0.0, 0.0], [0.0]) != before


@pytest.mark.parametrize("cls", MODELS)
def test_unknown_and_out_of_range_parameters_are_refused(cls):
    model = cls()
    with pytest.raises(KeyError, match="no parameter 'rotor_colour'"):
        model.set_parameter("rotor_colour", 1.0)
    with pytest.raises(KeyError):
        model.parameter("rotor_colour")
    with pytest.raises(ConfigError, match="pendulum_mass: expected > 0.0, found -0.1"):
        model.set_parameter("pendulum_mass", -0.1)
    assert model.parameter("pendulum_mass") > 0


def test_rk4_step_keeps_plain_float_lists():
    model = RotaryPendulum()
    x = rk4_step(model, 0.0, [0.0, 0.1, 0.0, 0.0], [1.0], 1e-3)
    assert type(x) is list and all(type(v) is float for v in x)


# ---------------------------------------------------------------- fused steps

def test_rotary_pendulum_fused_step_is_bit_identical_to_rk4_over_its_derivatives():
    import random

    model = RotaryPendulum()
    rng = random.Random(5)
    for _ in range(500):
        x = [rng.uniform(-3.0, 3.0), rng.uniform(-7.0, 7.0), rng.uniform(-40.0, 40.0), rng.uniform(-60.0, 60.0)]
        u = [rng.uniform(-30.0, 30.0)]
        h = rng.choice((1e-3, 1e-4, 2.5e-3))
        expected = rk4_step(model, 0.0, list(x), u, h)
        assert model.step(0.0, list(x), u, h) == expected
        assert [v.hex() for v in model.step(0.0, list(x), u, h)] == [v.hex() for v in expected]


def test_a_subclass_with_its_own_equations_falls_back_to_the_generic_step():
    from rtctl.plant.model import PlantModel

    class Damped(RotaryPendulum):
        def derivatives(self, t, x, u):
            d = super().derivatives(t, x, u)
            return [d[0], d[1], d[2] - x[2], d[3]]

    model = Damped()
    assert type(model).step is PlantModel.step and RotaryPendulum.step is not PlantModel.step
    assert integrate(model, 0.0, [0.0, 0.1, 1.0, 0.0], [0.0], 1e-3, 1e-3) == rk4_step(
        model, 0.0, [0.0, 0.1, 1.0, 0.0], [0.0], 1e-3)
