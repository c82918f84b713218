"""Where a profile key is written, for start-up checks that run after the load (against the built program).

The loader's own errors carry ``FILE:LINE``; a check that needs the program
(``retain.names`` against its parameters and block states) runs later, when the
line numbers are gone, and finds the line again here.
"""

from __future__ import annotations

from pathlib import Path

from rtctl.errors import ConfigError
from rtctl.profile.yaml_source import dotted, read_yaml


def key_where(path: str, keypath: tuple) -> str:
    """``FILE:LINE: KEY`` for ``keypath`` (e.g. ``("retain", "names", 2)`` -> ``x.yaml:41: retain.names[2]``).

    Without the line when the key is not in the file (it came from an
    ``--override``) or the file cannot be read again.
    """
    line = None
    try:
        _, marks = read_yaml(Path(path))
    except ConfigError:
        marks = {}
    for n in range(len(keypath), 0, -1):
        if keypath[:n] in marks:
            line = marks[keypath[:n]]
            break
    return f"{path}:{line}: {dotted(keypath)}" if line else f"{path}: {dotted(keypath)}"
