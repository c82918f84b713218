"""Every check ``rtctl run`` makes before its first cycle, in one place: ``rtctl validate`` runs the same.

So "validate ok" means "run starts" (link reachability and the machine's
timing aside, which only opening the link and measuring can tell).  In order:

1. the channels' scaling, limits and safe values build into the input and output stages;
2. each controller is built and designed (Riccati equations, filters, QP set-up);
   a design that fails numerically (no Riccati solution, a singular matrix) is
   one line naming the controller and its weights;
3. each controller binds to the process image (the channels it needs exist);
4. the transport is built from ``io.backend`` or ``--io URL`` (URL, link
   settings, the link's timing arithmetic), not opened;
5. the HMI register map resolves against the image and the program that will
   run (``param:`` names are online parameters of that controller);
6. ``log.signals`` name columns a log of that program can record;
7. ``settle`` names signals of each checked program (``trace:`` names);
8. ``retain.names`` are online parameters or block states of each checked
   controller that retains values.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from rtctl.control.program import Program
from rtctl.errors import ConfigError, DesignError
from rtctl.profile.record import record
from rtctl.profile.schema import Profile
from rtctl.scaling.linear import InputStage, OutputStage
from rtctl.scan.runtime import build_program, build_transport, new_image
from rtctl.transports.base import Transport

#: parameters named in a design-failure message (the weights and gains of the seeds' designs)
_WEIGHT_FIELDS = ("Q", "R", "gain", "state_weights", "input_weight", "output_weights", "slack_weight")


@record
class Checked:
    """What passed: the program that will run (built, designed) and the transport (built, not open)."""

    program: Program
    transport: Transport | None


def preflight(profile: Profile, controller: str | None = None, url: str | None = None, *,
              every_controller: bool = False, hmi: bool = True, log: bool = True,
              sim_options: dict | None = None, transport: bool = True) -> Checked:
    """Run the start-up checks; raise ConfigError (one line) for the first that fails.

    Parameters
    ----------
    controller
        The controller that will run (default: the profile's).
    url
        ``--io URL`` over ``io.backend``.
    every_controller
        Build and design every controller of the profile (``rtctl validate``),
        not only the one that will run.
    transport
        Build the transport (``rtctl validate`` of a profile without a plant
        and no ``--io`` has none to build: it runs on field I/O only).
    hmi, log
        Check the HMI register map (the registers served for each checked controller) /
        ``log.signals`` against the program that will run.
    """
    InputStage(profile.io.inputs)
    OutputStage(profile.io.outputs)
    running = controller or profile.controller
    profile.controller_config(running)
    names = list(profile.controllers) if every_controller else [running]
    programs = {name: build_designed(profile, name) for name in names}
    image = new_image(profile)
    for program in programs.values():
        program.bind(image)
    program = programs[running]
    if profile.settle is not None:
        from rtctl.log.settle import SettleVerdict

        for name, built in programs.items():
            try:
                SettleVerdict.for_profile(profile).bind(image, built)
            except ConfigError as exc:
                raise ConfigError(f"{profile.path}: controllers.{name}: {exc}") from None
    transport = build_transport(profile, url, **(sim_options or {})) if transport else None
    if hmi and profile.hmi is not None:
        from rtctl.hmi import sources

        for name, built in programs.items():  # each controller gets the registers served for it
            sources.check(profile.hmi, profile.path, name, image, built)
    if profile.retain is not None:
        from rtctl.retain.store import applies, retained_kinds

        for name, built in programs.items():
            if applies(profile, name):
                retained_kinds(profile, built)
    if log and profile.log.signals:
        from rtctl.log.recorder import check_signals

        check_signals(profile.log.signals, image, program)
    return Checked(program, transport)


def build_designed(profile: Profile, name: str) -> Program:
    """:func:`~rtctl.scan.runtime.build_program`, a numerical design failure as one ConfigError line."""
    try:
        return build_program(profile, name)
    except DesignError as exc:  # rtctl's own check of the result: it names the design and its weights
        config = profile.controllers[name]
        raise ConfigError(f"{profile.path}: controllers.{name} ({config.kind}): design failed: {exc}") from None
    except ConfigError:
        raise
    except (np.linalg.LinAlgError, ArithmeticError, ValueError, MemoryError, TypeError, IndexError) as exc:
        config = profile.controllers[name]
        weights = _weights(config.params)
        detail = " ".join(str(exc).split()) or type(exc).__name__
        raise ConfigError(f"{profile.path}: controllers.{name} ({config.kind}): design failed: "
                          f"{type(exc).__name__}: {detail[:200]}"
                          + (f"; weights {weights}" if weights else "")) from None


def _weights(params) -> str:
    if not dataclasses.is_dataclass(params):
        return ""
    return ", ".join(f"{f.name}={getattr(params, f.name)!r}" for f in dataclasses.fields(params)
                     if f.name in _WEIGHT_FIELDS and getattr(params, f.name) not in (None, ()))

