"""A profile's sizes are bounded before the expensive work: list lengths, YAML values, nesting (issue 24, item 6)."""

from __future__ import annotations

import re

import pytest

from rtctl.profile.json_schema import profile_schema
from rtctl.profile.schema import MAX_CHANNELS, MAX_DISTURBANCES
from rtctl.profile.yaml_source import MAX_DEPTH, MAX_NODES
from tests import fuzzing

INPUT = "    - {name: arm_angle, unit: rad, scaling: {raw: [0, 4096], eng: [0 rad, 6.283185307179586 rad], clamp: false}}\n"


def _disturbances(count: int) -> str:
    items = "".join(f"    - {{kind: step, target: voltage, start: {i} ms, amplitude: 0 V}}\n" for i in range(count))
    return "  disturbances:\n" + items


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("plant:\n", "plant:\n" + _disturbances(MAX_DISTURBANCES + 1), 1),
     rf"plant\.disturbances: expected at most {MAX_DISTURBANCES} items, found <{MAX_DISTURBANCES + 1} items>"),
    (lambda t: t.replace("  inputs:\n", "  inputs:\n" + INPUT * MAX_CHANNELS, 1),
     rf"io\.inputs: expected at most {MAX_CHANNELS} items, found <{MAX_CHANNELS + 2} items>"),
    # 20 000 disturbances: refused while the YAML is composed, at the line where the values run out
    (lambda t: t.replace("plant:\n", "plant:\n" + _disturbances(20_000), 1),
     rf"big\.yaml:\d+: expected at most {MAX_NODES} YAML values, found more"),
    # 100 000 levels: refused at the line of the first level too deep (no recursion through the rest)
    (lambda t: "name: " + "[\n" * 100_000, rf"big\.yaml:{MAX_DEPTH + 1}: expected at most {MAX_DEPTH} levels of nesting"),
])
def test_oversized_profiles_are_one_line_and_exit_2(tmp_path, minimal_text, edit, message):
    path = tmp_path / "big.yaml"
    path.write_text(edit(minimal_text))
    outcome = fuzzing.call(["validate", str(path)])
    assert outcome.code == 2 and re.search(message, outcome.err) and outcome.err.count("\n") == 1, outcome.err


def test_the_json_schema_states_the_list_bounds():
    document, _ = profile_schema()
    definitions = document["$defs"]
    assert definitions["PlantConfig"]["properties"]["disturbances"]["maxItems"] == MAX_DISTURBANCES
    assert definitions["IOConfig"]["properties"]["inputs"]["maxItems"] == MAX_CHANNELS
    assert definitions["IOConfig"]["properties"]["outputs"]["maxItems"] == MAX_CHANNELS
