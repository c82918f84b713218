"""A campaign spec: YAML naming a profile, its controllers and the quantities swept, validated like a profile.

::

    name: cp1h-cart-mass-length
    profile: cp1h-cart
    controllers: [default]        # 'default' is the profile's default controller
    duration: 10 s
    trials: 50                    # random draws per grid point (and per controller)
    seed: 1
    parameters:
      plant.pendulum_mass: {uniform: [80 %, 120 %], relative: true}
      initial.pendulum_angle: {uniform: [-5 deg, 5 deg]}
      noise.pendulum_angle: {value: 0.1 deg}
      link.latency: {grid: [0 ms, 2 ms, 4 ms]}

Targets (the key of each ``parameters`` entry): ``plant.NAME`` (a field of the
plant model's ``Params``), ``initial.STATE``, ``noise.CHANNEL`` (sensor noise
std dev of an input channel), ``link.latency`` / ``link.jitter`` (s) /
``link.drop`` (probability of a lost sample), ``disturbances[I].FIELD`` (the
profile's ``plant.disturbances`` first, then the spec's own ``disturbances``)
and ``controller.NAME`` (a field of every campaign controller's ``Params``;
the controller is redesigned for each distinct value).  Each draws from
exactly one of ``uniform: [low, high]``, ``normal: [mean, std]``,
``grid: [v, ...]`` (grids multiply: every combination) or ``value: v``; with
``relative: true`` the numbers are factors on the profile's nominal value.
Values carry the target's unit (``5 deg``, ``2 ms``, ``80 %``).  One factor
can scale several targets together, each to a power, under a name of its own
(a uniform rod's length scales its centre-of-mass distance and, squared, its
inertia; its mass scales the inertia too — factors on one target multiply)::

      pendulum length: {uniform: [80 %, 120 %], relative: true,
                        targets: {plant.pendulum_com_distance: 1, plant.pendulum_inertia: 2}}

Errors are one line each, ``file:line: key.path: expected ..., found ...``,
with the loader helpers of :mod:`rtctl.profile.loader`.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rtctl import plugins
from rtctl.plant import build
from rtctl.errors import ConfigError
from rtctl.profile.fields import number, option, quantity
from rtctl.profile.loader import _Converter, find_profile, load_profile
from rtctl.profile.yaml_source import read_yaml
from rtctl.profile.schema import MAX_DISTURBANCES, Disturbance, Profile
from rtctl.scan.session import duration_bound

DEFAULT_CONTROLLER = "default"
LINK_FIELDS = {"latency": ("s", 0.0, None), "jitter": ("s", 0.0, None), "drop": ("1", 0.0, 1.0)}
_DISTURBANCE_TARGET = re.compile(r"^disturbances\[(\d+)\]\.(\w+)$")
DRAW_KINDS = ("uniform", "normal", "grid", "value")
TARGET_PREFIXES = ("plant.", "initial.", "noise.", "link.", "controller.", "disturbances[")


@dataclass(frozen=True, kw_only=True)
class Draw:
    """How one swept quantity is drawn; exactly one of uniform, normal, grid, value."""

    uniform: tuple[float, float] | None = quantity("@unit", None, doc="[low, high], uniform")
    normal: tuple[float, float] | None = quantity("@unit", None, doc="[mean, std dev], Gaussian")
    grid: tuple[float, ...] | None = quantity("@unit", None, doc="every value in turn (grids multiply)")
    value: float | None = quantity("@unit", None, doc="one fixed value")
    relative: bool = option(False, doc="the numbers are factors on the profile's nominal value")
    targets: dict[str, float] = option(None, doc="relative only: the targets one factor scales, target -> "
                                                 "exponent (e.g. a rod's length: com distance 1, inertia 2)")

    @property
    def kind(self) -> str:
        return next(k for k in DRAW_KINDS if getattr(self, k) is not None)


@dataclass(frozen=True, kw_only=True)
class Balance:
    """What 'balanced' means: ``state`` within ``fall_angle`` of ``upright`` for the whole run, no fault."""

    state: str = option("pendulum_angle", doc="the plant state (true, not measured) of the pendulum angle")
    upright: float = quantity("rad", 0.0, doc="its upright value")
    fall_angle: float = quantity("rad", math.radians(30.0), minimum=0.0, exclusive_minimum=True,
                                 doc="farther than this from upright = fell")


@dataclass(frozen=True, kw_only=True)
class CampaignSpec:
    """The YAML keys of a campaign file."""

    name: str = option(doc="campaign name (results file, figure titles)")
    description: str = option("", doc="one line")
    profile: str = option(doc="profile name or path (a path is relative to the spec file)")
    controllers: tuple[str, ...] = option((DEFAULT_CONTROLLER,), doc="controllers to compare; 'default' = the profile's")
    duration: float = quantity("s", 10.0, minimum=0.0, exclusive_minimum=True, doc="simulated time per trial")
    trials: int = number(10, minimum=1, doc="random draws per grid point and controller")
    max_trials: int = number(100_000, minimum=1, doc="the most trials (draws x grid points x controllers) it may "
                                                     "have; more is refused before any is built")
    max_memory: float | None = quantity("B", None, minimum=0.0, exclusive_minimum=True,
                                        doc="the most memory its estimate may reach, bytes ('2 GiB'); default half "
                                            "of this machine's (see rtctl.campaign.size)")
    seed: int = number(0, minimum=0, doc="seed of the campaign's stream of draws")
    time_limit: float = quantity("s", 300.0, minimum=0.0, exclusive_minimum=True,
                                 doc="wall time after which a trial is stopped and recorded as failed")
    experiment: str | None = option(None, doc="a scenario of the profile's machine (quanser-rip: '1'..'5')")
    initial: dict[str, float] = quantity("any", None, doc="fixed initial states over plant.initial")
    disturbances: tuple[Disturbance, ...] = option((), max_items=MAX_DISTURBANCES,
                                                   doc="disturbances added to the profile's")
    references: dict[str, float] = quantity("any", None, doc="state or input channel -> reference (a setpoint) for "
                                                             "the RMS errors (states default to 0)")
    settle: dict[str, float] = quantity("any", None, doc="not a pendulum: state or input channel -> tolerance about "
                                                         "its reference; a trial settled when each stays within it")
    balance: Balance | None = option(None, doc="a pendulum: what balanced means (default: the defaults below for "
                                                "a profile with a balance: watch; none: not a pendulum)")
    parameters: dict[str, Any] = option(None, doc="target -> Draw")


@dataclass(frozen=True)
class Sweep:
    """One validated ``parameters`` entry: ``target`` is its key, ``scales`` what it sets, target -> exponent."""

    target: str
    draw: Draw
    unit: str
    scales: tuple[tuple[str, float], ...]


@dataclass(frozen=True)
class Campaign:
    """A loaded campaign: the spec, its profile, resolved controllers and sweeps."""

    spec: CampaignSpec
    path: str
    profile: Profile
    profile_text: str
    controllers: tuple[str, ...]
    sweeps: tuple[Sweep, ...]
    #: the balance test (the spec's, else the defaults for a profile with a ``balance:`` watch); None: not a pendulum
    balance: Balance | None = None

    @property
    def machine(self):
        """The profile's :class:`~rtctl.machine.Machine`, or None."""
        return plugins.machine_of(self.profile)

    @property
    def disturbances(self) -> tuple[Disturbance, ...]:
        """The profile's disturbances, then the spec's (the index space of ``disturbances[I]``)."""
        return tuple(self.profile.plant.disturbances) + tuple(self.spec.disturbances)


