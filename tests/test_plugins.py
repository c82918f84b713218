"""Every bad plugin reference, end to end through the CLI: one line naming the profile line and the
reference, exit 2, and a traceback only when the user's own code raised (with rtctl's frames left out).

The profile is the user's tank (tests/user_code) in a temp folder, with one reference replaced.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from tests.user_code.package import FILES, PROFILE, profile_text, write_folder

REPO = Path(__file__).resolve().parents[1]
RTCTL = str(Path(sys.executable).parent / "rtctl")


def _line(start: str) -> int:
    """The line of the tank profile (tests/user_code/package.py PROFILE) that starts with ``start``."""
    return next(n for n, line in enumerate(PROFILE.splitlines(), 1) if line.lstrip().startswith(start))


#: the lines of the tank profile that name its plugins
LINES = {"plant.model": _line("model:"), "io.backend": _line("backend:"), "io.links": _line("{transport}:"),
         "controllers.pi.kind": _line("kind:"), "controllers.pi.params": _line("params: {{setpoint")}

#: modules a user might write, each wrong in one way
MODULES = {
    "bad_import.py": """\
        import math

        TABLE = [1.0, 2.0]
        SLOPE = (TABLE[1] - TABLE[0]) / math.fsum([])     # divides by zero at import
        """,
    "bad_factory.py": """\
        from dataclasses import dataclass

        from rtctl.api import quantity


        @dataclass(frozen=True)
        class Params:
            setpoint: float = quantity("m", 0.5)


        def lookup(name):
            raise RuntimeError(f"no pump curve named {name!r}")


        def make(params, profile):
            return lookup("P-200")
        """,
    "returns_number.py": """\
        from dataclasses import dataclass

        from rtctl.api import quantity


        @dataclass(frozen=True)
        class Params:
            setpoint: float = quantity("m", 0.5)


        def make(params, profile):
            return 42
        """,
    "no_params.py": """\
        def make(params, profile):
            raise AssertionError("never built")
        """,
    "params_not_dataclass.py": """\
        class Params:
            setpoint = 0.5


        def make(params, profile):
            raise AssertionError("never built")
        """,
    "params_list.py": """\
        from dataclasses import dataclass, field


        @dataclass(frozen=True)
        class Params:
            gains: list[float] = field(default_factory=list)


        def make(params, profile):
            raise AssertionError("never built")
        """,
    "params_post_init.py": """\
        from dataclasses import dataclass

        from rtctl.api import quantity


        @dataclass(frozen=True)
        class Params:
            setpoint: float = quantity("m", 0.5)

            def __post_init__(self):
                limits = {"low": 0.0}
                if self.setpoint > limits["high"]:
                    pass


        def make(params, profile):
            raise AssertionError("never built")
        """,
    "plant_init.py": """\
        from tank_plant import Params, Tank


        class CalibratedTank(Tank):
            def __init__(self, params):
                super().__init__(params)
                self.calibration = read_calibration()


        def read_calibration():
            return {}["level_offset"]
        """,
    "abstract_plant.py": """\
        from rtctl.api import PlantModel
        from tank_plant import Params


        class HalfTank(PlantModel):
            state_names = ("level",)
            input_names = ("pump_voltage",)
            output_names = ("level",)
            Params = Params

            def derivatives(self, t, x, u):
                return [0.0]
        """,
}

#: (id, kind replaced, new reference, command, what the line says, a traceback of this file expected)
CASES = [
    ("missing-module", "program", "tank_controls.pi:make", "validate", "no module named 'tank_controls'", None),
    ("missing-file", "program", "./pi_levels.py:make", "validate", "no such file", None),
    ("missing-attribute", "program", "./pi_level.py:build", "validate", "has no attribute 'build'", None),
    ("malformed", "program", "./pi_level.py:", "validate", "expected module:attribute", None),
    ("not-a-plant", "plant", "./pi_level.py:PiLevel", "validate", "expected a PlantModel subclass", None),
    ("abstract-plant", "plant", "./abstract_plant.py:HalfTank", "validate", "does not define measure", None),
    ("not-a-program", "program", "./pi_level.py:OVERFLOW", "validate",
     "expected a Program subclass or a factory function, found a str", None),
    ("not-a-transport", "transport", "./tank_plant.py:Tank", "validate", "expected a Transport subclass", None),
    ("factory-returns-wrong-type", "program", "./returns_number.py:make", "validate",
     "returned a int, expected a Program", None),
    ("missing-params", "program", "./no_params.py:make", "validate", "defines no Params dataclass", None),
    ("params-not-dataclass", "program", "./params_not_dataclass.py:make", "validate",
     "expected a dataclass", None),
    ("params-unconvertible", "program", "./params_list.py:make", "validate",
     "field 'gains' has type list[float], which a profile value cannot give", None),
    ("raises-at-import", "program", "./bad_import.py:make", "validate",
     "raised ZeroDivisionError while importing", "bad_import.py"),
    ("raises-in-factory", "program", "./bad_factory.py:make", "validate",
     "raised RuntimeError in its factory", "bad_factory.py"),
    ("raises-in-factory-run", "program", "./bad_factory.py:make", "run",
     "raised RuntimeError in its factory", "bad_factory.py"),
    ("raises-in-params", "program", "./params_post_init.py:make", "validate",
     "raised KeyError in Params.__post_init__", "params_post_init.py"),
    ("raises-in-plant-init", "plant", "./plant_init.py:CalibratedTank", "run",
     "raised KeyError building it", "plant_init.py"),
]
KEYS = {"plant": "plant.model", "program": "controllers.pi.kind", "transport": "io.links"}


@pytest.fixture
def tank_folder(tmp_path) -> Path:
    folder = tmp_path / "tank"
    write_folder(folder)
    for name, text in MODULES.items():
        (folder / name).write_text(textwrap.dedent(text))
    return folder


def rtctl(*args: str, cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([RTCTL, *args], cwd=cwd, capture_output=True, text=True, timeout=120,
                          env={**os.environ, **(env or {})})


def command(name: str, profile: Path) -> list[str]:
    if name == "validate":
        return ["validate", str(profile)]
    return ["run", "--profile", str(profile), "--fast", "--duration", "0.1"]


def assert_user_traceback(stderr: str, filename: str) -> None:
    lines = stderr.splitlines()
    assert lines[1] == "Traceback (most recent call last):", stderr
    frames = [line for line in lines if line.lstrip().startswith('File "')]
    assert frames and all(filename in f or "tank_plant.py" in f for f in frames), stderr
    assert not any(str(REPO / "rtctl") in f or "importlib" in f for f in frames), stderr


@pytest.mark.parametrize("case, kind, reference, cmd, says, traceback_of", CASES, ids=[c[0] for c in CASES])
def test_a_bad_reference_is_one_line_naming_the_profile_line(tank_folder, case, kind, reference, cmd, says,
                                                               traceback_of):
    references = {**FILES, kind: reference}
    profile = tank_folder / "tank.yaml"
    profile.write_text(profile_text(references))
    result = rtctl(*command(cmd, profile), cwd=tank_folder.parent)
    assert result.returncode == 2, result.stderr
    first = result.stderr.splitlines()[0]
    where = "controllers.pi.params" if case == "raises-in-params" else KEYS[kind]
    key = where + (f".{reference}" if kind == "transport" else "")
    assert first.startswith(f"rtctl {cmd}: error: {profile}:{LINES[where]}: {key}: "), result.stderr
    assert repr(reference) in first and says in first, first
    if traceback_of:
        assert_user_traceback(result.stderr, traceback_of)
    else:
        assert len(result.stderr.splitlines()) == 1 and "Traceback" not in result.stderr, result.stderr


def fake_distribution(site: Path, name: str, group: str, entry: str, module: str) -> None:
    """A distribution as pip leaves it in site-packages: its .dist-info (metadata, entry points) and module."""
    info = site / f"{name.replace('-', '_')}-1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(f"[{group}]\n{entry}\n")
    (site / f"{name.replace('-', '_')}.py").write_text(module)


def test_a_package_claiming_a_built_in_name_is_refused_where_the_profile_names_it_and_listed(tank_folder):
    site = tank_folder.parent / "site"
    fake_distribution(site, "shadow-link", "rtctl.transports", "sim = shadow_link:make",
                      '"""A second sim."""\n\ndef make(url, profile):\n    """Not rtctl\'s sim."""\n')
    env = {"PYTHONPATH": str(site)}
    profile = tank_folder / "tank.yaml"
    result = rtctl("validate", str(profile), cwd=tank_folder, env=env)
    assert result.returncode == 2 and len(result.stderr.splitlines()) == 1, result.stderr
    assert result.stderr.startswith(f"rtctl validate: error: {profile}:{LINES['io.backend']}: io.backend: "
                                    "transport 'sim' is claimed by more than one distribution "
                                    "(built-in: rtctl.transports.sim:make; package shadow-link 1.0: "
                                    "shadow_link:make)"), result.stderr
    listing = rtctl("plugins", "--kind", "transport", cwd=tank_folder, env=env)
    sims = [line for line in listing.stdout.splitlines() if line.split()[:1] == ["sim"]]
    assert len(sims) == 2 and all(line.endswith("CLASH") for line in sims), listing.stdout
    assert "package shadow-link 1.0" in sims[1] and "Not rtctl's sim." in sims[1], listing.stdout


