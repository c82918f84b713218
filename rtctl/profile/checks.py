"""Consistency checks across the fields of a loaded profile (ranges that field metadata cannot state).

The loader runs these after converting every field, so a profile that loads
has: at least one input and one output channel; scaling ranges that are not
empty; output limits in order; every ``safe`` value inside its channel's
limits; reconnect back-off bounds in order; an overvoltage rule whose
continuous limit is below its peak; HMI ranges in order.  Each failure is one
line naming the key path (``error(keypath, expected, found)`` adds the file
and line).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rtctl.profile.schema import Profile

ErrorFactory = Callable[[tuple, str, Any], Exception]


def check_profile(profile: Profile, error: ErrorFactory) -> None:
    """Raise ``error(...)`` for the first inconsistent setting of ``profile``."""
    io = profile.io
    for section in ("inputs", "outputs"):
        if not getattr(io, section):
            raise error(("io", section), "at least one channel", "<an empty list>")
        for i, channel in enumerate(getattr(io, section)):
            _check_channel(channel, ("io", section, i), error)
    fault = io.fault
    if fault.reconnect_min > fault.reconnect_max:
        raise error(("io", "fault", "reconnect_max"), f"a value >= reconnect_min ({fault.reconnect_min:g} s)",
                    fault.reconnect_max)
    for i, disturbance in enumerate(profile.plant.disturbances):
        if disturbance.end is not None and disturbance.end < disturbance.start:
            raise error(("plant", "disturbances", i, "end"), f"a time >= start ({disturbance.start:g} s)",
                        disturbance.end)
    if profile.hmi is not None:
        for i, register in enumerate(profile.hmi.registers):
            if register.minimum is not None and register.maximum is not None and register.minimum > register.maximum:
                raise error(("hmi", "registers", i, "maximum"), f"a value >= minimum ({register.minimum:g})",
                            register.maximum)


def _check_channel(channel, keypath: tuple, error: ErrorFactory) -> None:
    scaling = channel.scaling
    if scaling is not None:
        for name in ("raw", "eng"):
            low, high = getattr(scaling, name)
            if low == high:
                raise error(keypath + ("scaling", name), "a range of two different values", [low, high])
    if channel.limits is not None:
        low, high = channel.limits
        if low > high:
            raise error(keypath + ("limits",), "limits in order [low, high]", [low, high])
        if not low <= channel.safe <= high:
            raise error(keypath + ("safe",), f"a value inside the channel's limits [{low:g}, {high:g}]", channel.safe)
    elif scaling is not None and scaling.clamp:
        low, high = sorted(scaling.eng)
        if not low <= channel.safe <= high:
            raise error(keypath + ("safe",), f"a value inside the channel's engineering range [{low:g}, {high:g}]",
                        channel.safe)
    rule = channel.limiter
    if rule is not None:
        if not 0.0 < rule.continuous <= rule.peak:
            raise error(keypath + ("limiter", "peak"),
                        f"0 < continuous ({rule.continuous:g}) <= peak", rule.peak)
