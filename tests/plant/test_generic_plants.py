"""The generic plants against analytic responses: lag, integrator, dead time, rate limit, TF vs SS, discrete SS."""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest

from rtctl.errors import FieldError
from rtctl.plant.block_diagram import BlockDiagram
from rtctl.plant.block_diagram_params import Block, Params as BlockParams
from rtctl.plant.model import integrate
from rtctl.plant.state_space import Params as SSParams
from rtctl.plant.state_space import StateSpace
from rtctl.plant.transfer_function import Params as TFParams
from rtctl.plant.transfer_function import Path as TFPath
from rtctl.plant.transfer_function import TransferFunction


def run(model, u_of_t, duration: float, period: float = 0.01, max_step: float = 1e-3, x0=None):
    """(t, measured outputs) sampled each ``period`` s, the input held over each period (as the sim backend does)."""
    x = list(x0 or [0.0] * len(model.state_names))
    t, times, outputs = 0.0, [0.0], [model.measure(x, u_of_t(0.0))]
    for k in range(int(round(duration / period))):
        u = u_of_t(t)
        x = integrate(model, t, x, u, period, max_step)
        t = (k + 1) * period
        times.append(t)
        outputs.append(model.measure(x, u_of_t(t)))
    return np.array(times), np.array(outputs)


def diagram(*blocks, inputs=("u",), outputs=("y",)) -> BlockDiagram:
    return BlockDiagram(BlockParams(inputs=inputs, outputs=outputs,
                                    blocks=tuple(Block(**b) for b in blocks)))


def test_first_order_lag_step_is_one_minus_exp():
    model = diagram({"name": "y", "type": "lag", "input": "u", "params": {"time_constant": "0.5 s", "gain": 2.0}})
    t, y = run(model, lambda t: [1.0], 3.0)
    np.testing.assert_allclose(y[:, 0], 2.0 * (1.0 - np.exp(-t / 0.5)), atol=1e-9)
    assert model.state_names == ("y",)


def test_integrator_ramps_and_stops_at_its_limit():
    model = diagram({"name": "y", "type": "integrator", "input": "u", "params": {"gain": 0.5, "high": 1.0}})
    t, y = run(model, lambda t: [2.0], 2.0)
    np.testing.assert_allclose(y[:, 0], np.minimum(t, 1.0), atol=1e-9)


def test_dead_time_shifts_its_input():
    delay = 0.25
    model = diagram({"name": "x", "type": "integrator", "input": "u"},
                    {"name": "y", "type": "dead_time", "input": "x", "params": {"delay": f"{delay * 1e3:g} ms"}},
                    outputs=("x", "y"))
    t, y = run(model, lambda t: [math.cos(t)], 3.0)
    shift = int(round(delay / 0.01))
    np.testing.assert_allclose(y[shift:, 1], y[:-shift, 0], atol=1e-12)   # y(t) = x(t - delay)
    assert np.all(y[:shift, 1] == 0.0)
    assert y[-1, 0] == pytest.approx(math.sin(3.0), abs=0.01)   # the input is cos held over 10 ms


def test_dead_time_holds_its_first_input_before_the_delay_unless_given_an_initial():
    held = diagram({"name": "y", "type": "dead_time", "input": "u", "params": {"delay": 0.1}})
    _, y = run(held, lambda t: [3.0 if t < 0.5 else 5.0], 1.0)
    assert y[0, 0] == 3.0 and y[55, 0] == 3.0 and y[-1, 0] == 5.0
    given = diagram({"name": "y", "type": "dead_time", "input": "u", "params": {"delay": 0.1, "initial": -1.0}})
    _, y = run(given, lambda t: [3.0], 0.2)
    assert y[5, 0] == -1.0 and y[-1, 0] == 3.0


def test_rate_limit_ramps_at_its_rising_and_falling_slopes():
    model = diagram({"name": "y", "type": "rate_limit", "input": "u", "params": {"rising": 2.0, "falling": 4.0}})
    t, y = run(model, lambda t: [1.0 if t < 1.0 else 0.0], 2.0)
    rising = t <= 1.0
    np.testing.assert_allclose(y[rising, 0], np.minimum(2.0 * t[rising], 1.0), atol=1e-9)
    falling = t > 1.0
    np.testing.assert_allclose(y[falling, 0], np.maximum(1.0 - 4.0 * (t[falling] - 1.0), 0.0), atol=1e-9)


