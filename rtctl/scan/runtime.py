"""Build a runnable executor from a profile: transport, program, stages, clock.

This is where load-time and start-up checks live, so that nothing starts when
something is wrong: the transport is chosen by ``io.backend`` (or ``--io URL``),
the program by ``controller`` (or ``--controller``), and the scan period is
checked against the link's exchange time and the program's measured compute
time before the first real cycle.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

from rtctl import plugins
from rtctl.control.program import Program
from rtctl.errors import ConfigError, InfeasibleError
from rtctl.image import ProcessImage
from rtctl.profile.schema import Profile
from rtctl.scaling.linear import InputStage, OutputStage
from rtctl.scan.clock import MonotonicClock, SimulatedClock
from rtctl.scan.executor import Executor
from rtctl.scan.lifecycle import MaxStep
from rtctl.transports.base import Transport

CALIBRATION_SCANS = 200


def transport_scheme(backend: str) -> str:
    """``modbus-tcp://127.0.0.1:5020`` -> ``modbus-tcp``; ``sim`` -> ``sim``."""
    return backend.split("://", 1)[0] if "://" in backend else backend


def build_transport(profile: Profile, url: str | None = None, **sim_options) -> Transport:
    """The transport ``url`` (or ``io.backend``) names; ``sim_options`` go to the sim backend."""
    backend = url or profile.io.backend
    scheme = transport_scheme(backend)
    key = ("io", "backend") if url is None else ()
    if scheme == "sim":
        return plugins.build("transport", scheme, profile.path, backend, profile, key=key, **sim_options)
    return plugins.build("transport", scheme, profile.path, backend, profile, key=key)


def build_program(profile: Profile, controller: str | None = None) -> Program:
    """Design and build the named controller (the profile's default when None)."""
    config = profile.controller_config(controller)
    name = controller or profile.controller
    program = plugins.build("program", config.kind, profile.path, config.params, profile,
                            key=("controllers", name, "kind"))
    check_travel_guarded(profile, name, program)
    return program


def check_travel_guarded(profile: Profile, name: str, program: Program) -> None:
    """ConfigError when a ``travel`` axis of ``profile`` is neither guarded by ``program`` nor listed unguarded.

    A travel axis acts only through a program's TravelGuard
    (:meth:`Program.travel_axes`); controller ``name`` says ``unguarded_travel``
    for an axis it runs without one.
    """
    config = profile.controllers[name]
    guarded = set(program.travel_axes()) | set(config.unguarded_travel)
    for i, axis in enumerate(profile.travel):
        if axis.position not in guarded:
            raise ConfigError(f"{profile.path}: controllers.{name} ({config.kind}) does not guard travel[{i}] "
                              f"({axis.position}): its limit would not act; use a program whose travel_axes() "
                              f"names it, or list it in controllers.{name}.unguarded_travel")


def new_image(profile: Profile) -> ProcessImage:
    return ProcessImage([c.name for c in profile.io.inputs], [c.name for c in profile.io.outputs])


def build_executor(profile: Profile, program: Program, transport: Transport, *, simulated: bool,
                   duration_s: float | None = None, realtime: bool = True,
                   housekeepers: Sequence = (), retained: dict[str, float] | None = None,
                   warn=None, clock=None, input_stage: InputStage | None = None) -> Executor:
    """The executor of ``profile``'s scan around ``program`` and ``transport``.

    ``clock`` and ``input_stage`` replace the default ones (a new
    :class:`SimulatedClock` or :class:`MonotonicClock`; the profile's input
    scaling): :mod:`rtctl.testing` steps the run with its own clock and forces
    inputs in its own stage.
    """
    scan = profile.scan
    if clock is None:
        clock = SimulatedClock() if simulated else MonotonicClock(int(scan.realtime.spin * 1e9))
    executor = Executor(
        period_s=scan.period, clock=clock, transport=transport, program=program,
        image=new_image(profile), input_stage=input_stage or InputStage(profile.io.inputs),
        output_stage=OutputStage(profile.io.outputs), watchdog=scan.watchdog,
        fault_policy=profile.io.fault, realtime=scan.realtime if (realtime and not simulated) else None,
        housekeepers=housekeepers, duration_s=duration_s, freeze_gc=simulated and scan.realtime.gc != "normal",
        retained=retained, warn=warn)
    executor.mailbox.max_steps = max_steps(profile)
    return executor


def max_steps(profile: Profile) -> dict[str, MaxStep]:
    """The ``max_step`` of each ``param:`` target of the HMI map (the smallest, when several registers name one).

    With the register's ``on_large_step: ramp`` a larger write is ramped at max_step per second, not refused.
    """
    steps: dict[str, MaxStep] = {}
    for register in profile.hmi.registers if profile.hmi else ():
        kind, _, name = register.source.partition(":")
        if kind == "param" and register.max_step is not None and (
                name not in steps or register.max_step < steps[name][0]):
            steps[name] = (register.max_step, register.name, register.unit, register.on_large_step == "ramp")
    return steps


def check_feasible(profile: Profile, transport: Transport, controller: str | None) -> dict[str, float]:
    """Refuse a period the link or the program cannot carry; returns the figures behind the verdict.

    The program's cost is measured on a separate instance of it, scanning the
    first inputs the transport delivers, so the real program starts untouched.
    """
    period = profile.scan.period
    exchange = transport.exchange_time()
    if exchange >= period:
        raise InfeasibleError(f"{profile.path}: scan.period {period * 1e3:g} ms cannot carry its I/O: one exchange "
                              f"on {transport.describe()} takes {exchange * 1e3:.3f} ms")
    probe = build_program(profile, controller)
    image = new_image(profile)
    probe.bind(image)
    transport.read(0.0, image.raw_inputs)
    InputStage(profile.io.inputs).apply(image.raw_inputs, image.inputs)
    probe.start(0.0)
    costs = []
    for k in range(CALIBRATION_SCANS):
        t0 = time.perf_counter_ns()
        try:
            fault = probe.scan(k * period, period, image)
        except Exception as exc:  # a program bug shows here first: one line, nothing started
            raise ConfigError(f"{profile.path}: controller {controller or profile.controller} raised in its "
                              f"calibration scans: {type(exc).__name__}: {exc}") from None
        costs.append((time.perf_counter_ns() - t0) * 1e-9)
        if fault is not None:
            break
    import statistics   # its fractions and decimal: not for a --fast run, which skips this check

    compute = statistics.median(costs)
    if compute + exchange >= period:
        raise InfeasibleError(
            f"{profile.path}: scan.period {period * 1e3:g} ms is shorter than one cycle's work: program "
            f"{compute * 1e3:.3f} ms (median of {len(costs)} scans) + I/O {exchange * 1e3:.3f} ms")
    return {"program_s": compute, "exchange_s": exchange, "period_s": period}