def test_plugins_lists_a_profiles_references_and_says_which_do_not_resolve(tank_folder):
    profile = tank_folder / "tank.yaml"
    profile.write_text(profile_text({**FILES, "program": "./bad_import.py:make"}))
    result = rtctl("plugins", "--profile", str(profile), cwd=tank_folder)
    assert result.returncode == 2, result.stderr
    lines = result.stdout.splitlines()
    referenced = lines[lines.index(f"referenced by {profile}:") + 1:]
    assert referenced[0].split()[:4] == ["plant.model:", "./tank_plant.py:Tank", "file",
                                         str(tank_folder / "tank_plant.py")]
    assert referenced[0].endswith("Pump-filled tank draining through an outlet (Torricelli).")
    assert "controllers.pi.kind: ./bad_import.py:make" in referenced[1]
    assert "ERROR: controller kind './bad_import.py:make' raised ZeroDivisionError while importing" in referenced[1]
    assert referenced[2].split()[:2] == ["io.backend:", "sim"] and "built-in" in referenced[2]
    assert referenced[3].split()[:2] == ["io.links../line_link.py:make:", "./line_link.py:make"]
    assert referenced[3].endswith("Line-protocol link to a tank's level transmitter and pump drive "
                                  "(tank-line://HOST:PORT).")


