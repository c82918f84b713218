"""The public, versioned surface of rtctl: what a user's own machine package builds on.

Everything importable from here is promised under semantic versioning of
``rtctl.api`` (``API_VERSION``): a name is not removed or changed
incompatibly without a major version.  Everything else in the ``rtctl``
package is internal and may change in any release (docs/extending.md).

A user's package registers its plugins through the entry-point groups
``rtctl.plants``, ``rtctl.programs``, ``rtctl.transports`` and
``rtctl.machines``, or a profile names them as ``module:attribute`` or
``./file.py:attribute`` (:mod:`rtctl.plugins`).

Heavier parts (``blocks``, ``testing``) are imported on first use, so a
program module that imports this one adds nothing to rtctl's start-up.
"""

from __future__ import annotations

import importlib
from typing import Any

from rtctl.control.program import Program
from rtctl.errors import ConfigError, DesignError, FieldError, RtctlError, TransportError
from rtctl.image import ProcessImage
from rtctl.plant.builder import build as build_plant
from rtctl.plant.model import PlantModel, integrate, rk4_step
from rtctl.profile.fields import number, option, quantity
from rtctl.transports.base import Status, Transport
from rtctl.transports.link import link_params, parse_url
from rtctl.units import UNITS, parse_quantity

#: version of this surface (semantic versioning): major.minor
API_VERSION = "1.0"

#: submodules imported on first attribute access
_LAZY = {"blocks": "rtctl.blocks", "testing": "rtctl.testing", "plugins": "rtctl.plugins"}

__all__ = [
    "API_VERSION", "ConfigError", "DesignError", "FieldError", "PlantModel", "ProcessImage", "Program", "RtctlError",
    "Status", "Transport", "TransportError", "UNITS", "build_plant", "integrate", "link_params", "number", "option",
    "parse_quantity", "parse_url", "quantity", "rk4_step", *_LAZY,
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module = importlib.import_module(_LAZY[name])
        globals()[name] = module
        return module
    raise AttributeError(f"module 'rtctl.api' has no attribute {name!r}")
