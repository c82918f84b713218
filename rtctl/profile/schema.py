"""The typed, frozen form of a machine profile.

The YAML keys are the field names below.  Plant and controller parameters are
the ``Params`` dataclass of the plugin the profile names (``plant.model``,
``controllers.NAME.kind``); link settings under ``io.links`` are the
``Params`` of the transport module registered under that name.
"""

from __future__ import annotations

from dataclasses import field
from typing import Any, Literal

from rtctl.profile.fields import number, option, quantity
from rtctl.profile.record import record

#: the most channels in each of ``io.inputs`` and ``io.outputs``, and the most disturbances in one list
#: (a profile's ``plant.disturbances``; a campaign spec's own): refused at load, before any is converted
MAX_CHANNELS = 256
MAX_DISTURBANCES = 1000


@record(kw_only=True)
class LinearScaling:
    """Raw range <-> engineering range, as the SCL instruction scales.

    ``to_eng`` maps raw linearly (clamped to the raw range when ``clamp``);
    ``to_raw`` maps back, clamps and rounds to an integer when ``round``.
    ``eng`` is in the channel's ``unit``.
    """

    raw: tuple[float, float] = option(doc="raw range (counts, register words, Hz)")
    eng: tuple[float, float] = quantity("@unit", doc="engineering range, in the channel's unit")
    clamp: bool = option(True, doc="clamp to the ranges")
    round: bool = option(True, doc="round raw values to integers")


@record(kw_only=True)
class OvervoltageAllowance:
    """Seed 001's actuator rule: continuous limit, a timed allowance above it, an absolute cap.

    Implemented by :class:`rtctl.scaling.limits.OvervoltageLimiter`.
    """

    continuous: float = quantity("@unit", doc="magnitude allowed indefinitely, e.g. 12 V")
    peak: float = quantity("@unit", doc="absolute maximum magnitude, e.g. 36 V")
    allowance: float = quantity("s", minimum=0.0, doc="longest time above 'continuous', e.g. 1.5 s")
    recovery: float = quantity("s", 1.5, minimum=0.0, doc="time at or below 'continuous' that re-arms the allowance")


@record(kw_only=True)
class Channel:
    """One process-image slot: a sensor value or an actuator command."""

    name: str = option(doc="name programs use, e.g. 'cart_position'")
    unit: str = option("1", doc="SI dimension of the engineering value, e.g. 'm', 'rad', 'V', 'Hz'")
    signal: str | None = option(None, doc="plant signal or register name; defaults to name")
    scaling: LinearScaling | None = option(None, doc="raw <-> engineering; identity when absent")
    limits: tuple[float, float] | None = quantity("@unit", None, doc="outputs: clamp in SI before scaling")
    safe: float = quantity("@unit", 0.0, doc="outputs: value written in the safe state")
    limiter: OvervoltageAllowance | None = option(None, doc="outputs: time-dependent limit applied after 'limits'")
    noise: float = quantity("@unit", 0.0, minimum=0.0, doc="inputs, sim only: sensor noise std dev")

    @property
    def source(self) -> str:
        return self.signal or self.name


@record(kw_only=True)
class FaultPolicy:
    """What the executor does when a read or write is not OK."""

    hold_cycles: int = number(3, minimum=0, doc="hold the last outputs for at most this many bad cycles, then write safe outputs")
    fault_cycles: int = number(50, minimum=1, doc="consecutive bad cycles before the runtime faults")
    reconnect_min: float = quantity("s", 0.05, minimum=0.0, doc="first reconnect back-off")
    reconnect_max: float = quantity("s", 2.0, minimum=0.0, doc="longest reconnect back-off")


@record(kw_only=True)
class IOConfig:
    backend: str = option("sim", doc="transport name ('sim', 'modbus-tcp', ...) or URL")
    inputs: tuple[Channel, ...] = option(max_items=MAX_CHANNELS, doc="sensor channels, process-image order")
    outputs: tuple[Channel, ...] = option(max_items=MAX_CHANNELS, doc="actuator channels, process-image order")
    fault: FaultPolicy = option(FaultPolicy())
    links: dict[str, Any] = option(None, doc="per-transport settings, keyed by transport name")