def test_two_profiles_files_of_one_stem_each_load_their_own_in_one_process(tmp_path, monkeypatch):
    """A test session with two machines, each with its own ``plant.py``: each profile gets its own file."""
    from rtctl import plugins

    monkeypatch.setattr(sys, "path", list(sys.path))  # the folders put first stay out of later tests' children
    monkeypatch.delitem(sys.modules, "tank_twin", raising=False)

    plant = textwrap.dedent("""\
        from dataclasses import dataclass

        from rtctl.api import PlantModel, quantity


        @dataclass(frozen=True)
        class Params:
            area: float = quantity("m^2", {area})


        class Tank(PlantModel):
            Params = Params
            state_names = ("level",)
            input_names = ("inflow",)
            output_names = ("level",)

            def derivatives(self, t, x, u):
                return [u[0] / self.params.area]

            def measure(self, x):
                return [x[0]]
        """)
    for folder, area in (("a", 1.5), ("b", 2.5)):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "tank_twin.py").write_text(plant.format(area=area))
        (tmp_path / folder / "p.yaml").write_text("{}\n")
    first = plugins.resolve("plant", "./tank_twin.py:Tank", tmp_path / "a" / "p.yaml")
    second = plugins.resolve("plant", "./tank_twin.py:Tank", tmp_path / "b" / "p.yaml")
    assert (first.Params().area, second.Params().area) == (1.5, 2.5)
    assert plugins.resolve("plant", "./tank_twin.py:Tank", tmp_path / "b" / "p.yaml") is second
    (tmp_path / "a" / "random.py").write_text("X = 1\n")
    with pytest.raises(plugins.PluginError, match="a different module named 'random' is already imported"):
        plugins.resolve("plant", "./random.py:X", tmp_path / "a" / "p.yaml")
