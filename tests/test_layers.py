"""The layers of the tree hold by test: an AST check of every import in rtctl/ and hil/.

Every ``import`` and ``from ... import`` statement counts, at module level or
inside a function (a lazy import is still a dependency), and so does
``importlib.import_module("...")`` / ``__import__("...")`` with a literal name.
Relative imports are resolved against the importing module.

The rules:

1. **The core knows no machine.**  Nothing outside ``rtctl/machines/`` (the rest
   of ``rtctl/`` and ``hil/``) imports ``rtctl.machines`` or anything under it;
   the core reaches a machine only by the name a profile gives
   (``machine:``, :mod:`rtctl.machine` and :mod:`rtctl.plugins`).
2. **A machine knows no other machine.**  ``rtctl/machines/X/`` imports nothing
   from ``rtctl.machines.Y`` (a user's package could not either).
3. **The synthesis library is below the controllers.**  ``rtctl/synthesis/``
   imports nothing from ``rtctl.control``, nor from the layers above it
   (``rtctl.scan``, ``rtctl.campaign``, ``rtctl.commands``, ``rtctl.web``,
   ``rtctl.hmi``).
4. **The scan path knows no machine and no other process's room.**
   ``rtctl/scan/`` imports nothing from ``rtctl.machines``, ``rtctl.campaign``,
   ``rtctl.web`` or ``rtctl.commands``.
5. **The general controllers are libraries.**  ``rtctl/control/`` imports
   nothing from ``rtctl.campaign``, ``rtctl.commands``, ``rtctl.web`` or
   ``rtctl.scan`` (a program is built by the scan, not the other way round).
6. **The log is below the rooms that read it.**  ``rtctl/log/`` imports nothing
   from ``rtctl.web``, ``rtctl.hmi``, ``rtctl.campaign`` or ``rtctl.commands``
   (a run with ``--log`` and nothing else imports none of them).
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: folder -> the module name its files are imported as
PACKAGES = {"rtctl": "rtctl", "hil": "rtctl_hil"}
MACHINES = "rtctl.machines"


def _module_name(path: Path) -> str:
    top = path.relative_to(ROOT).parts[0]
    parts = list(path.relative_to(ROOT / top).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join([PACKAGES[top], *parts])


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            found.append((node.lineno, module))
            found += [(node.lineno, f"{module}.{alias.name}") for alias in node.names]
        elif (isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant)
              and isinstance(node.args[0].value, str)
              and (getattr(node.func, "attr", None) == "import_module"
                   or getattr(node.func, "id", None) in ("import_module", "__import__"))):
            found.append((node.lineno, node.args[0].value))
    return found


def _files(folder: str) -> list[Path]:
    return sorted((ROOT / folder).rglob("*.py"))


def _under(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def _violations(files, forbidden, allowed=lambda path, module: False) -> list[str]:
    return [f"{path.relative_to(ROOT)}:{line}: imports {module}"
            for path in files for line, module in _imports(path)
            if any(_under(module, f) for f in forbidden) and not allowed(path, module)]


def test_the_import_walk_sees_lazy_relative_and_importlib_imports(tmp_path, monkeypatch):
    """The checker itself: a lazy import, a relative import and import_module are all found."""
    folder = tmp_path / "rtctl" / "control"
    folder.mkdir(parents=True)
    probe = folder / "probe.py"
    probe.write_text("import importlib\n"
                     "def f():\n    from rtctl.machines.cp1h_cart import plc_cart\n"
                     "from ..machines import quanser_rip\n"
                     "importlib.import_module('rtctl.machines.gobilda_cart')\n", encoding="utf-8")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    modules = {m for _, m in _imports(probe)}
    assert {"rtctl.machines.cp1h_cart", "rtctl.machines.quanser_rip", "rtctl.machines.gobilda_cart"} <= modules
    assert len(_violations([probe], [MACHINES])) == 5


def test_nothing_outside_the_machines_imports_a_machine():
    core = [p for p in _files("rtctl") if not _under(_module_name(p), MACHINES)] + _files("hil")
    assert len(core) > 50
    assert _violations(core, [MACHINES]) == []


@pytest.mark.parametrize("machine", sorted(p.name for p in (ROOT / "rtctl" / "machines").iterdir()
                                           if (p / "__init__.py").is_file()))
def test_a_machine_imports_no_other_machine(machine):
    own = f"{MACHINES}.{machine}"
    files = _files(f"rtctl/machines/{machine}")
    assert files
    assert _violations(files, [MACHINES], allowed=lambda path, module: _under(module, own)
                       or module == MACHINES) == []


def test_the_synthesis_library_is_below_the_controllers():
    files = _files("rtctl/synthesis")
    assert files
    assert _violations(files, ["rtctl.control", "rtctl.scan", "rtctl.campaign", "rtctl.commands", "rtctl.web",
                               "rtctl.hmi", MACHINES]) == []


def test_the_scan_path_imports_no_machine_campaign_or_web():
    files = _files("rtctl/scan")
    assert files
    assert _violations(files, [MACHINES, "rtctl.campaign", "rtctl.web", "rtctl.commands"]) == []


def test_the_general_controllers_import_no_campaign_command_or_scan():
    files = _files("rtctl/control")
    assert files
    assert _violations(files, ["rtctl.campaign", "rtctl.commands", "rtctl.web", "rtctl.scan", MACHINES]) == []


def test_the_log_imports_no_web_hmi_campaign_or_command():
    files = _files("rtctl/log")
    assert files
    assert _violations(files, ["rtctl.web", "rtctl.hmi", "rtctl.campaign", "rtctl.commands", MACHINES]) == []
