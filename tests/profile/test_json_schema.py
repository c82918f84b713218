"""The JSON Schema of the profile format: the seed profiles validate, typical mistakes fail like the loader."""

from __future__ import annotations

import copy
import json
import re
import subprocess
import sys

import jsonschema
import pytest
import yaml

from rtctl.errors import ConfigError
from rtctl.profile.json_schema import profile_schema, quantity_pattern
from rtctl.profile.loader import load_profile

from tests.conftest import DATA, REPO

SEEDS = ("cp1h-cart", "quanser-rip", "gobilda-cart")


@pytest.fixture(scope="module")
def validator():
    document, problems = profile_schema()
    assert problems == []
    jsonschema.Draft202012Validator.check_schema(document)
    return jsonschema.Draft202012Validator(document)


def deepest(error):
    """The innermost reason of an ``anyOf`` failure (what an editor underlines): the longest path."""
    if not error.context:
        return error
    return max((deepest(e) for e in error.context), key=lambda e: len(e.absolute_path))


def errors(validator, data) -> list[tuple[list, str]]:
    found = [deepest(e) for e in validator.iter_errors(data)]
    return [(list(e.absolute_path), e.message) for e in found]


@pytest.mark.parametrize("name", SEEDS)
def test_the_seed_profiles_validate(validator, name):
    data = yaml.safe_load((REPO / "firmware_profiles" / f"{name}.yaml").read_text())
    assert errors(validator, data) == []


@pytest.fixture
def minimal():
    return yaml.safe_load((DATA / "minimal.yaml").read_text())


MISTAKES = {
    "an unknown key": (lambda d: d["scan"].update(periode="1 ms"), ["scan"], "'periode' was unexpected"),
    "an angle for a time": (lambda d: d["scan"].update(period="45 deg"), ["scan", "period"], "'45 deg'"),
    "a word for a count": (lambda d: d["scan"]["watchdog"].update(sensitivity="five"),
                           ["scan", "watchdog", "sensitivity"], "not of type 'integer'"),
    "a period out of range": (lambda d: d["scan"].update(period=5), ["scan", "period"], "5"),
    "a list for a string": (lambda d: d.update(description=["a", "b"]), ["description"], "not of type 'string'"),
    "an unknown plant parameter": (lambda d: d["plant"]["params"].update(wheel=1), ["plant", "params"],
                                   "'wheel' was unexpected"),
    "volts for a plant length": (lambda d: d["plant"]["params"].update(arm_length="3 V"),
                                 ["plant", "params", "arm_length"], "'3 V'"),
    "seconds for a program's angle": (lambda d: d["controllers"]["stand-in"]["params"].update(fall_angle="3 s"),
                                      ["controllers", "stand-in", "params", "fall_angle"], "'3 s'"),
    "metres on a volt channel": (lambda d: d["io"]["outputs"][0].update(safe="3 m"),
                                 ["io", "outputs", 0, "safe"], "'3 m'"),
    "an unknown dimension": (lambda d: d["io"]["inputs"][0].update(unit="furlong"),
                             ["io", "inputs", 0, "unit"], "'furlong' is not one of"),
    "an unknown plant model": (lambda d: d["plant"].update(model="tank"), ["plant", "model"], "'tank'"),
    "an unknown fault-policy choice": (lambda d: d.update(log={"signals": "all"}), ["log", "signals"],
                                       "not of type 'array'"),
}


@pytest.mark.parametrize("mistake", MISTAKES)
def test_typical_mistakes_fail_where_the_loader_fails(validator, minimal, mistake, tmp_path):
    change, where, message = MISTAKES[mistake]
    data = copy.deepcopy(minimal)
    change(data)
    found = errors(validator, data)
    assert len(found) == 1 and found[0][0] == where and message in found[0][1], found
    path = tmp_path / "mistake.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError):
        load_profile(str(path))


def test_units_of_the_field_and_of_the_channel_are_accepted(validator, minimal):
    data = copy.deepcopy(minimal)
    data["scan"]["period"] = "1000 us"
    data["io"]["outputs"][0]["safe"] = "500 mV"
    data["plant"]["max_step"] = "1e-4"          # what YAML reads as a string, the loader parses
    data["plant"]["initial"] = {"pendulum_angle": "0.1 rad", "arm_angle": "2 deg"}
    assert errors(validator, data) == []