def test_sum_saturation_and_gain_feed_a_loop_closed_through_an_integrator():
    # y' = sat(r - y) with unit gain: from y = 0 to r = 3 it first ramps at the limit 1, then decays as exp(-t)
    model = diagram({"name": "e", "type": "sum", "inputs": ["u", "-y"]},
                    {"name": "s", "type": "saturation", "input": "e", "params": {"low": -1, "high": 1}},
                    {"name": "k", "type": "gain", "input": "s", "params": {"gain": 1.0}},
                    {"name": "y", "type": "integrator", "input": "k"})
    t, y = run(model, lambda t: [3.0], 5.0)
    expected = np.where(t <= 2.0, t, 3.0 - np.exp(-(t - 2.0)))
    np.testing.assert_allclose(y[:, 0], expected, atol=2e-3)  # the kink at t = 2 s falls inside one RK4 step


def test_block_diagram_linear_model_is_exact_for_lag_and_integrator():
    model = diagram({"name": "v", "type": "lag", "input": "u", "params": {"time_constant": 0.5, "gain": 4.0}},
                    {"name": "n", "type": "sum", "inputs": ["v", "-leak"]},
                    {"name": "leak", "type": "gain", "input": "y", "params": {"gain": 0.2}},
                    {"name": "y", "type": "integrator", "input": "n", "params": {"gain": 3.0}})
    A, B = model.linear_model()
    np.testing.assert_allclose(A, [[-2.0, 0.0], [3.0, -0.6]], atol=1e-8)
    np.testing.assert_allclose(B, [[8.0], [0.0]], atol=1e-8)


def test_transfer_function_matches_its_analytic_frequency_response_and_state_space_twin():
    num, den = (2.0, 6.0), (1.0, 0.8, 4.0)         # (2 s + 6) / (s^2 + 0.8 s + 4)
    tf = TransferFunction(TFParams(inputs=("u",), outputs=("y",),
                                   paths=(TFPath(input="u", output="y", numerator=num, denominator=den),)))
    assert tf.state_names == ("u_to_y.x1", "u_to_y.x2")
    A, B = tf.linear_model()
    C, D = tf.output_matrices()
    for w in (0.1, 1.0, 2.0, 10.0):
        s = 1j * w
        g_tf = (num[0] * s + num[1]) / (s * s + den[1] * s + den[2])
        g_ss = (C @ np.linalg.solve(s * np.eye(2) - A, B) + D)[0, 0]
        assert cmath.isclose(g_ss, g_tf, rel_tol=1e-12)
    twin = StateSpace(SSParams(states=("a", "b"), inputs=("u",), outputs=("y",), a=tuple(map(tuple, A)),
                               b=tuple(map(tuple, B)), c=tuple(map(tuple, C))))
    _, y_tf = run(tf, lambda t: [1.0], 4.0)
    _, y_ss = run(twin, lambda t: [1.0], 4.0)
    np.testing.assert_allclose(y_tf, y_ss, atol=1e-12)
    assert (-C @ np.linalg.solve(A, B) + D)[0, 0] == pytest.approx(6.0 / 4.0, rel=1e-12)   # the DC gain


def test_transfer_function_sums_paths_into_one_output_and_passes_a_biproper_feedthrough():
    tf = TransferFunction(TFParams(inputs=("a", "b"), outputs=("y",), paths=(
        TFPath(input="a", output="y", numerator=(1.0,), denominator=(0.5, 1.0)),
        TFPath(input="b", output="y", numerator=(3.0, 0.0), denominator=(1.0, 2.0)))))   # 3 s / (s + 2)
    t, y = run(tf, lambda t: [1.0, 1.0], 2.0)
    np.testing.assert_allclose(y[1:, 0], (1 - np.exp(-t[1:] / 0.5)) + 3.0 * np.exp(-2.0 * t[1:]), atol=1e-9)


def test_discrete_state_space_advances_at_its_samples_and_holds_between():
    model = StateSpace(SSParams(states=("x",), inputs=("u",), outputs=("y",), a=((0.5,),), b=((1.0,),),
                                c=((2.0,),), d=((0.1,),), sample_period=0.1))
    t, y = run(model, lambda t: [1.0 if t < 0.45 else 0.0], 1.0, period=0.01)
    x, expected = 0.0, []
    for k in range(11):                       # x[k+1] = 0.5 x[k] + u[k], u[k] the input over [kT, (k+1)T)
        expected.append(x)
        x = 0.5 * x + (1.0 if k * 0.1 < 0.45 else 0.0)
    for i, ti in enumerate(t):
        k = int(math.floor(ti / 0.1 + 1e-9))
        u = 1.0 if ti < 0.45 else 0.0
        assert y[i, 0] == pytest.approx(2.0 * expected[k] + 0.1 * u, abs=1e-12), ti


