"""BlockSet: a program's blocks as ``block.parameter`` / ``block.state``; the Program retain hooks' defaults."""

import pytest

from rtctl.api import ConfigError, Program, blocks
from rtctl.blocks import CTU, TON, BlockSet, Pid
from rtctl.image import ProcessImage


class Filling(BlockSet, Program):
    """A bottle filler: a level PID, a settle delay and a bottle counter."""

    kind = "filling"

    def __init__(self) -> None:
        super().__init__()
        self.level = Pid(gain=2.0, integral_time=10.0, output_low=0.0, output_high=100.0, name="level")
        self.settle = TON(2.0, name="settle")
        self.bottles = CTU(24, name="bottles")
        self.named_blocks = {"level": self.level, "settle": self.settle, "bottles": self.bottles}

    def bind(self, image: ProcessImage) -> None:
        pass

    def scan(self, t, dt, image):
        self.bottles.update(self.settle.update(self.level.update(0.5, 0.4, dt) > 0.2, t))
        return None


class Bare(Program):
    kind = "bare"

    def bind(self, image):
        pass

    def scan(self, t, dt, image):
        return None


def test_parameters_and_retained_state_are_named_block_dot_name():
    program = Filling()
    names = program.parameters()
    assert names["level.gain"] == 2.0 and names["settle.preset_time"] == 2.0 and names["bottles.preset_value"] == 24.0
    program.set_parameter("settle.preset_time", 3.0)
    assert program.settle.preset_time == 3.0
    for k in range(400):
        program.scan(k * 0.01, 0.01, None)
    kept = program.retained_state()
    assert set(kept) == {"level.integral", "level.auto", "level.manual_output", "bottles.cv"}
    assert kept["bottles.cv"] == 1.0


def test_unknown_names_and_refused_values_change_nothing():
    program = Filling()
    before = program.parameters()
    with pytest.raises(ConfigError, match=r"filling: no online parameter 'level.kp'; it has \['bottles.preset_value'"):
        program.set_parameter("level.kp", 1.0)
    with pytest.raises(ConfigError, match="no online parameter 'pump.gain'"):
        program.set_parameter("pump.gain", 1.0)
    with pytest.raises(ConfigError, match="settle: preset_time expected"):
        program.set_parameter("settle.preset_time", -1.0)
    assert program.parameters() == before


def test_restore_is_checked_whole_before_any_block_is_written():
    program = Filling()
    with pytest.raises(ConfigError, match="filling: no retained state 'settle.et'"):
        program.restore_state({"bottles.cv": 5.0, "settle.et": 1.0})
    with pytest.raises(ConfigError, match="level: manual_output expected within"):
        program.restore_state({"bottles.cv": 5.0, "level.manual_output": 500.0})
    assert program.bottles.cv == 0  # the valid part of a refused set was not applied
    program.restore_state({"bottles.cv": 5.0, "level.integral": 12.5})
    assert program.bottles.cv == 5 and program.level.integral == 12.5


def test_a_program_without_blocks_keeps_nothing_and_refuses_any_name():
    program = Bare()
    assert program.retained_state() == {}
    program.restore_state({})
    with pytest.raises(ConfigError, match="bare: no retained state 'x.y'"):
        program.restore_state({"x.y": 1.0})


def test_the_public_door_reaches_the_blocks():
    assert blocks.TON is TON and blocks.PID is Pid and blocks.BlockSet is BlockSet
