"""A user's own modules to a Dask cluster's workers: the profile-relative files a campaign's profile names.

A campaign whose profile names ``./tank_plant.py:Tank`` or a module beside it
(``tank_plant:Tank``) needs those files on every worker, which may be another
machine.  :class:`UserModules` is a Dask worker plugin that carries them
(:func:`rtctl.plugins.files.user_files`), writes them under the worker's local
directory, puts that folder first on the worker's ``sys.path`` and tells
:mod:`rtctl.plugins` where the copies of each original folder are, so the
worker imports them by the same module names: when it unpickles a trial
(whose profile holds the user's ``Params``) and when it resolves the
profile's references.  Registered with ``Client.register_plugin``, it also
reaches workers that join or restart later.  An installed package is not
shipped: install it on the workers, as any Dask dependency.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from distributed.diagnostics.plugin import WorkerPlugin

from rtctl import plugins


def digest(files: dict[str, dict[str, bytes]]) -> str:
    """A short hash of every folder, path and byte shipped (the plugin's name; equal files, one plugin)."""
    h = hashlib.sha256()
    for folder in sorted(files):
        h.update(folder.encode() + b"\0")
        for name in sorted(files[folder]):
            h.update(name.encode() + b"\0" + hashlib.sha256(files[folder][name]).digest())
    return h.hexdigest()[:16]


class UserModules(WorkerPlugin):
    """Worker plugin writing a profile's own modules on each worker and making them importable.

    Parameters
    ----------
    files
        ``{original folder: {relative path: bytes}}`` as :func:`rtctl.plugins.files.user_files` returns.
    """

    def __init__(self, files: dict[str, dict[str, bytes]]) -> None:
        self.files = files
        self.name = f"rtctl-user-modules-{digest(files)}"

    def setup(self, worker) -> None:
        base = Path(worker.local_directory) / "rtctl-user-modules" / digest(self.files)
        for folder, contents in self.files.items():
            copy = base / hashlib.sha256(folder.encode()).hexdigest()[:12]
            for name, data in contents.items():
                path = copy / name
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(data)
            plugins.add_shipped(folder, str(copy))