def load_campaign(path: str, overrides: dict[str, Any] | None = None) -> Campaign:
    """Read, validate and resolve a campaign spec; ``overrides`` replace top-level keys (CLI flags)."""
    data, marks = read_yaml(Path(path))
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: a campaign spec must be a mapping, found {type(data).__name__}")
    data = {**data, **(overrides or {})}
    converter = _Converter(str(path), marks)
    spec = converter.convert(data, CampaignSpec, ())
    profile_name = spec.profile
    beside = Path(path).parent / profile_name
    if ("/" in profile_name or profile_name.endswith((".yaml", ".yml"))) and beside.is_file():
        profile_name = str(beside)
    try:
        profile_path = find_profile(profile_name)
        profile = load_profile(str(profile_path))
    except ConfigError as exc:
        raise converter.error(("profile",), "a profile that loads", f"<{exc}>") from None
    if not spec.controllers:
        raise converter.error(("controllers",), f"at least one controller ({DEFAULT_CONTROLLER}, "
                              f"{', '.join(profile.controllers)})", [])
    controllers = []
    for i, name in enumerate(spec.controllers):
        resolved = profile.controller if name == DEFAULT_CONTROLLER else name
        if resolved not in profile.controllers:
            raise converter.error(("controllers", i), f"one of {DEFAULT_CONTROLLER}, {', '.join(profile.controllers)}",
                                  name)
        if resolved not in controllers:
            controllers.append(resolved)
    model = build(profile)
    balance = spec.balance if spec.balance is not None else (Balance() if profile.balance is not None else None)
    if balance is not None and balance.state not in model.state_names:
        raise converter.error(("balance", "state"), f"a state of {model.model} ({', '.join(model.state_names)})"
                              + ("" if spec.balance else " (the default of a profile with a balance: watch)"),
                              balance.state)
    for state in spec.initial or {}:
        if state not in model.state_names:
            raise converter.error(("initial", state), f"a state of {model.model} ({', '.join(model.state_names)})",
                                  state)
    channels = [c.name for c in profile.io.inputs]
    for key in ("references", "settle"):
        for name in getattr(spec, key) or {}:
            if name not in model.state_names and name not in channels:
                raise converter.error((key, name), f"a state of {model.model} ({', '.join(model.state_names)}) "
                                      f"or an input channel ({', '.join(channels)})", name)
    if spec.settle and balance is not None:
        raise converter.error(("settle",), "no settle: on a pendulum (its goal is balanced)", "<settle with balance>")
    for name, tolerance in (spec.settle or {}).items():
        if not tolerance > 0.0:
            raise converter.error(("settle", name), "a tolerance > 0", tolerance)
    longest, expected = duration_bound(profile)
    if spec.duration > longest:
        raise converter.error(("duration",), expected, f"<{spec.duration:.10g} s>")
    if spec.experiment is not None:
        _check_experiment(profile, spec.experiment, converter)
    campaign = Campaign(spec, str(path), profile, profile_path.read_text(encoding="utf-8"), tuple(controllers), (),
                        balance)
    raw = data.get("parameters") or {}
    sweeps = tuple(_sweep(campaign, target, raw[target], converter) for target in raw)
    return dataclasses.replace(campaign, sweeps=sweeps)


