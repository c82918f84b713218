import math

import yaml

from rtctl.machines.quanser_rip import tuning
from rtctl.profile.loader import load_profile


def test_tuning_trials_are_seeded_bounded_and_give_a_loadable_override(tmp_path):
    start = dict(tuning.SEED_START, arm_order_rate=0.082, pendulum_order_rate=0.215)
    runs = [tuning.tune("quanser-rip", "afo-lqr", "afo-lqr", start, max_trials=3, seed=5, workers=2,
                        duration=1.0) for _ in range(2)]
    first, second = runs
    assert first.trials == 3 and len(first.history) == 3
    assert first.best == second.best and first.best_cost == second.best_cost     # --seed reproduces
    assert first.best_cost <= first.initial_cost
    assert first.threshold == 0.01 * first.initial_cost
    for name, value in first.best.items():
        low, high, _ = tuning.BOUNDS[name]
        assert low <= value <= high
    path = tmp_path / "override.yaml"
    path.write_text(yaml.safe_dump(first.override()))
    profile = load_profile("quanser-rip", overrides=yaml.safe_load(path.read_text()))
    params = profile.controller_config("afo-lqr").params
    assert params.gain_source == "riccati"
    assert math.isclose(params.input_weight, first.best["input_weight"])
