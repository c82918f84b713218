"""A set-point write larger than ``max_step``: refused, or ramped at max_step per second (``on_large_step``).

cp1h-cart's cart_SV (max_step 50 mm) on the simulated clock (rtctl.testing):
with ``on_large_step: ramp`` a 100 mm write moves the cart PID(190)'s set
point at 50 mm/s, one step per scan, and reaches it 2 s later without the
travel guard tripping; with the default ``refuse`` the same write is refused.
"""

from __future__ import annotations

import pytest

import rtctl.testing
from rtctl.errors import ConfigError
from rtctl.profile.loader import load_profile
from rtctl.scan.lifecycle import Mailbox
from tests.conftest import REPO

CP1H_CART = (REPO / "firmware_profiles" / "cp1h-cart.yaml").read_text()
CART_SV = "max_step: 50 mm, within"
#: one SV word of the cart PID(190): 500 mm over 65535 counts, m
WORD = 0.5 / 65535


def _ramped(write_profile):
    assert CART_SV in CP1H_CART
    return write_profile(CP1H_CART.replace(CART_SV, "max_step: 50 mm, on_large_step: ramp, within", 1))


def test_a_100_mm_write_ramps_at_50_mm_s_and_the_cart_never_trips_the_guard(write_profile):
    with rtctl.testing.session(str(_ramped(write_profile))) as s:
        s.step_for(6.0)                                       # balanced, set point 0
        start = s.parameters()["setpoint.cart"]
        s.set_parameters(**{"setpoint.cart": 0.1})
        assert s.parameters()["setpoint.cart"] == start       # the program has not seen the target yet
        t0, seen, peak = s.t, [], 0.0
        while s.t - t0 < 4.0:
            s.step()
            seen.append((s.t - t0, s.parameters()["setpoint.cart"]))
            peak = max(peak, abs(s.inputs["cart_position"]))
            assert s.state == "active" and not s.program.guard.tripped
        reached = next(t for t, v in seen if abs(v - 0.1) <= WORD)
        assert reached == pytest.approx(2.0, abs=0.02)        # 100 mm at 50 mm/s, on the scan's dt
        assert max(b - a for (_, a), (_, b) in zip(seen, seen[1:])) <= 0.05 * 0.01 + WORD   # one scan's step
        assert abs(s.inputs["cart_position"] - 0.1) < 0.01 and peak < 0.24   # it followed, inside the travel
        assert s.executor.mailbox.ramps == {}


def test_the_same_write_is_refused_by_default():
    with rtctl.testing.session("cp1h-cart") as s:
        s.step_for(6.0)
        with pytest.raises(ConfigError, match=r"cart_SV: a step of \+0\.09999.* larger than its max_step 0\.05 m"):
            s.set_parameters(**{"setpoint.cart": 0.1})
        s.step_for(1.0)
        assert abs(s.parameters()["setpoint.cart"]) <= WORD


class _Parameters:
    """A program's parameter access, for the mailbox alone: one parameter ``sv`` with a range."""

    def __init__(self) -> None:
        self.values = {"sv": 0.0}

    def set(self, name: str, value: float) -> None:
        if not -1.0 <= value <= 1.0:
            raise ConfigError(f"sv: {value:g} outside [-1, 1]")
        self.values[name] = value

    def current(self) -> dict[str, float]:
        return dict(self.values)


def test_the_audit_says_ramping_from_a_to_b_at_the_rate_and_a_new_write_ends_the_ramp():
    mailbox, program = Mailbox({"sv": (0.05, "cart_SV", "m", True)}), _Parameters()
    request = mailbox.post((("sv", 0.1),))
    mailbox.drain(0, program.set, program.current, 0.01)
    assert request.error is None and request.ramping == ["cart_SV: ramping from 0 to 0.1 m at 0.05 m/s"]
    mailbox.drain(1, program.set, program.current, 0.01)
    assert program.values["sv"] == pytest.approx(0.0005)      # one 10 ms scan at 50 mm/s
    again = mailbox.post((("sv", 0.01),))                     # within max_step of the present value: at once
    mailbox.drain(2, program.set, program.current, 0.01)
    assert again.ramping == [] and mailbox.ramps == {}
    assert program.values["sv"] == 0.01
    refused = mailbox.post((("sv", 5.0),))                    # a target the program refuses: no ramp starts
    mailbox.drain(3, program.set, program.current, 0.01)
    assert "outside [-1, 1]" in refused.error and mailbox.ramps == {} and program.values["sv"] == 0.01


def test_ramp_without_a_max_step_is_refused_at_load(write_profile):
    text = CP1H_CART.replace("writable: true, minimum: 0, maximum: 10, controllers",
                             "writable: true, minimum: 0, maximum: 10, on_large_step: ramp, controllers", 1)
    with pytest.raises(ConfigError, match=r"variant\.yaml:\d+: hmi\.registers\[\d+\]\.on_large_step: expected "
                                          r"refuse, or a max_step"):
        load_profile(str(write_profile(text)))
