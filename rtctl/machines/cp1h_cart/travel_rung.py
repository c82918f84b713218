"""Rung 1b of both seed 000 PLC flows: the profile's ``travel`` axis on the cart position as a TravelGuard.

One helper for both flows (``plc-flow``, ``plc-flow-fig5``), so that the
guard's checks against the plant are made once: see :func:`travel_guard`.
The guard itself is :class:`rtctl.blocks.travel_guard.TravelGuard`.
"""

from __future__ import annotations

from rtctl.blocks.travel_guard import TravelGuard
from rtctl.errors import ConfigError
from rtctl.profile.schema import Profile


def travel_guard(position_input: str, profile: Profile, kind: str = "plc-flow") -> TravelGuard | None:
    """The guard of the profile's ``travel`` axis on ``position_input`` (None without one), checked against the plant.

    The axis must stop inside the plant's end stops (``travel_half_range``),
    and its deceleration must be one the drive can do: at most the force
    limit over the moving mass (cart + pendulum), when the plant has those.
    ``kind`` (the program's) starts the ConfigError's line.
    """
    index = next((i for i, a in enumerate(profile.travel) if a.position == position_input), None)
    if index is None:
        return None
    axis = profile.travel[index]
    plant = profile.plant.params if profile.plant is not None else None
    rail = getattr(plant, "travel_half_range", None)
    if rail is not None and not axis.limit < rail:
        raise ConfigError(f"{kind}: travel[{index}].limit {axis.limit * 1e3:g} mm ({position_input}) is not inside the "
                          f"plant's end stops at ±{rail * 1e3:g} mm (travel_half_range)")
    if all(hasattr(plant, key) for key in ("force_limit", "cart_mass", "pendulum_mass")):
        most = plant.force_limit / (plant.cart_mass + plant.pendulum_mass)
        if axis.deceleration > most:
            raise ConfigError(f"{kind}: travel[{index}].deceleration {axis.deceleration:g} m/s^2 ({position_input}) is more "
                              f"than the drive can do: force_limit {plant.force_limit:g} N over "
                              f"{plant.cart_mass + plant.pendulum_mass:g} kg = {most:.4g} m/s^2")
    return TravelGuard(axis.limit, axis.deceleration, reaction_time=axis.reaction_time,
                       speed_filter=axis.speed_filter, name=f"travel guard ({position_input})")
