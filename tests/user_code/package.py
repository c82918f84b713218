"""Write the user's machine out as a user would: a folder of a profile and its modules, or a package.

:func:`write_folder` puts ``tank.yaml`` beside ``tank_plant.py``, ``pi_level.py`` and ``line_link.py``
and names them as ``./file.py:attr`` references; :func:`write_package` writes the pyproject-based
distribution ``tanklab`` (version :data:`VERSION`) whose entry points register the same three plugins
as ``tank``, ``pi-level`` and ``tank-line``, and a profile naming them by those names.
"""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).resolve().parent
MODULES = ("tank_plant.py", "pi_level.py", "line_link.py")
DISTRIBUTION = "tanklab"
VERSION = "0.3.1"
#: what the package's entry points call the plugins
NAMES = {"plant": "tank", "program": "pi-level", "transport": "tank-line"}
#: the same plugins as references to files beside the profile
FILES = {"plant": "./tank_plant.py:Tank", "program": "./pi_level.py:make", "transport": "./line_link.py:make"}

PROFILE = """\
name: tank-level
description: a user's pump-filled tank on a PI level loop
scan:
  period: 10 ms
  watchdog: {{sensitivity: 5, hard_limit: 500 ms}}
plant:
  model: {plant}
  params: {{area: 0.005}}
  initial: {{level: 0.1 m}}
  max_step: 10 ms
io:
  backend: {backend}
  inputs:
    - {{name: level, unit: m, scaling: {{raw: [0, 1000], eng: [0 m, 1 m]}}}}
  outputs:
    - {{name: pump_voltage, unit: V, limits: [0 V, 10 V], safe: 0 V, scaling: {{raw: [0, 10000], eng: [0 V, 10 V]}}}}
  links:
    {transport}: {{port: 7070, timeout: 200 ms}}
    # the same tank behind a Modbus TCP level transmitter and pump drive (rtctl hil test --link modbus-tcp)
    modbus-tcp:
      inputs: [{{signal: level, address: 0, type: uint16}}]
      outputs: [{{signal: pump_voltage, address: 10, type: uint16}}]
settle: {{signal: input:level, setpoint: 0.5 m, band: 2 %}}
controller: pi
controllers:
  pi:
    kind: {program}
    summary: PI level loop
    params: {{setpoint: 0.5 m}}
"""


def profile_text(references: dict[str, str], backend: str = "sim") -> str:
    """The tank profile naming ``references`` (kind -> reference) with ``io.backend`` ``backend``."""
    quoted = {kind: (f'"{ref}"' if ":" in ref else ref) for kind, ref in references.items()}
    return PROFILE.format(backend=backend, **quoted)


def write_folder(folder: Path) -> Path:
    """``folder/tank.yaml`` and its three modules (./file.py references, no packaging); the profile's path."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in MODULES:
        (folder / name).write_text((HERE / name).read_text())
    path = folder / "tank.yaml"
    path.write_text(profile_text(FILES))
    return path


def write_package(folder: Path) -> Path:
    """The source tree of the ``tanklab`` distribution in ``folder`` (to pip install); returns ``folder``."""
    package = folder / "src" / DISTRIBUTION
    package.mkdir(parents=True, exist_ok=True)
    (package / "__init__.py").write_text('"""tanklab: a tank, its PI level loop and its line-protocol link."""\n')
    for name in MODULES:
        (package / name).write_text((HERE / name).read_text())
    (folder / "pyproject.toml").write_text(f"""\
[build-system]
requires = ["setuptools>=61", "wheel"]
build-backend = "setuptools.build_meta"

[project]
name = "{DISTRIBUTION}"
version = "{VERSION}"
description = "a user's tank-level machine for rtctl"
requires-python = ">=3.11"

[tool.setuptools.packages.find]
where = ["src"]

[project.entry-points."rtctl.plants"]
{NAMES['plant']} = "{DISTRIBUTION}.tank_plant:Tank"

[project.entry-points."rtctl.programs"]
{NAMES['program']} = "{DISTRIBUTION}.pi_level:make"

[project.entry-points."rtctl.transports"]
{NAMES['transport']} = "{DISTRIBUTION}.line_link:make"
""")
    return folder
