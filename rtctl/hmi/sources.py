"""The HMI register map of one run and where each register reads its value.

:class:`rtctl.hmi.server.HmiServer` builds its map and readers here, and
``rtctl run``'s preflight (:func:`rtctl.scan.preflight.preflight`) checks a
profile's ``hmi`` section with the same functions without importing the
server, its threads and its child process: a run that serves no HMI
(``--fast``, ``--no-hmi``) still refuses a bad register or ``hmi.allow``
entry, with the same line.
"""

from __future__ import annotations

import dataclasses

from rtctl.errors import ConfigError
from rtctl.hmi.allow import allowed_networks
from rtctl.hmi.register_map import RegisterMap, served_registers
from rtctl.profile.schema import HmiConfig

#: ``stats:`` counters (plain counts)
STATS_COUNTERS = ("cycles", "overruns", "overruns_runtime", "overruns_host", "missed_slots",
                  "io_bad_cycles", "safe_cycles")
#: ``stats:HISTOGRAM.FIELD``: histograms of durations, fields in seconds
STATS_HISTOGRAMS = ("latency", "cycle", "cpu", "program", "period", "gc")
STATS_FIELDS = ("min", "max", "mean", "count")


def served_map(config: HmiConfig, where: str, controller: str | None) -> tuple[HmiConfig, RegisterMap]:
    """The section with only the registers served for ``controller`` (None: all), and their map.

    ConfigError (prefixed ``where``, the profile file) for a bad register or
    ``hmi.allow`` entry.
    """
    if controller is not None:
        config = dataclasses.replace(config, registers=served_registers(config.registers, controller))
    register_map = RegisterMap(config.registers, config.read_only, where=f"{where}: hmi.registers")
    try:
        allowed_networks(config.allow)
    except ValueError as exc:
        raise ConfigError(f"{where}: hmi.allow: expected IP addresses or networks; {exc}") from None
    return config, register_map


def resolve(register_map: RegisterMap, where: str, image, program) -> tuple[list, list[tuple[list, int]]]:
    """One reader per register, in map order, and the (values, index) slots the snapshot copies.

    ConfigError for a source that ``image`` or ``program`` lacks.
    """
    parameters = program.parameters()
    slots: list[tuple[list, int]] = []
    readers = []
    for register in register_map.registers:
        kind, target, name = register.kind, register.target, register.config.name
        at = f"{where}: hmi.registers {name!r} source {register.config.source!r}"
        if kind in ("input", "output", "trace"):
            if kind == "input":
                values, index = image.inputs, image.input_index(target) if target in image.input_names else None
                known = image.input_names
            elif kind == "output":
                values, index = image.outputs, image.output_index(target) if target in image.output_names else None
                known = image.output_names
            else:
                values = program.trace
                index = program.trace_names.index(target) if target in program.trace_names else None
                known = program.trace_names
            if index is None:
                raise ConfigError(f"{at}: expected one of {', '.join(known) or '(none)'}")
            readers.append(("snapshot", len(slots)))
            slots.append((values, index))
        elif kind == "param":
            if target not in parameters:
                raise ConfigError(f"{at}: {program.kind} has online parameters "
                                  f"{', '.join(sorted(parameters)) or '(none)'}")
            readers.append(("param", target))
        elif kind == "status":
            if target not in ("state", "fault", "cycle", "time"):
                raise ConfigError(f"{at}: expected status:state, status:fault, status:cycle or status:time")
            readers.append(("status", target))
        else:
            histogram, _, field = target.partition(".")
            if not ((target in STATS_COUNTERS and not field) or
                    (histogram in STATS_HISTOGRAMS and field in STATS_FIELDS)):
                raise ConfigError(f"{at}: expected one of {', '.join(STATS_COUNTERS)} or HISTOGRAM.FIELD "
                                  f"with HISTOGRAM in {', '.join(STATS_HISTOGRAMS)} and FIELD in "
                                  f"{', '.join(STATS_FIELDS)}")
            readers.append(("stats", (histogram, field) if field else (target, "")))
    return readers, slots


def check(config: HmiConfig, where: str, controller: str, image, program) -> None:
    """The start-up check of the registers served while ``controller`` runs (ConfigError, one line)."""
    _, register_map = served_map(config, where, controller)
    resolve(register_map, where, image, program)
