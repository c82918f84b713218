"""The plugins a profile names and the user's own files they stand on.

:func:`references` lists every reference of a profile (``rtctl plugins
--profile``, the campaign engine); :func:`user_files` collects the user's
modules those references need, so that the campaign engine can ship them to
a cluster's workers, which import the copies by the same module names
(:func:`rtctl.plugins.add_shipped`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rtctl import plugins


def references(profile: Any) -> list[tuple[str, str, str]]:
    """``(key, kind, reference)`` for every plugin a profile names, in profile order.

    ``profile`` is a :class:`~rtctl.profile.schema.Profile` or the plain mapping
    read from its YAML (so a profile that does not load can still be listed).
    """
    data = _as_mapping(profile)
    found: list[tuple[str, str, str]] = []
    plant = data.get("plant")
    if isinstance(plant, dict) and isinstance(plant.get("model"), str):
        found.append(("plant.model", "plant", plant["model"]))
    controllers = data.get("controllers")
    for name, config in (controllers.items() if isinstance(controllers, dict) else ()):
        if isinstance(config, dict) and isinstance(config.get("kind"), str):
            found.append((f"controllers.{name}.kind", "program", config["kind"]))
    io = data.get("io") if isinstance(data.get("io"), dict) else {}
    backend = io.get("backend", "sim")
    if isinstance(backend, str) and backend:
        found.append(("io.backend", "transport", backend.split("://", 1)[0]))
    links = io.get("links")
    for name in (links if isinstance(links, dict) else ()):
        if isinstance(name, str):
            found.append((f"io.links.{name}", "transport", name))
    return found


def _as_mapping(profile: Any) -> dict:
    if isinstance(profile, dict):
        return profile
    return {"plant": {"model": profile.plant.model},
            "controllers": {name: {"kind": c.kind} for name, c in profile.controllers.items()},
            "io": {"backend": profile.io.backend, "links": dict(profile.io.links or {})}}


#: the most bytes of user modules shipped to a cluster's workers
MAX_SHIPPED_BYTES = 16 * 1024 * 1024


def user_files(profile: Any) -> dict[str, dict[str, bytes]]:
    """The user's own modules a profile's references need on another machine, by their folder.

    ``{folder: {relative path: bytes}}``: for a ``./file.py:attr`` reference
    the ``.py`` files beside that file; for a ``module:attr`` reference found
    under the profile's folder (the import root, not an installed package)
    the ``.py`` files of that folder and of the module's top-level package.
    Installed packages are not shipped (install them on the workers).
    """
    shipped: dict[str, dict[str, bytes]] = {}
    origin = getattr(profile, "path", None)
    for _, kind, reference in references(profile):
        if not plugins.is_reference(reference):
            continue
        plugin = plugins.find(kind, reference, origin)
        where = plugin.value.rpartition(":")[0]
        if plugin.origin.startswith("file "):
            root, package = Path(where).resolve().parent, None
        else:
            root, package = plugins.import_root(origin), where.split(".", 1)[0]
            if not ((root / f"{package}.py").is_file() or (root / package / "__init__.py").is_file()):
                continue  # an installed package (or none): not ours to ship
        files = shipped.setdefault(str(root), {})
        paths = sorted(root.glob("*.py"))
        if package and (root / package).is_dir():
            paths += sorted((root / package).rglob("*.py"))
        for path in paths:
            files.setdefault(path.relative_to(root).as_posix(), path.read_bytes())
    total = sum(len(data) for files in shipped.values() for data in files.values())
    if total > MAX_SHIPPED_BYTES:
        raise plugins.PluginError(f"{origin}: the profile's own modules come to {total / 2**20:.1f} MiB, expected at most "
                          f"{MAX_SHIPPED_BYTES // 2**20} MiB to ship to the workers (install them as a package)")
    return shipped
