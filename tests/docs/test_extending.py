"""docs/extending.md: every item of rtctl.api is documented, and its Python examples compile and the plant runs."""

from __future__ import annotations

import re

import rtctl.api

from tests.conftest import REPO

TEXT = (REPO / "docs" / "extending.md").read_text()
EXAMPLES = re.findall(r"^```python\n(.*?)^```$", TEXT, flags=re.MULTILINE | re.DOTALL)


def test_every_name_of_rtctl_api_is_documented():
    missing = [name for name in rtctl.api.__all__ if f"`{name}" not in TEXT and f".{name}`" not in TEXT
               and f"{name}(" not in TEXT]
    assert missing == []


def test_every_example_compiles():
    assert len(EXAMPLES) >= 5
    for example in EXAMPLES:
        compile(example, "docs/extending.md", "exec")


def test_the_version_check_and_the_plant_example_run():
    exec(next(e for e in EXAMPLES if "API_VERSION" in e), {})
    namespace: dict = {}
    exec(next(e for e in EXAMPLES if "class Tank(PlantModel)" in e), namespace)
    tank = namespace["Tank"](namespace["TankParams"]())
    x = rtctl.api.integrate(tank, 0.0, [0.0], [1e-3], span=1.0, max_step=1e-3)
    assert 0.0 < x[0] < 1e-3 / 0.1 ** 2          # filling, slower than with no outflow
    assert tank.constrain([-1.0]) == [0.0]
