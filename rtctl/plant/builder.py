"""Build a profile's plant: the one place a plant model is instantiated from a profile.

Plant names (states, inputs, measured signals) may follow from the plant's
``Params`` (the generic plants), so everything that needs them reads them from
a built plant, through :func:`build`.
"""

from __future__ import annotations

from typing import Any

from rtctl import plugins
from rtctl.errors import ConfigError
from rtctl.plant.model import PlantModel


def build(profile: Any, params: Any = None) -> PlantModel:
    """The profile's plant model, built with ``params`` (default: the profile's ``plant.params``).

    Raises
    ------
    ConfigError
        When the profile has no ``plant:`` section (see :func:`require`).
    """
    require(profile)
    return plugins.build("plant", profile.plant.model, profile.path,
                         profile.plant.params if params is None else params, key=("plant", "model"))


def require(profile: Any, what: str = "a simulated run") -> None:
    """Refuse, in one line, a profile without a ``plant:`` section for ``what`` needs one."""
    if getattr(profile, "plant", None) is None:
        raise ConfigError(f"{profile.path or profile.name}: {what} needs a plant, and profile {profile.name!r} "
                          "has no plant: section (it runs on field I/O only: rtctl run --io URL)")