@pytest.mark.parametrize("text, dimension, ok", [
    ("10 ms", "s", True), ("10ms", "s", True), (" -1.5e-3 s ", "s", True), ("1 min", "s", True),
    ("45 deg", "s", False), ("10", "s", True), ("5 %", "1", True), ("5 V", "1", False),
    ("3 rpm", "rad/s", True), ("2 N*m", "N*m", True), ("1 deg", "any", True), ("1 parsec", "any", False),
])
def test_quantity_patterns_accept_what_parse_quantity_accepts(text, dimension, ok):
    from rtctl.units import parse_quantity

    assert bool(re.match(quantity_pattern(dimension), text)) is ok
    if ok:
        parse_quantity(text, dimension)
    else:
        with pytest.raises(ValueError):
            parse_quantity(text, dimension)


def test_descriptions_defaults_enums_and_the_params_discriminator():
    document, _ = profile_schema()
    defs = document["$defs"]
    period = defs["ScanConfig"]["properties"]["period"]
    assert "scan period" in period["description"] and period["anyOf"][0]["minimum"] == 1e-4
    assert defs["Realtime"]["properties"]["gc"] == {**defs["Realtime"]["properties"]["gc"],
                                                    "enum": ["freeze", "disable", "normal"], "default": "freeze"}
    plant = defs["PlantConfig"]
    assert "rotary-pendulum" in plant["properties"]["model"]["anyOf"][0]["enum"]
    branch = next(b for b in plant["allOf"] if b["if"]["properties"]["model"]["const"] == "rotary-pendulum")
    params = defs[branch["then"]["properties"]["params"]["$ref"].rpartition("/")[2]]
    assert "arm_length" in params["properties"]
    assert "modbus-tcp" in defs["IOConfig"]["properties"]["links"]["properties"]


PLANT = '''
from dataclasses import dataclass
from rtctl.api import PlantModel, quantity

@dataclass(frozen=True, kw_only=True)
class TankParams:
    area: float = quantity("m", 1.0, minimum=0.0, exclusive_minimum=True, doc="the tank's cross-section side")

class Tank(PlantModel):
    """A tank nobody installed."""
    Params = TankParams
    model = "tank"
    state_names = ("level",)
    input_names = ("inflow",)
    output_names = ("level",)

    def __init__(self, params):
        self.params = params

    def derivatives(self, t, x, u):
        return [u[0] / self.params.area]

    def measure(self, x, u):
        return [x[0]]
'''


def test_a_profiles_own_file_references_are_in_its_schema(tmp_path, minimal):
    (tmp_path / "tankplant.py").write_text(PLANT)
    data = copy.deepcopy(minimal)
    data["plant"] = {"model": "./tankplant.py:Tank", "params": {"area": "2 m"}}
    path = tmp_path / "tank.yaml"
    path.write_text(yaml.safe_dump(data))
    document, problems = profile_schema(path)
    assert problems == []
    validator = jsonschema.Draft202012Validator(document)
    assert errors(validator, data) == []
    data["plant"]["params"] = {"area": "2 s"}
    assert [where for where, _ in errors(validator, data)] == [["plant", "params", "area"]]
    data["plant"]["params"] = {"area": 0}
    assert [where for where, _ in errors(validator, data)] == [["plant", "params", "area"]]


def test_the_command_prints_the_schema_and_names_a_broken_reference(tmp_path, minimal):
    done = subprocess.run([sys.executable, "-m", "rtctl", "schema"], capture_output=True, text=True, check=True)
    assert json.loads(done.stdout)["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    (tmp_path / "broken.py").write_text("raise RuntimeError('half written')\n")
    data = copy.deepcopy(minimal)
    data["plant"]["model"] = "./broken.py:Tank"
    path = tmp_path / "broken.yaml"
    path.write_text(yaml.safe_dump(data))
    out = tmp_path / "schema.json"
    done = subprocess.run([sys.executable, "-m", "rtctl", "schema", "--profile", str(path), "-o", str(out)],
                          capture_output=True, text=True, check=True)
    assert done.stderr.startswith("rtctl schema: warning: plant model './broken.py:Tank' left out: ")
    assert "raised RuntimeError while importing" in done.stderr
    assert json.loads(out.read_text())["title"] == "rtctl machine profile"