@record(kw_only=True)
class Disturbance:
    """A disturbance the simulated plant applies (pulse train, step, sine, parameter change)."""

    kind: Literal["pulse", "step", "sine", "parameter"] = option()
    target: str = option(doc="plant input to add to (pulse/step/sine) or parameter to change")
    start: float = quantity("s", 0.0, minimum=0.0)
    amplitude: float = quantity("any", 0.0, doc="added value (unit of the input) or parameter increment")
    width: float = quantity("s", 0.1, minimum=0.0, doc="pulse: duration of one pulse")
    interval: float = quantity("s", 0.0, minimum=0.0, doc="pulse: repetition interval, 0 = once")
    frequency: float = quantity("Hz", 0.0, minimum=0.0, doc="sine frequency")
    end: float | None = quantity("s", None, doc="time it stops (none = never)")


@record(kw_only=True)
class PlantConfig:
    model: str = option(doc="plant model: an rtctl.plants entry point, module:attribute or ./file.py:attribute")
    params: Any = option(doc="the model's Params")
    initial: dict[str, float] = quantity("any", None, doc="initial state by state name (others 0)")
    max_step: float = quantity("s", 1e-3, minimum=1e-6, maximum=0.1, doc="longest RK4 sub-step")
    disturbances: tuple[Disturbance, ...] = option((), max_items=MAX_DISTURBANCES)
    seed: int = number(0, minimum=0, doc="seed of the sensor-noise generator")


@record(kw_only=True)
class Watchdog:
    """CODESYS-style watchdog: time x sensitivity."""

    sensitivity: int = number(3, minimum=1, maximum=1000, doc="fault on this many consecutive overruns")
    hard_limit: float = quantity("s", 0.5, minimum=1e-4, maximum=60.0, doc="fault on one cycle longer than this")


@record(kw_only=True)
class Realtime:
    """Real-time set-up; each item is tried, and a refusal warns once and goes on."""

    priority: int | None = number(80, minimum=1, maximum=99, doc="SCHED_FIFO priority; none = leave the scheduler alone")
    lock_memory: bool = option(True, doc="mlockall(MCL_CURRENT | MCL_FUTURE)")
    cpu: int | None = number(None, minimum=0, doc="pin the scan thread to this CPU")
    gc: Literal["freeze", "disable", "normal"] = option("freeze", doc="freeze: gc.freeze() after start-up; disable: also no automatic GC")
    spin: float = quantity("s", 2e-4, minimum=0.0, maximum=0.01, doc="busy-wait this long before each deadline")


@record(kw_only=True)
class ScanConfig:
    period: float = quantity("s", minimum=1e-4, maximum=1.0, doc="scan period")
    watchdog: Watchdog = option(Watchdog())
    realtime: Realtime = option(Realtime())
    housekeeping_lost: Literal["continue", "safe-stop"] = option(
        "safe-stop", doc="when the housekeeping process (log, status line, HMI, dashboard) is lost during a run: "
                         "safe-stop ends the run with the safe outputs; continue keeps controlling to the end")


@record(kw_only=True)
class ControllerConfig:
    kind: str = option(doc="program: an rtctl.programs entry point, module:attribute or ./file.py:attribute")
    params: Any = option(doc="the kind's Params")
    summary: str = option("", doc="one line for listings")
    unguarded_travel: tuple[str, ...] = option((), doc="position channels of the profile's travel axes this program "
                                                   "runs without guarding (stated, never silent: building a program "
                                                   "that leaves an axis unguarded is refused unless it is listed here)")


