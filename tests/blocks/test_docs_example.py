"""docs/blocks.md's fill-station program runs as written: latch, delay, bumpless PID start, batch count."""

import re
from pathlib import Path

import pytest

from rtctl.image import ProcessImage

DOC = Path(__file__).resolve().parents[2] / "docs" / "blocks.md"
INPUTS = ("start_button", "stop_button", "level_high", "valve_closed", "level", "reset_count")


@pytest.fixture()
def filling():
    source = re.search(r"```python\n(from rtctl.api import Program\n.*?)```", DOC.read_text(), re.S).group(1)
    namespace: dict = {}
    exec(compile(source, str(DOC), "exec"), namespace)
    program = namespace["Filling"]()
    image = ProcessImage(INPUTS, ("pump_speed",))
    program.bind(image)
    return program, image


def test_the_documented_program_latches_waits_controls_and_counts(filling):
    program, image = filling
    x = image.inputs
    x[INPUTS.index("valve_closed")] = 1.0
    x[INPUTS.index("level")] = 0.5
    speeds = []
    for k in range(400):
        x[INPUTS.index("start_button")] = 1.0 if 10 <= k < 15 else 0.0
        x[INPUTS.index("level_high")] = 1.0 if k >= 390 else 0.0
        program.scan(k * 0.01, 0.01, image)
        speeds.append(image.outputs[0])
    assert speeds[200] == 0.0  # latched at 0.10 s, but the valve delay holds the PID in manual until 2.10 s
    assert speeds[215] > 0.0 and abs(speeds[211] - speeds[210]) < 0.1  # auto from 2.1 s, no jump at the switch
    assert program.batches.cv == 1 and not program.pump_latch.q
    assert "level.integral" in program.retained_state() and "valve_delay.preset_time" in program.parameters()