def _check_experiment(profile: Profile, experiment: str, converter: _Converter) -> None:
    machine = plugins.machine_of(profile)
    names = list(machine.experiments) if machine is not None else []
    if experiment in names and machine.scenario(experiment, 1.0) is None:
        names = []
    if not names:
        raise converter.error(("experiment",), f"no experiment: {profile.name}'s machine defines no scenario",
                              experiment)
    if experiment not in names:
        raise converter.error(("experiment",), f"one of {', '.join(names)}", experiment)


def _sweep(campaign: Campaign, target: str, raw: Any, converter: _Converter) -> Sweep:
    keypath = ("parameters", target)
    if not isinstance(target, str):
        raise converter.error(keypath, "a target name", target)
    relative = isinstance(raw, dict) and raw.get("relative") is True
    linked = isinstance(raw, dict) and raw.get("targets") is not None
    if linked and not relative:
        raise converter.error(keypath + ("targets",), "relative: true with targets (one factor scales them)",
                              "<relative: false>")
    if linked and target.startswith(TARGET_PREFIXES):
        raise converter.error(keypath, "a name of its own for a factor with targets (not a target itself)", target)
    scales = tuple((str(k), v) for k, v in raw["targets"].items()) if linked and isinstance(raw["targets"], dict) \
        else ((target, 1.0),)
    infos = [(name, exponent, target_info(campaign, name, converter, keypath + (("targets", name) if linked else ())))
             for name, exponent in scales]
    unit = infos[0][2][0]
    draw = converter.convert_dataclass(raw, Draw, keypath, "1" if relative else unit)
    given = [k for k in DRAW_KINDS if getattr(draw, k) is not None]
    if len(given) != 1:
        raise converter.error(keypath, f"exactly one of {', '.join(DRAW_KINDS)}",
                              f"<{', '.join(given) or 'none'}>")
    if draw.kind == "uniform" and draw.uniform[1] < draw.uniform[0]:
        raise converter.error(keypath + ("uniform",), "[low, high] with low <= high", list(draw.uniform))
    if draw.kind == "normal" and draw.normal[1] < 0.0:
        raise converter.error(keypath + ("normal",), "a std dev >= 0", draw.normal[1])
    if draw.kind == "grid" and not draw.grid:
        raise converter.error(keypath + ("grid",), "at least one value", [])
    ends = {"uniform": draw.uniform, "grid": draw.grid, "value": (draw.value,)}.get(draw.kind, ())
    for name, exponent, (_, nominals, (low, high, above)) in infos:
        if draw.relative and any(n == 0.0 for n in nominals):
            raise converter.error(keypath + ("relative",), f"a target whose nominal value is not 0 (relative draws "
                                  f"are factors on it), found {name} = 0", "<nominal 0>")
        for nominal in nominals:
            for end in ends or ():
                value = end ** exponent * nominal if draw.relative else end
                if (low is not None and (value < low or (above and value == low))) or \
                        (high is not None and value > high):
                    limits = (f"{'(' if above else '['}{'-inf' if low is None else f'{low:g}'}, "
                              f"{'inf' if high is None else f'{high:g}'}]")
                    raise converter.error(keypath + (draw.kind,), f"values within {limits} (SI)"
                                          + (f" for {name}" if linked else ""), value)
    return Sweep(target, draw, unit, scales)


