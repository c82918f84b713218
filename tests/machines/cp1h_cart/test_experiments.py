"""Seed 000 experiments, small: the table machinery, scoring and reproducibility."""

import math

import pytest

from rtctl.machine import SimOptions
from rtctl.machines.cp1h_cart import experiments as seed000
from rtctl.profile.loader import load_profile


@pytest.fixture(scope="module")
def profile():
    return load_profile("cp1h-cart")


def test_experiment_list():
    assert set(seed000.EXPERIMENTS) == {"swing-up", "stability-trials", "hold", "push", "robustness", "gear-sweep"}


def test_stability_trials_small_and_reproducible(profile):
    options = SimOptions(seed=3, duration=2.0)
    first = seed000.stability_trials(profile, options, trials=2, window=1.0)
    again = seed000.stability_trials(profile, options, trials=2, window=1.0)
    sets = first.data["sets"]
    assert len(sets) == 6 and all(len(v["scores"]) == 2 for v in sets.values())
    assert all(s in ("S", "MS", "US") for v in sets.values() for s in v["scores"])
    assert first.data["sets"] == again.data["sets"]
    assert "seed 000 Table II" in first.text and "{3,1,2}" in first.text
    assert first.data["verdict"]


def test_trial_conditions_are_seeded_and_in_the_inverted_region():
    a, b = seed000.trial_conditions(8, 0), seed000.trial_conditions(8, 0)
    assert a == b and a != seed000.trial_conditions(8, 1)
    assert all(abs(c["pendulum_angle"]) <= math.radians(5) for c in a)


def test_scoring_rules(profile):
    from rtctl.scan.session import simulate
    held = simulate(profile, controller="plc-flow", duration=3.0,
                    initial={"pendulum_angle": math.radians(1.0)})
    assert seed000.score(held, 1.0)[0] == "S"
    fell = simulate(profile, controller="plc-flow-seed", duration=3.0, initial={"pendulum_angle": math.radians(3.0)})
    assert seed000.score(fell, 1.0)[0] == "US"


def test_swing_up_outcome_short(profile):
    result = seed000.swing_up(profile, ["plc-flow-seed"], SimOptions(duration=2.0))
    runs = result.data["runs"]
    assert "plc-flow-seed" in runs and runs["plc-flow-seed"]["next"] in (
        "held", "fell back", "hit the rail", "never reached the inverted region")
    assert "3.9 s" in result.text


def test_default_flow_scores_s_in_the_short_trials(profile):
    result = seed000.stability_trials(profile, SimOptions(seed=0, duration=4.0), trials=2, window=1.0,
                                      gain_sets=())
    assert result.data["sets"]["default (plc-flow)"]["scores"] == ["S", "S"]


def test_push_and_robustness_tables(profile):
    from rtctl.machines.cp1h_cart import cart_outcomes

    push = cart_outcomes.push(profile, None, SimOptions(duration=3.0))
    assert push.data["pushes"]["1"]["recovered"]
    cases = [label for label, _, _ in cart_outcomes.robustness_cases(profile)]
    assert len(cases) == 9 and "one extra scan of output delay" in cases


def _pushed(profile, rate, controller="plc-flow", duration=1.5):
    from rtctl.scan.session import simulate
    return simulate(profile, controller, duration=duration,
                    initial={"pendulum_angle": 0.0, "cart_position": 0.0, "pendulum_rate": rate})


def test_a_travel_fault_is_named_by_its_cause_from_the_fault_scan(profile):
    """The guard's stop, the flow's travel limit and the rail, each with the fault's scan in the run."""
    import dataclasses

    from rtctl.machines.cp1h_cart.cart_outcomes import travel_cause

    guarded = _pushed(profile, 4.0)
    x = abs(guarded.states["cart_position"][-1])
    assert "travel guard" in guarded.fault and travel_cause(guarded) == f"guard stop at {1e3 * x:.0f} mm"
    assert 0.2 < x < 0.24 and x == abs(guarded.states["cart_position"]).max()     # braked to a stop there
    unguarded = _pushed(dataclasses.replace(profile, travel=()), 4.0)
    measured = abs(unguarded.inputs["cart_position"][-1])
    assert unguarded.fault.startswith("travel limit") and measured >= 0.24        # the scan that tripped it
    assert travel_cause(unguarded) == f"travel limit at {1e3 * measured:.0f} mm"
    assert travel_cause(_pushed(profile, 7.0, "lqr-reference")) == "hit the rail"   # no guard: the end stop
    assert travel_cause(_pushed(profile, 1.0)) is None


def test_push_table_tells_the_fall_and_the_catch_again_and_the_guard_stop(profile):
    from rtctl.machines.cp1h_cart import cart_outcomes
    from tests.machines.cp1h_cart import old_sum_rung

    pushes = cart_outcomes.push(profile, None, SimOptions(duration=3.0)).data["pushes"]
    assert pushes["3"]["recovered"] and not pushes["3"]["falls"] and pushes["3"]["cause"] is None  # block_span 2
    assert pushes["4"]["cause"].startswith("guard stop at ") and not pushes["4"]["recovered"]
    # the sum rung as it was (each block's MV on the drive's +-2 m/s alone, the same gains): 3 rad/s fell there
    old = load_profile("cp1h-cart", {"controllers": {"plc-flow": {"params": old_sum_rung.PARAMS}}})
    pushes = cart_outcomes.push(old, None, SimOptions(duration=3.0)).data["pushes"]
    assert pushes["3"]["falls"] == 1 and pushes["3"]["cause"].startswith("fell at 1.01 s at the rail (")
    assert "caught again at 1.53 s (1 fall)" in pushes["3"]["cause"]