@record(kw_only=True)
class HmiRegister:
    """One entry of the runtime's Modbus map (see :mod:`rtctl.hmi.register_map`).

    ``source`` says where the value comes from: ``input:NAME`` / ``output:NAME``
    (process-image channel, SI), ``trace:NAME`` (a program trace signal),
    ``stats:FIELD`` (a scan statistic), ``status:state`` / ``status:fault`` /
    ``status:cycle`` (runtime status words) -- all input registers -- or
    ``param:NAME`` (a program parameter, a holding register).  The engineering
    value is ``raw * scale + offset`` in SI ``unit``.
    """

    address: int = number(minimum=0, maximum=65535, doc="first register address (0-based, as on the wire)")
    name: str = option(doc="name shown by 'rtctl hmi map'")
    source: str = option(doc="input:, output:, trace:, stats:, status: or param: followed by a name")
    type: Literal["int16", "uint16", "int32", "uint32", "float32"] = option("int16", doc="word format; 32-bit values high word first")
    unit: str = option("1", doc="SI dimension of the engineering value")
    scale: float = quantity("@unit", 1.0, doc="engineering value of one raw count (ignored for float32: raw = SI / scale)")
    offset: float = quantity("@unit", 0.0, doc="engineering value at raw 0")
    writable: bool = option(False, doc="holding registers only: operators may write it")
    minimum: float | None = quantity("@unit", None, doc="writes below are refused (engineering units)")
    maximum: float | None = quantity("@unit", None, doc="writes above are refused (engineering units)")
    check: Literal["none", "pid190-p", "pid190-ti", "pid190-td"] = option("none", doc="PID(190) word check on the raw value")
    group: str | None = option(None, doc="registers of one group must be written in one request and apply together")
    controllers: tuple[str, ...] = option((), doc="served only while one of these controllers runs; empty = always")
    max_step: float | None = quantity("@unit", None, minimum=0.0, exclusive_minimum=True,
                                      doc="writes changing the present value by more than this are refused "
                                          "(or ramped: on_large_step)")
    on_large_step: Literal["refuse", "ramp"] = option("refuse", doc="a write further than max_step from the present "
                                                      "value: refuse it, or ramp the value to it at max_step per second")
    within: str | None = option(None, doc="the machine limit a set point's minimum..maximum must lie inside: "
                                          "travel:CHANNEL (a travel axis's limit) or balance (upright ± region)")


@record(kw_only=True)
class HmiConfig:
    """The runtime's own Modbus TCP server for HMI/SCADA access (secure defaults)."""

    bind: str = option("127.0.0.1", doc="listen address; loopback unless the profile says otherwise")
    port: int = number(5020, minimum=0, maximum=65535, doc="TCP port; 0 = any free port (tests)")
    read_only: bool = option(False, doc="refuse every write")
    allow: tuple[str, ...] = option((), doc="client addresses or networks allowed to connect; empty = any")
    max_connections: int = number(4, minimum=1, maximum=64, doc="connections beyond this are closed at once")
    max_outstanding: int = number(16, minimum=1, maximum=256, doc="requests one connection may have sent and not had "
                                  "answered (pipelined); past this the connection is closed and counted")
    idle_timeout: float = quantity("s", 10.0, minimum=0.1, maximum=3600.0, doc="close a connection silent this long (frees its slot)")
    refresh: float = quantity("s", 0.05, minimum=0.005, maximum=5.0, doc="how often register values are refreshed from the scan")
    write_timeout: float = quantity("s", 1.0, minimum=0.01, maximum=30.0, doc="longest wait for the scan to apply a write")
    registers: tuple[HmiRegister, ...] = option((), doc="the register map")


@record(kw_only=True)
class WebConfig:
    """The web dashboard of ``rtctl run`` (see :mod:`rtctl.web`; secure defaults).

    Online parameters are the ``param:`` entries of the ``hmi`` section, with its checks.
    """

    bind: str = option("127.0.0.1", doc="listen address; off loopback the page is read-only unless a token is set")
    port: int = number(8080, minimum=0, maximum=65535, doc="TCP port; 0 = any free port")
    token: str | None = option(None, doc="every write must carry it (Authorization: Bearer TOKEN)")
    token_env: str | None = option(None, doc="name of an environment variable that holds the token")
    read_only: bool = option(False, doc="refuse every write (parameters and stop)")
    hosts: tuple[str, ...] = option((), doc="host names the page is reached by, beside the bind address and loopback")
    signals: tuple[str, ...] = option((), doc="trend signals: input:NAME, output:NAME (as written), trace:NAME; empty = all")
    refresh: float = quantity("s", 0.04, minimum=0.01, maximum=1.0, doc="how often the page is updated")
    history: float = quantity("s", 120.0, minimum=1.0, maximum=3600.0, doc="trend history kept for pages opened later")
    plot_rate: float = quantity("Hz", 250.0, minimum=1.0, maximum=10000.0, doc="trend points per second (every n-th cycle)")
    max_clients: int = number(8, minimum=1, maximum=64, doc="live pages served at once")
    max_clients_per_address: int = number(4, minimum=1, maximum=64, doc="live pages served at once to one client address")
    linger: float = quantity("s", 5.0, minimum=0.0, maximum=3600.0, doc="after the run ends, how long the page keeps serving its final state and history (read-only)")
    write_timeout: float = quantity("s", 1.0, minimum=0.01, maximum=30.0, doc="longest wait for the scan to apply a change")