def target_info(campaign: Campaign, target: str, converter: _Converter,
                keypath: tuple | None = None) -> tuple[str, list[float], tuple]:
    """(SI dimension, nominal value per campaign controller, (low, high, low excluded) range) of a sweep target."""
    keypath = keypath or ("parameters", target)
    profile = campaign.profile
    head, _, name = target.partition(".")
    model = build(profile)
    if head == "plant":
        return _params_field(profile.plant.params, name, keypath, converter, "plant model Params")
    if head == "initial":
        if name not in model.state_names:
            raise converter.error(keypath, f"initial.STATE with a state of {model.model} "
                                  f"({', '.join(model.state_names)})", target)
        return "any", [float((profile.plant.initial or {}).get(name, 0.0))], (None, None, False)
    if head == "noise":
        channels = {c.name: c for c in profile.io.inputs}
        if name not in channels:
            raise converter.error(keypath, f"noise.CHANNEL with an input channel ({', '.join(channels)})", target)
        return channels[name].unit, [channels[name].noise], (0.0, None, False)
    if head == "link":
        if name not in LINK_FIELDS:
            raise converter.error(keypath, f"link.{', link.'.join(LINK_FIELDS)}", target)
        unit, nominal, high = LINK_FIELDS[name]
        return unit, [nominal], (0.0, high, False)
    if head == "controller":
        infos = [_params_field(profile.controllers[c].params, name, keypath, converter, f"{c} Params")
                 for c in campaign.controllers]
        return infos[0][0], [n for info in infos for n in info[1]], infos[0][2]
    match = _DISTURBANCE_TARGET.match(target)
    if match:
        index, field = int(match.group(1)), match.group(2)
        disturbances = campaign.disturbances
        if index >= len(disturbances):
            raise converter.error(keypath, f"an index below {len(disturbances)} (the profile's "
                                  "plant.disturbances, then the spec's)", target)
        return _params_field(disturbances[index], field, keypath, converter, "Disturbance")
    raise converter.error(keypath, "a target plant.NAME, initial.STATE, noise.CHANNEL, link.latency|jitter|drop, "
                          "disturbances[I].FIELD or controller.NAME", target)


def _params_field(params: Any, name: str, keypath: tuple, converter: _Converter, what: str):
    fields = {f.name: f for f in dataclasses.fields(params)}
    value = getattr(params, name, None) if name in fields else None
    if name not in fields or isinstance(value, bool) or not isinstance(value, (int, float)):
        numeric = [n for n, f in fields.items()
                   if isinstance(getattr(params, n), (int, float)) and not isinstance(getattr(params, n), bool)]
        raise converter.error(keypath, f"a numeric field of the {what} ({', '.join(numeric)})", name)
    meta = fields[name].metadata
    unit = meta.get("unit") or "1"
    low = meta.get("minimum")
    return ("any" if unit == "@unit" else unit), [float(value)], \
        (low, meta.get("maximum"), low is not None and bool(meta.get("exclusive_minimum")))

