"""TravelGuard: trip on |x| + v·t_r + v²/(2a) reaching the limit, brake at a, latch (rtctl/blocks/travel_guard.py)."""

import math

import pytest

from rtctl.blocks.travel_guard import TravelGuard
from rtctl.errors import ConfigError

DT = 0.01


def _run_at(guard: TravelGuard, speed: float, start: float = 0.0, scans: int = 1000) -> float:
    """Move at ``speed`` (m/s) from ``start`` until the guard trips; the position at the trip, m."""
    x = start
    for _ in range(scans):
        if guard.update(x, DT):
            return x
        x += speed * DT
    raise AssertionError("never tripped")


def test_at_2_m_s_it_trips_while_the_stopping_distance_still_fits():
    guard = TravelGuard(0.24, 50.0, reaction_time=0.015)
    x = _run_at(guard, 2.0)
    distance = 2.0 * 0.015 + 2.0 ** 2 / (2 * 50.0)           # 70 mm
    assert 0.24 - distance - 1e-9 <= x < 0.24 - distance + 2.0 * DT    # the first scan past the trip point
    assert guard.trip_speed == pytest.approx(2.0)
    assert guard.braking_distance(2.0) == pytest.approx(distance)


def test_the_brake_command_ramps_to_zero_at_the_deceleration_then_stopped():
    guard = TravelGuard(0.24, 50.0)
    _run_at(guard, -2.0)
    commands = [guard.command]
    while not guard.stopped:
        guard.update(0.0, DT)          # latched: the position no longer matters
        commands.append(guard.command)
    assert commands[0] == pytest.approx(-2.0 + 50.0 * DT)
    assert all(b - a == pytest.approx(50.0 * DT) for a, b in zip(commands, commands[1:-1]))
    assert commands[-1] == 0.0 and len(commands) == 4


def test_moving_away_from_the_rail_does_not_trip_and_nan_does():
    guard = TravelGuard(0.24, 50.0, reaction_time=0.015)
    for i in range(20):
        assert not guard.update(0.23 - 2.0 * DT * i, DT)   # 230 mm, leaving at 2 m/s
    assert guard.update(math.nan, DT) and math.isnan(guard.trip_position)
    assert guard.command == 0.0 and guard.stopped
    guard.reset()
    assert not guard.tripped and not guard.update(0.0, DT)


def test_a_filtered_speed_adds_its_lag_to_the_reaction():
    guard = TravelGuard(0.24, 50.0, speed_filter=0.02)
    assert guard.braking_distance(1.0) == pytest.approx(0.02 + 0.01)


@pytest.mark.parametrize("kwargs", [{"limit": 0.0, "deceleration": 1.0}, {"limit": 0.1, "deceleration": -1.0},
                                    {"limit": 0.1, "deceleration": 1.0, "reaction_time": -0.01}])
def test_settings_are_checked(kwargs):
    with pytest.raises(ConfigError):
        TravelGuard(**kwargs)