@record(kw_only=True)
class LogConfig:
    """``--log FILE``: what the recorder records and how often it flushes."""

    signals: tuple[str, ...] = option((), doc="columns to record (channel, trace or stats names); empty = all")
    flush: float = quantity("s", 0.5, minimum=0.01, maximum=60.0, doc="flush interval; after SIGKILL the log is valid up to the last flush")
    buffer: float = quantity("s", 5.0, minimum=0.1, maximum=600.0, doc="ring-buffer length in scan time")


@record(kw_only=True)
class StatusField:
    """One figure of ``rtctl run``'s live status line (formatted by :mod:`rtctl.log.status`).

    Shown value = ``(value - reference)`` (wrapped into ±180° when ``wrap``), in
    ``display_unit``, negated while ``negative_when`` reads >= 0.5, or ``names[value]``
    when ``names`` is given.
    """

    source: str = option(doc="input:NAME or output:NAME (a channel, SI) or trace:NAME (a program trace signal)")
    label: str | None = option(None, doc="shown before the value; default: the name after the colon")
    display_unit: str = option("", doc="unit shown, of the source's dimension, e.g. deg, mm, Hz; default: SI")
    format: str = option(".4g", doc="format spec of the number, e.g. '+.1f'")
    reference: float = quantity("any", 0.0, doc="subtracted before display (SI), e.g. 180 deg for 'from upright'")
    wrap: bool = option(False, doc="angles: wrap into (-180°, 180°] after subtracting the reference")
    negative_when: str | None = option(None, doc="a source (e.g. output:direction) that, >= 0.5, negates the value")
    names: tuple[str, ...] = option((), doc="words for the values 0, 1, 2 ... (a region or mode code)")


@record(kw_only=True)
class BalanceWatch:
    """What the end-of-run verdict of a pendulum profile watches (see :mod:`rtctl.log.verdict`)."""

    angle: str = option(doc="input channel of the pendulum angle (rad)")
    upright: float = quantity("rad", 0.0, doc="the angle's reading when upright")
    region: float = quantity("rad", 0.5235987755982988, minimum=0.0, exclusive_minimum=True,
                             doc="balanced while |angle - upright| (wrapped) stays below this; default 30 deg")
    position: str | None = option(None, doc="input channel of the cart position (m) or arm angle (rad)")


@record(kw_only=True)
class TravelAxis:
    """A linear axis's braking-distance guard (:class:`rtctl.blocks.travel_guard.TravelGuard`)."""

    position: str = option(doc="input channel of the axis position (m)")
    limit: float = quantity("m", minimum=0.0, exclusive_minimum=True, doc="|position| the axis must stop inside")
    deceleration: float = quantity("m/s^2", minimum=0.0, exclusive_minimum=True,
                                   doc="a_brake: the braking deceleration the drive can do, commanded at a trip")
    reaction_time: float = quantity("s", 0.0, minimum=0.0, doc="position sample to the drive braking: scan + drive response")
    speed_filter: float = quantity("s", 0.0, minimum=0.0, doc="first-order lag on the speed estimate; 0 = none")


