"""Campaign specs: validated like a profile (one line, file:line), expanded into a reproducible stream."""

import math

import pytest

from rtctl.campaign.spec import load_campaign
from rtctl.campaign.trials import expand
from rtctl.errors import ConfigError

from .conftest import QUANSER


def write(tmp_path, text, name="spec.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_stream_is_seeded_grids_multiply_and_controllers_share_draws(quanser_spec):
    campaign = load_campaign(quanser_spec)
    trials = expand(campaign)
    assert len(trials) == 2 * 2 * 2 and [t.index for t in trials] == list(range(8))
    again = expand(load_campaign(quanser_spec))
    assert [t.id for t in trials] == [t.id for t in again] and [t.values for t in trials] == [t.values for t in again]
    assert len({t.id for t in trials}) == 8
    by_draw = {}
    for t in trials:          # common random numbers: every controller and grid point of a draw sees the same draw
        values = dict(t.values)
        by_draw.setdefault(t.draw, set()).add((t.seed, values["plant.pendulum_mass"], values["initial.pendulum_angle"]))
    assert all(len(v) == 1 for v in by_draw.values()) and len(by_draw) == 2
    nominal = campaign.profile.plant.params.pendulum_mass
    for t in trials:
        values = dict(t.values)
        assert 0.8 * nominal <= values["plant.pendulum_mass"] <= 1.2 * nominal
        assert abs(values["initial.pendulum_angle"]) <= math.radians(4)
        assert values["link.latency"] in (0.0, 0.0005) and math.isclose(values["noise.pendulum_angle"], math.radians(0.05))
    more = expand(campaign, trials=3)      # more draws extend the stream: the first trials keep their ids
    assert {t.id for t in trials} <= {t.id for t in more}


def test_one_factor_scales_linked_targets_and_factors_multiply(tmp_path):
    text = ("name: x\nprofile: cp1h-cart\ntrials: 2\nparameters:\n"
            "  pendulum mass: {uniform: [80 %, 120 %], relative: true,\n"
            "                        targets: {plant.pendulum_mass: 1, plant.pendulum_inertia: 1}}\n"
            "  pendulum length: {uniform: [80 %, 120 %], relative: true,\n"
            "                    targets: {plant.pendulum_com_distance: 1, plant.pendulum_inertia: 2}}\n")
    campaign = load_campaign(write(tmp_path, text))
    params = campaign.profile.plant.params
    for trial in expand(campaign):
        mass, length = dict(trial.values)["pendulum mass"], dict(trial.values)["pendulum length"]
        applied = dict(trial.applied)
        assert 0.8 <= length <= 1.2 and math.isclose(applied["plant.pendulum_mass"], params.pendulum_mass * mass)
        assert math.isclose(applied["plant.pendulum_com_distance"], params.pendulum_com_distance * length)
        assert math.isclose(applied["plant.pendulum_inertia"],
                            params.pendulum_inertia * mass * length ** 2)
    with pytest.raises(ConfigError, match=r"spec.yaml:8: parameters.pendulum length.targets.plant.rod: expected a numeric"):
        load_campaign(write(tmp_path, text.replace("plant.pendulum_com_distance: 1", "plant.rod: 1")))
    with pytest.raises(ConfigError, match=r"spec.yaml:5: parameters.plant.pendulum_mass: expected a name of its own"):
        load_campaign(write(tmp_path, text.replace("pendulum mass:", "plant.pendulum_mass:")))


def test_default_controller_follows_the_profile(tmp_path):
    campaign = load_campaign(write(tmp_path, "name: x\nprofile: cp1h-cart\ntrials: 1\n"))
    assert campaign.controllers == (campaign.profile.controller,)


@pytest.mark.parametrize("change, line, message", [
    ("duration: 1 s\n", "duration: 1 kg\n", "duration: expected a unit of s"),
    ("controllers: [lqr, fo-lqr]", "controllers: [lqr, fo-lqr, pid]", "controllers[2]: expected one of default"),
    ("seed: 7", "sed: 7", "sed: expected a known key (did you mean 'seed'?)"),
    ("plant.arm_damping: {uniform: [0, 1.0e-4]}", "plant.arm_dampin: {uniform: [0, 1.0e-4]}",
     "parameters.plant.arm_dampin: expected a numeric field of the plant model Params"),
    ("plant.arm_damping: {uniform: [0, 1.0e-4]}", "plant.arm_damping: {uniform: [0, 1.0e-4], relative: true}",
     "expected a target whose nominal value is not 0"),
    ("plant.arm_damping: {uniform: [0, 1.0e-4]}", "plant.arm_damping: {uniform: [-1, 1.0e-4]}",
     "parameters.plant.arm_damping.uniform: expected values within [0, inf] (SI), found -1.0"),
    ("link.jitter: {value: 0.2 ms}", "link.jitter: {value: 0.2 ms, grid: [1 ms]}",
     "parameters.link.jitter: expected exactly one of uniform, normal, grid, value, found <grid, value>"),
    ("link.jitter: {value: 0.2 ms}", "link.jitter: {value: 0.2 deg}", "parameters.link.jitter.value: expected a unit of s"),
    ("link.drop: {value: 0.01}", "link.drop: {value: 2}", "expected values within [0, 1] (SI), found 2.0"),
    ("link.drop: {value: 0.01}", "link.loss: {value: 0.01}", "parameters.link.loss: expected link.latency"),
    ("noise.pendulum_angle", "noise.pendulum", "expected noise.CHANNEL with an input channel (arm_angle, pendulum_angle)"),
    ("initial.pendulum_angle", "initial.rod", "expected initial.STATE with a state of rotary-pendulum"),
    ("profile: quanser-rip", "profile: quanser", "profile: expected a profile that loads"),
    ("controllers: [lqr, fo-lqr]", "controllers: []", "controllers: expected at least one controller (default, "),
    # a motor without torque balances nothing: the plant's Params refuse K_t = 0, and so does the spec
    ("plant.arm_damping: {uniform: [0, 1.0e-4]}", "plant.torque_constant: {value: 0}",
     "parameters.plant.torque_constant.value: expected values within (0, inf] (SI), found 0.0"),
    ("plant.arm_damping: {uniform: [0, 1.0e-4]}", "plant.torque_constant: {uniform: [0 %, 120 %], relative: true}",
     "parameters.plant.torque_constant.uniform: expected values within (0, inf] (SI), found 0.0"),
])
def test_errors_are_one_line_with_file_and_line(tmp_path, change, line, message):
    text = QUANSER.replace(change, line)
    assert text != QUANSER
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_campaign(path)
    error = str(info.value)
    assert "\n" not in error and message in error, error
    number = next(i for i, l in enumerate(text.splitlines(), start=1) if line.split("\n")[0].split(":")[0].strip()
                  in l and not l.startswith("name"))
    assert error.startswith(f"{path}:{number}: "), error
