"""No silent ``travel:`` axis: a program must guard each of its profile's travel axes, or the profile says it does not.

A ``travel`` axis acts only through a program's TravelGuard; a program says
which axes it guards with ``Program.travel_axes()`` (default none).  Building
one that leaves an axis unguarded is refused (``rtctl validate``: one line,
exit 2) unless its controller lists the axis in ``unguarded_travel``.  Tested
with a user-style program (a ./program.py beside the profile).
"""

from __future__ import annotations

import pytest

from rtctl.errors import ConfigError
from rtctl.profile.loader import load_profile
from rtctl.scan.runtime import build_program
from tests.conftest import REPO
from tests.test_cli import one_line_error, run

PROGRAM = (REPO / "tests" / "user_code" / "pi_level.py").read_text() + '''

class GuardedLevel(PiLevel):
    """The same loop, saying it guards the level axis (a real one would build a TravelGuard on it)."""

    def travel_axes(self):
        return ("level",)


def make_guarded(params, profile):
    return GuardedLevel(params)
'''

PROFILE = """\
name: guarded-tank
description: a PI level loop whose profile declares a travel axis
scan: {period: 10 ms}
plant:
  model: block-diagram
  params:
    inputs: [pump]
    outputs: [level]
    blocks:
      - {name: level, type: integrator, input: pump, params: {gain: 0.01, low: 0, high: 1.2}}
io:
  inputs:
    - {name: level, unit: m}
  outputs:
    - {name: pump_voltage, unit: V, signal: pump, limits: [0 V, 10 V]}
travel:
  - {position: level, limit: 1.1 m, deceleration: 1 m/s^2}
controller: guarded
controllers:
  guarded:
    kind: ./program.py:make_guarded
    params: {}
  plain:
    kind: ./program.py:make
    params: {}
"""


@pytest.fixture
def tank(tmp_path):
    (tmp_path / "program.py").write_text(PROGRAM)

    def write(text: str):
        path = tmp_path / "profile.yaml"
        path.write_text(text)
        return path
    return write


def test_a_program_that_does_not_guard_the_axis_is_refused_in_one_line(tank, rtctl_cmd):
    path = tank(PROFILE)
    line = one_line_error(run(rtctl_cmd, "validate", str(path)))
    assert line.startswith("rtctl validate: error: ") and line.endswith(
        "controllers.plain (./program.py:make) does not guard travel[0] (level): its limit would not act; use a "
        "program whose travel_axes() names it, or list it in controllers.plain.unguarded_travel"), line
    assert build_program(load_profile(str(path)), "guarded").travel_axes() == ("level",)


def test_an_axis_the_controller_states_unguarded_validates(tank, rtctl_cmd):
    path = tank(PROFILE.replace("    kind: ./program.py:make\n", "    kind: ./program.py:make\n"
                                "    unguarded_travel: [level]\n"))
    result = run(rtctl_cmd, "validate", str(path))
    assert result.returncode == 0 and ": ok (guarded-tank:" in result.stdout, result.stderr


def test_unguarded_travel_must_name_a_travel_axis(tank):
    path = tank(PROFILE.replace("    kind: ./program.py:make\n", "    kind: ./program.py:make\n"
                                "    unguarded_travel: [pump_voltage]\n"))
    with pytest.raises(ConfigError, match=r"profile\.yaml:\d+: controllers\.plain\.unguarded_travel\[0\]: expected "
                                          r"the position of a travel axis \(level\)"):
        load_profile(str(path))
