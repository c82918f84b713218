"""``rtctl tune --search``: a seeded parameter search for a loop with no tuning procedure (the tank of test_generic)."""

import math
import shutil
from pathlib import Path

import pytest
import yaml

from rtctl.campaign.search import check_search, search
from rtctl.cli import main
from rtctl.errors import ConfigError
from rtctl.profile.loader import load_profile

TANK = Path(__file__).parent / "tank"
BOUNDS = {"proportional_gain": (1.0, 100.0), "integral_time": (2.0, 200.0)}


@pytest.fixture
def tank(tmp_path):
    for name in ("tank.yaml", "tank_plant.py", "level_pi.py"):
        shutil.copy(TANK / name, tmp_path / name)
    return tmp_path / "tank.yaml"


def test_the_search_is_seeded_bounded_and_gives_a_loadable_override(tank):
    profile = load_profile(str(tank))
    start = check_search(profile, "pi", BOUNDS, {"level": 0.5})
    assert start == {"proportional_gain": 20.0, "integral_time": 20.0}
    runs = [search(str(tank), "pi", start, BOUNDS, {"level": 0.5}, max_trials=3, seed=2, duration=30.0)
            for _ in range(2)]
    first, second = runs
    assert first.trials == 3 and len(first.history) == 3
    assert first.best == second.best and first.best_cost == second.best_cost
    assert 0.0 < first.best_cost <= first.initial_cost < math.inf
    for name, value in first.best.items():
        assert BOUNDS[name][0] <= value <= BOUNDS[name][1]
    tuned = load_profile(str(tank), overrides=yaml.safe_load(yaml.safe_dump(first.override())))
    assert tuned.controller_config("pi").params.proportional_gain == first.best["proportional_gain"]


def test_tune_search_on_the_command_line_writes_the_override(tank, capsys):
    out = tank.parent / "tuned.yaml"
    assert main(["tune", "--profile", str(tank), "--controller", "pi", "--search", "proportional_gain=1:100",
                 "--reference", "level=0.5", "--duration", "20", "--max-trials", "2", "--inline",
                 "--output", str(out)]) == 0
    text = out.read_text()
    assert text.startswith("# rtctl tune --profile tank --controller pi --seed 0: 2 trials, J ")
    assert set(yaml.safe_load(text)["controllers"]["pi"]["params"]) == {"proportional_gain"}


@pytest.mark.parametrize("args, message", [
    (["--search", "setpoint_gain=1:2", "--reference", "level=0.5"], "--search setpoint_gain: expected a numeric "
                                                                      "parameter of controller 'pi'"),
    (["--search", "proportional_gain=5:1", "--reference", "level=0.5"], "expected LOW < HIGH"),
    (["--search", "proportional_gain=1", "--reference", "level=0.5"], "expected NAME=LOW:HIGH"),
    (["--search", "proportional_gain=1:5"], "--reference SIGNAL=VALUE: expected at least one"),
    (["--search", "proportional_gain=1:5", "--reference", "flow=1"], "--reference flow: expected a state of tank"),
    (["--reference", "level=0.5"], "--reference goes with --search"),
    ([], "names no machine (the 'machine:' key), which rtctl tune"),
])
def test_bad_search_arguments_are_one_line_and_exit_2(tank, capsys, args, message):
    assert main(["tune", "--profile", str(tank), "--controller", "pi", "--inline", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


def test_a_range_that_is_not_finite_is_refused(tank):
    with pytest.raises(ConfigError, match=r"--search integral_time=0:nan: expected LOW < HIGH, both finite"):
        check_search(load_profile(str(tank)), "pi", {"integral_time": (0.0, math.nan)}, {"level": 0.5})
