"""The plugin lookup's errors: one line naming the reference, and a user's own traceback below it.

Every message names the reference as the profile wrote it, cut to a short
line; an exception raised in a user's module (at import, in its factory, in
its ``Params``) is shown with that module's frames only, rtctl's, importlib's
and the standard library's left out.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

from rtctl.errors import ConfigError

#: kind -> what a profile calls it in messages
WORDS: dict[str, str] = {"plant": "plant model", "program": "controller kind", "transport": "transport",
                         "machine": "machine"}
_RTCTL_ROOT = str(Path(__file__).resolve().parents[1])
#: the standard library's files (dataclasses' generated __init__, importlib): left out of a user's traceback
_LIBRARY_FILES = (str(Path(dataclasses.__file__).parent) + os.sep,)


class PluginError(ConfigError):
    """A reference that cannot be resolved: unknown, missing, of the wrong type, or failing on import."""


def is_rtctl_file(filename: str) -> bool:
    return filename.startswith(_RTCTL_ROOT + os.sep)


def failure(plugin: Any, exc: BaseException, what: str = "while importing") -> PluginError:
    """One line naming the reference, then the user's own traceback (rtctl's, importlib's, Dask's frames left out)."""
    import traceback   # only for a plugin that failed

    frames = [f for f in traceback.extract_tb(exc.__traceback__)
              if not is_rtctl_file(f.filename) and not f.filename.startswith(_LIBRARY_FILES)
              and not f.filename.startswith("<") and "/importlib/" not in f.filename]
    lines = traceback.format_list(frames) + traceback.format_exception_only(type(exc), exc)
    text = "".join(lines).rstrip()
    first = "".join(traceback.format_exception_only(type(exc), exc)).strip().splitlines()[-1]
    word = WORDS.get(plugin.kind, "Params")
    return PluginError(f"{word} {quoted(plugin.name)} raised {type(exc).__name__} {what} ({plugin.origin}): "
                       f"{first.partition(': ')[2] or first}\nTraceback (most recent call last):\n{text}")


def quoted(text: Any, limit: int = 120) -> str:
    """``repr(text)`` cut to ``limit`` characters: a reference in a message stays one short line."""
    shown = repr(text)
    return shown if len(shown) <= limit else shown[:limit - 4] + "...'"


def shown(path: Any, limit: int = 240) -> str:
    """A path for a message: as it is when printable, else its repr; cut to ``limit`` characters."""
    text = str(path)
    text = text if text.isprintable() else repr(text)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def described(value: Any) -> str:
    if isinstance(value, type):
        return f"class {value.__module__}.{value.__qualname__}"
    if callable(value):
        return f"function {getattr(value, '__module__', '?')}.{getattr(value, '__qualname__', '?')}"
    return f"a {type(value).__name__}"