@record(kw_only=True)
class SettleWatch:
    """What the end-of-run verdict of a set-point loop judges (see :mod:`rtctl.log.settle`).

    ``setpoint`` is a value in the signal's unit (``0.5 m``) or a signal
    (``trace:NAME``, ``input:NAME``); ``band`` a percentage of the step
    (``2 %``) or an absolute value in the signal's unit (``5 mm``).
    """

    signal: str = option(doc="the controlled signal: input:NAME (a channel) or trace:NAME (a program signal)")
    setpoint: Any = option(doc="its set-point: a value in the signal's unit, or input:NAME / trace:NAME")
    band: Any = option("2 %", doc="settled within this of the set-point: a percentage of the step, or a value")
    start: float = quantity("s", 0.0, minimum=0.0, doc="the step's time: judged from here on")
    window: float = quantity("s", 1.0, minimum=0.0, exclusive_minimum=True,
                             doc="the steady-state error is the mean error over the run's last window")
    settling_time: float | None = quantity("s", None, minimum=0.0, doc="limit: settled within this long")
    overshoot: float | None = quantity("1", None, minimum=0.0, doc="limit: overshoot, a fraction of the step (10 %)")
    steady_state_error: float | None = quantity("any", None, minimum=0.0, doc="limit: |steady-state error|")
    #: set from ``band`` at load: True when it is a percentage of the step
    relative: bool = field(default=True, init=False)

    def __post_init__(self) -> None:
        from rtctl.errors import FieldError
        from rtctl.units import parse_quantity

        for key in ("signal",) + (("setpoint",) if isinstance(self.setpoint, str) and ":" in self.setpoint else ()):
            value = getattr(self, key)
            if value.partition(":")[0] not in ("input", "output", "trace") or not value.partition(":")[2]:
                raise FieldError((key,), "input:NAME, output:NAME or trace:NAME", value)
        if not (isinstance(self.setpoint, str) and ":" in self.setpoint):
            try:
                object.__setattr__(self, "setpoint", parse_quantity(self.setpoint, "any"))
            except ValueError as exc:
                raise FieldError(("setpoint",), "a value (0.5 m) or input:NAME / trace:NAME",
                                 self.setpoint) from exc
        band = self.band
        relative = isinstance(band, str) and band.strip().endswith("%")
        try:
            value = parse_quantity(band, "any")
        except ValueError:
            raise FieldError(("band",), "a percentage of the step (2 %) or a value (5 mm)", band) from None
        if not value > 0.0:
            raise FieldError(("band",), "a band > 0", band)
        object.__setattr__(self, "band", value)
        object.__setattr__(self, "relative", relative)


@record(kw_only=True)
class RetainConfig:
    """Retained values: online parameters and block states that survive a restart (:mod:`rtctl.retain`).

    Written at every applied online change and at the stop, read back at the
    start of ``rtctl run`` (``--no-retain``: neither).  The default file is
    ``STATE/PROFILE.CONTROLLER.retain.json``, STATE being ``$RTCTL_STATE_DIR``,
    systemd's ``$STATE_DIRECTORY``, ``$XDG_STATE_HOME/rtctl`` or
    ``~/.local/state/rtctl``, the first that is set.
    """

    names: tuple[str, ...] = option(doc="names of the program's parameters() and retained_state() that are kept")
    file: str | None = option(None, doc="the retain file; a relative path is under the state directory; "
                                        "none = PROFILE.CONTROLLER.retain.json there")
    controllers: tuple[str, ...] = option((), doc="retained while one of these controllers runs; empty = always")


@record(kw_only=True)
class Profile:
    name: str = option()
    description: str = option(doc="one line for 'rtctl profiles'")
    source: str = option("", doc="where the figures come from (seed, table)")
    scan: ScanConfig = option()
    plant: PlantConfig | None = option(None, doc="the simulated plant; none = field I/O only (rtctl run --io URL)")
    io: IOConfig = option()
    controller: str = option(doc="default controller, a key of controllers")
    controllers: dict[str, ControllerConfig] = option()
    machine: str | None = option(None, doc="the machine: an rtctl.machines entry point or a module:attribute / "
                                          "./file.py:attribute reference (its experiments, design report, "
                                          "campaign metrics; rtctl.machine)")
    hmi: HmiConfig | None = option(None, doc="the runtime's Modbus TCP server; none = no server")
    log: LogConfig = option(LogConfig(), doc="data logging with --log FILE")
    status: tuple[StatusField, ...] = option((), doc="the live status line's figures; empty = the program's status()")
    balance: BalanceWatch | None = option(None, doc="pendulum profiles: what the end-of-run verdict watches")
    settle: SettleWatch | None = option(None, doc="set-point loops: what the end-of-run settling verdict judges")
    travel: tuple[TravelAxis, ...] = option((), doc="linear axes: the braking-distance travel guard of each")
    web: WebConfig | None = option(None, doc="the web dashboard of rtctl run; none = only with --web")
    retain: RetainConfig | None = option(None, doc="values kept across restarts of rtctl run; none = nothing kept")
    path: str = option("", doc="file it was loaded from (set by the loader)")

    def controller_config(self, name: str | None = None) -> ControllerConfig:
        from rtctl.errors import ConfigError

        key = name or self.controller
        if key not in self.controllers:
            raise ConfigError(f"{self.path}: profile {self.name!r} has no controller {key!r}; "
                              f"it has {', '.join(self.controllers)}")
        return self.controllers[key]
