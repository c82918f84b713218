"""Consistency checks across the fields of a loaded profile (ranges that field metadata cannot state).

The loader runs these after converting every field, so a profile that loads
has: channel signals and initial states its built plant has (when it has one);
at least one input and one output channel; scaling ranges that are not
empty; output limits in order; every ``safe`` value inside its channel's
limits; reconnect back-off bounds in order; an overvoltage rule whose
continuous limit is below its peak; HMI ranges in order, a ramped
register (``on_large_step: ramp``) with the ``max_step`` that is its rate, and a set
point's range (``within``) inside the travel or balance limit it names;
``travel`` axes on input channels in m (and a controller's
``unguarded_travel`` naming them); retained names
once each; ``settle`` naming its channels.  Each failure is one
line naming the key path (``error(keypath, expected, found)`` adds the file
and line).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rtctl.profile.schema import Profile

ErrorFactory = Callable[[tuple, str, Any], Exception]


def check_plant_names(profile: Profile, error: ErrorFactory) -> None:
    """Channel signals and initial states name what the built plant measures, takes and holds.

    The names come from a built plant (:func:`rtctl.plant.build`): a generic
    plant's follow from its ``params``.  A profile without a plant has none to check.
    """
    if profile.plant is None:
        return
    from rtctl.plant import build

    model = build(profile)
    for i, channel in enumerate(profile.io.inputs):
        if channel.source not in model.output_names:
            raise error(("io", "inputs", i, "signal"),
                        f"a signal the {model.model} plant measures ({', '.join(model.output_names)})", channel.source)
    for i, channel in enumerate(profile.io.outputs):
        if channel.source not in model.input_names:
            raise error(("io", "outputs", i, "signal"),
                        f"an input of the {model.model} plant ({', '.join(model.input_names)})", channel.source)
    for state in (profile.plant.initial or {}):
        if state not in model.state_names:
            raise error(("plant", "initial", state), f"a state of {model.model} ({', '.join(model.state_names)})",
                        state)


def _check_settle(profile: Profile, error: ErrorFactory) -> None:
    """``settle.signal`` and a signal ``settle.setpoint`` name channels the profile has (trace: is checked at start)."""
    channels = [f"input:{c.name}" for c in profile.io.inputs] + [f"output:{c.name}" for c in profile.io.outputs]
    watch = profile.settle
    for key in ("signal", "setpoint"):
        value = getattr(watch, key)
        if isinstance(value, str) and not value.startswith("trace:") and value not in channels:
            raise error(("settle", key), f"a channel ({', '.join(channels)}) or trace:NAME", value)


def check_profile(profile: Profile, error: ErrorFactory) -> None:
    """Raise ``error(...)`` for the first inconsistent setting of ``profile``."""
    io = profile.io
    for section in ("inputs", "outputs"):
        if not getattr(io, section):
            raise error(("io", section), "at least one channel", "<an empty list>")
        for i, channel in enumerate(getattr(io, section)):
            _check_channel(channel, ("io", section, i), error)
    if profile.settle is not None:
        _check_settle(profile, error)
    fault = io.fault
    if fault.reconnect_min > fault.reconnect_max:
        raise error(("io", "fault", "reconnect_max"), f"a value >= reconnect_min ({fault.reconnect_min:g} s)",
                    fault.reconnect_max)
    for i, disturbance in enumerate(profile.plant.disturbances if profile.plant else ()):
        if disturbance.end is not None and disturbance.end < disturbance.start:
            raise error(("plant", "disturbances", i, "end"), f"a time >= start ({disturbance.start:g} s)",
                        disturbance.end)
    _check_travel(profile, error)
    if profile.hmi is not None:
        for i, register in enumerate(profile.hmi.registers):
            if register.minimum is not None and register.maximum is not None and register.minimum > register.maximum:
                raise error(("hmi", "registers", i, "maximum"), f"a value >= minimum ({register.minimum:g})",
                            register.maximum)
            if register.on_large_step == "ramp" and register.max_step is None:
                raise error(("hmi", "registers", i, "on_large_step"), "refuse, or a max_step (the ramp's rate per "
                            "second) beside ramp", register.on_large_step)
            if register.within is not None:
                _check_within(profile, register, ("hmi", "registers", i), error)
    if profile.retain is not None:
        _check_retain(profile, error)


def _check_travel(profile: Profile, error: ErrorFactory) -> None:
    """``travel``: each axis's position an input channel in m, named once; ``unguarded_travel`` names axes."""
    units = {c.name: c.unit for c in profile.io.inputs}
    seen: list[str] = []
    for i, axis in enumerate(profile.travel):
        if units.get(axis.position) != "m" or axis.position in seen:
            metres = ", ".join(name for name, unit in units.items() if unit == "m") or "none"
            raise error(("travel", i, "position"), f"an input channel in m, once ({metres})", axis.position)
        seen.append(axis.position)
    for name, config in profile.controllers.items():
        for i, channel in enumerate(config.unguarded_travel):
            if channel not in seen:
                raise error(("controllers", name, "unguarded_travel", i),
                            f"the position of a travel axis ({', '.join(seen) or 'none'})", channel)


def _check_within(profile: Profile, register, keypath: tuple, error: ErrorFactory) -> None:
    """A set point's writable range inside the machine limit its ``within`` names (travel:CHANNEL or balance)."""
    kind, _, channel = register.within.partition(":")
    if kind == "travel":
        axis = next((a for a in profile.travel if a.position == channel), None)
        if axis is None:
            axes = ", ".join(f"travel:{a.position}" for a in profile.travel) or "no travel axes"
            raise error(keypath + ("within",), f"travel:CHANNEL of an axis of the profile's travel ({axes})",
                        register.within)
        unit, low, high, what = "m", -axis.limit, axis.limit, f"the travel limit ±{axis.limit:g} m of {channel}"
    elif register.within == "balance" and profile.balance is not None:
        watch = profile.balance
        unit, low, high = "rad", watch.upright - watch.region, watch.upright + watch.region
        what = f"the balance region {watch.upright:g} ± {watch.region:g} rad"
    else:
        raise error(keypath + ("within",), "travel:CHANNEL or balance (with a balance section)", register.within)
    if register.unit != unit:
        raise error(keypath + ("unit",), f"{unit}, the unit of {what}", register.unit)
    for key, bound in (("minimum", register.minimum), ("maximum", register.maximum)):
        if bound is None or not low < bound < high:
            raise error(keypath + (key,), f"a {unit} value inside {what}, not on or beyond it", bound)


def _check_retain(profile: Profile, error: ErrorFactory) -> None:
    """``retain``: at least one name, each once, and controllers the profile has."""
    retain = profile.retain
    if not retain.names:
        raise error(("retain", "names"), "at least one parameter or block-state name", "<an empty list>")
    for i, name in enumerate(retain.names):
        if not name or name in retain.names[:i]:
            raise error(("retain", "names", i), "each name once, not empty", name)
    for i, name in enumerate(retain.controllers):
        if name not in profile.controllers:
            raise error(("retain", "controllers", i), f"controllers of the profile ({', '.join(profile.controllers)})",
                        name)
    if retain.file is not None and not retain.file.strip():
        raise error(("retain", "file"), "a file path", retain.file)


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