@pytest.mark.parametrize("change, key, message", [
    ({"b": ((1.0, 0.0),)}, ("b",), "expected a 1x1 matrix (1 states x 1 inputs), found <1x2>"),
    ({"a": ((1.0,), (1.0, 2.0))}, ("a",), "ragged rows"),
    ({"c": ((1.0,), (2.0,))}, ("c",), "expected a 1x1 matrix (1 outputs x 1 states), found <2x1>"),
    ({"states": ("x", "x"), "a": ((0.0, 0.0), (0.0, 0.0)), "b": ((0.0,), (0.0,)), "c": ((1.0, 0.0),)},
     ("states", 1), "unique state names"),
])
def test_state_space_refuses_bad_shapes_naming_the_matrix(change, key, message):
    base = dict(states=("x",), inputs=("u",), outputs=("y",), a=((0.0,),), b=((1.0,),), c=((1.0,),))
    with pytest.raises(FieldError) as caught:
        SSParams(**{**base, **change})
    assert caught.value.key == key and message in str(caught.value)


def test_block_diagram_refuses_an_algebraic_loop_naming_its_blocks():
    with pytest.raises(FieldError) as caught:
        BlockParams(inputs=("u",), outputs=("b",), blocks=(
            Block(name="a", type="sum", inputs=("u", "-c")), Block(name="b", type="gain", input="a"),
            Block(name="c", type="saturation", input="b", params={"low": -1, "high": 1})))
    assert "no algebraic loop" in str(caught.value)
    assert "a <- c <- b <- a" in str(caught.value)


@pytest.mark.parametrize("blocks, key, message", [
    ([{"name": "y", "type": "gain", "input": "w"}], ("blocks", 0, "input"), "expected a signal (u, y), found 'w'"),
    ([{"name": "y", "type": "lag", "input": "u"}], ("params", "time_constant"), "a lag block needs it"),
    ([{"name": "y", "type": "lag", "input": "u", "params": {"time_constant": "3 V"}}], ("params", "time_constant"),
     "a unit of s"),
    ([{"name": "y", "type": "gain", "input": "u", "params": {"gian": 2}}], ("params", "gian"), "(gain)"),
    ([{"name": "y", "type": "sum", "input": "u"}], ("inputs",), "a sum block's list of inputs"),
    ([{"name": "u", "type": "gain", "input": "u"}], ("blocks", 0, "name"), "a name no input or other block has"),
])
def test_block_diagram_refuses_unknown_signals_and_bad_params(blocks, key, message):
    with pytest.raises(FieldError) as caught:
        BlockParams(inputs=("u",), outputs=("y",), blocks=tuple(Block(**b) for b in blocks))
    assert caught.value.key == key and message in str(caught.value)


def test_transfer_function_refuses_an_improper_path():
    with pytest.raises(FieldError) as caught:
        TFParams(inputs=("u",), outputs=("y",),
                 paths=(TFPath(input="u", output="y", numerator=(1.0, 0.0, 0.0), denominator=(1.0, 1.0)),))
    assert caught.value.key == ("paths", 0, "numerator") and "proper" in str(caught.value)


def test_a_block_parameter_changes_during_a_run_and_a_bad_value_is_refused():
    model = diagram({"name": "x", "type": "integrator", "input": "u", "params": {"high": 10.0}},
                    {"name": "y", "type": "dead_time", "input": "x", "params": {"delay": 0.05}})
    assert model.parameter_names == ("x.gain", "x.low", "x.high", "y.delay", "y.initial")
    _, y = run(model, lambda t: [1.0], 0.5)
    model.set_parameter("x.gain", 3.0)            # from t = 0.5 s the ramp is three times as steep
    x = [float(y[-1, 0]) + 0.05]
    for k in range(50):
        x = integrate(model, 0.5 + k * 0.01, x, [1.0], 0.01, 1e-3)
    assert model.parameter("x.gain") == 3.0
    assert x[0] == pytest.approx(0.5 + 3.0 * 0.5, abs=1e-9)
    assert model.measure(x, [1.0])[0] == pytest.approx(2.0 - 3.0 * 0.05, abs=1e-9)   # the delay's record carried on
    with pytest.raises(Exception, match=r"plant parameter y\.delay: expected a value > 0, found -1"):
        model.check_parameter("y.delay", -1.0)
    with pytest.raises(KeyError, match="x.gain, x.low"):
        model.parameter("x.time_constant")
