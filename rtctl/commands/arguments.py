"""Command-line values shared by the subcommands: durations, numbers in a range, CPUs, loopback hosts and ports,
and output files checked writable first.

Each ``type=`` function raises :class:`argparse.ArgumentTypeError`, which the
CLI prints as one line (``rtctl CMD: error: argument --flag: expected ...``, exit 2).
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable

from rtctl.errors import ConfigError


def check_writable(flag: str, path: str) -> None:
    """ConfigError (one line, exit 2) unless ``path`` can be created or overwritten.

    An existing file is opened for appending (nothing written); a new one is
    created and removed again, so a directory that refuses files (``/proc``,
    a read-only mount) is found now, not after the run.
    """
    directory = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise ConfigError(f"{flag} {path}: is a directory; expected a file name")
    if not os.path.isdir(directory):
        raise ConfigError(f"{flag} {path}: no such directory {directory}")
    existed = os.path.exists(path)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | (0 if existed else os.O_CREAT | os.O_EXCL), 0o644)
    except OSError as exc:
        raise ConfigError(f"{flag} {path}: not writable ({exc.strerror or exc})") from None
    os.close(fd)
    if not existed:
        os.unlink(path)


def seconds(text: str) -> float:
    """An argparse type: a positive, finite duration (``20``, ``20 s``, ``500 ms``), in s."""
    from rtctl.units import parse_quantity

    try:
        value = parse_quantity(text, "s")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"a positive duration, got {text!r}")
    return value


def number(dimension: str = "1", minimum: float | None = None, maximum: float | None = None, *,
           infinite: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite quantity of ``dimension`` (a bare number is SI; ``2 ms``, ``50 %``) in
    [``minimum``, ``maximum``]; with ``infinite`` also ``inf`` (for good)."""
    from rtctl.units import parse_quantity

    low = "" if minimum is None else f">= {minimum:g}"
    high = "" if maximum is None else f"<= {maximum:g}"
    wanted = " and ".join(w for w in (low, high) if w) or "any value"
    wanted = f"a finite number {wanted}" + (" (or inf)" if infinite else "")

    def convert(text: str) -> float:
        if infinite and text.strip().lower() in ("inf", "+inf", "infinity"):
            return math.inf
        try:
            value = parse_quantity(text, dimension)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {wanted}, found {text!r}") from None
        if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
            raise argparse.ArgumentTypeError(f"expected {wanted}, found {text!r}")
        return value

    convert.__name__ = "number"
    return convert


def whole(minimum: int, maximum: int | None = None) -> Callable[[str], int]:
    """An argparse type: a whole number in [``minimum``, ``maximum``]."""
    wanted = f"a whole number >= {minimum}" if maximum is None else f"a whole number {minimum}-{maximum}"

    def convert(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {wanted}, found {text!r}") from None
        if value < minimum or (maximum is not None and value > maximum):
            raise argparse.ArgumentTypeError(f"expected {wanted}, found {text!r}")
        return value

    convert.__name__ = "whole"
    return convert


#: an argparse type: a TCP port to listen on, 0 (a free one) to 65535
port = whole(0, 65535)


def cpu(text: str) -> int:
    """An argparse type: a CPU this process may run on (``os.sched_getaffinity``), for pinning."""
    from rtctl.scan.doctor_checks import format_cpu_list

    allowed = os.sched_getaffinity(0)
    try:
        value = int(text)
    except ValueError:
        value = None
    if value not in allowed:
        raise argparse.ArgumentTypeError(f"expected a CPU this process may run on ({format_cpu_list(allowed)}), "
                                         f"found {text!r}")
    return value


def loopback_host(text: str) -> str:
    """An argparse type: a literal IPv4 loopback address (127.0.0.0/8) or ``localhost``; never resolved.

    ``''`` and ``0.0.0.0`` (every interface), any other name, and IPv6 (the
    emulators listen on IPv4) are refused.
    """
    from rtctl.web.address import is_loopback

    if ":" in text or not is_loopback(text):
        raise argparse.ArgumentTypeError(f"expected an IPv4 loopback address (127.0.0.1) or localhost; names are "
                                         f"not resolved, IPv6 is not served; found {text!r}")
    return text
