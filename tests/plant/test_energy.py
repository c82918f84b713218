"""Energy conservation of the three plant models without damping and input (RK4, 1 ms, 10 s)."""

from __future__ import annotations

import math
import types

import pytest

from rtctl.machines.cp1h_cart.servo_cart_pole import ServoCartPole
from rtctl.machines.gobilda_cart.motor_cart_pole import MotorCartPole
from rtctl.machines.quanser_rip.rotary_pendulum import RotaryPendulum
from rtctl.plant.model import rk4_step

STEP = 1e-3
DURATION = 10.0
#: largest |E(t) − E(0)| / |E(0)| over the run, as measured: servo cart 1.5e-11,
#: motor cart 1.3e-12, rotary pendulum 1.7e-10; the bound leaves a margin
DRIFT_BOUND = 1e-8


def _largest_drift(model, x0, u, dynamics=None) -> tuple[float, list[float]]:
    """Integrate ``dynamics`` (default the model) and measure ``model.energy`` along the way."""
    x = list(x0)
    e0 = model.energy(x)
    worst = 0.0
    for n in range(int(round(DURATION / STEP))):
        x = rk4_step(dynamics or model, n * STEP, x, u, STEP)
        worst = max(worst, abs(model.energy(x) - e0))
    return worst / abs(e0), x


def test_servo_cart_free_mechanics_conserve_energy():
    # the drive's velocity loop is a damper; eqs. (17a)-(17b) with F = 0, no friction, are not
    model = ServoCartPole(ServoCartPole.Params(cart_friction=0.0, pivot_damping=0.0))
    free = types.SimpleNamespace(derivatives=lambda t, x, u: model.cart_pole_derivatives(x, 0.0),
                                 constrain=lambda x: x)
    x0 = [0.0, 2.5, 0.0, 0.0]  # 143 deg from upright: swings through hanging
    drift, x = _largest_drift(model, x0, [0.0, 0.0], free)
    assert drift < DRIFT_BOUND
    # it really moved: the pendulum swings and the cart recoils
    assert abs(x[3]) > 0.1 and abs(x[2]) > 1e-3


def test_motor_cart_without_back_emf_conserves_energy():
    model = MotorCartPole(MotorCartPole.Params(back_emf_constant=0.0))
    drift, x = _largest_drift(model, [0.0, 2.5, 0.0, 0.0], [0.0])
    assert drift < DRIFT_BOUND
    assert abs(x[1] - 2.5) > 0.1


def test_rotary_pendulum_without_back_emf_conserves_energy():
    model = RotaryPendulum(RotaryPendulum.Params(back_emf_constant=0.0))
    # large angle and an arm spin, so the centrifugal and Coriolis terms work
    drift, x = _largest_drift(model, [0.0, 2.5, 3.0, 0.0], [0.0])
    assert drift < DRIFT_BOUND
    assert abs(x[0]) > 1.0


@pytest.mark.parametrize("cls, u", [(MotorCartPole, [0.0]), (RotaryPendulum, [0.0])])
def test_back_emf_dissipates_energy(cls, u):
    model = cls()
    x = [0.0, 2.5, 0.5, 0.0]
    e0 = model.energy(x)
    for n in range(2000):
        x = rk4_step(model, n * STEP, x, u, STEP)
    assert model.energy(x) < e0


def test_servo_drive_at_zero_command_dissipates_energy():
    model = ServoCartPole()
    x = [0.0, 2.5, 0.2, 0.0]
    e0 = model.energy(x)
    for n in range(2000):
        x = rk4_step(model, n * STEP, x, [0.0, 0.0], STEP)
    assert model.energy(x) < e0
    assert math.isfinite(x[1])
