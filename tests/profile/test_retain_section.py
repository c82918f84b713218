"""The profile's ``retain`` section: what the loader refuses, each one line with the file and line."""

from __future__ import annotations

import pytest

from rtctl.errors import ConfigError
from rtctl.profile.loader import load_profile


def _error(write_profile, minimal_text: str, section: str) -> str:
    path = write_profile(minimal_text + section)
    with pytest.raises(ConfigError) as info:
        load_profile(str(path))
    return str(info.value)


def test_a_retain_section_loads(write_profile, minimal_text):
    profile = load_profile(str(write_profile(minimal_text + "retain:\n  names: [gain, counter.cv]\n  file: x.json\n")))
    assert profile.retain.names == ("gain", "counter.cv") and profile.retain.file == "x.json"
    assert profile.retain.controllers == ()


@pytest.mark.parametrize("section, row, key, expected", [
    ("retain:\n  names: []\n", 2, "retain.names", "expected at least one parameter or block-state name"),
    ("retain:\n  names: [gain, gain]\n", 2, "retain.names[1]", "expected each name once, not empty, found 'gain'"),
    ("retain:\n  names: [gain]\n  controllers: [nonesuch]\n", 3, "retain.controllers[0]",
     "expected controllers of the profile (stand-in), found 'nonesuch'"),
    ("retain:\n  names: [gain]\n  file: ' '\n", 3, "retain.file", "expected a file path"),
    ("retain:\n  nmes: [gain]\n", 2, "retain.nmes", "expected a known key (did you mean 'names'?)"),
])
def test_bad_retain_sections_are_one_line(write_profile, minimal_text, section, row, key, expected):
    message = _error(write_profile, minimal_text, section)
    line = len(minimal_text.splitlines()) + row       # row: the section's line that holds the key
    assert f"variant.yaml:{line}: {key}: {expected}" in message, message
