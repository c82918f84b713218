"""Kind ``plc-flow-fig5``: seed 000's CP1H program (Fig. 5) as an rtctl program.

One scan, step by step as the ladder program does it:

1. **Angle word.**  The angle sensor's raw word as the PLC reads it
   (``image.raw_inputs``), read as a signed 16-bit word (F448 hex = -3000),
   checked against the sensor's valid range, and scaled to an angle by an
   SCL-style block (:class:`~rtctl.blocks.scl.LinearScale`; by default the
   channel's own raw <-> engineering points).
2. **Zoning** (:class:`~rtctl.blocks.zoning.Zoning`): inverted region
   |θ| < 45°, pendulum region otherwise, with optional hysteresis.
3. **PV scaling** ("Full Scaling 000-FFF to 0-4095"): the angle onto the
   PID's unsigned range, -180°..180° -> 0..4095 by default, rounded and
   clamped (binary; the BCD SCL(194) variant is refused for the PID).  0° is
   mid-scale, so one PID works on both sides of upright.
4. **PID(190)**, one instance per region, the region being its execution
   condition: entering a region is the OFF->ON edge that loads its parameter
   block.  Both run with "MV 50 % at zero deviation", so the MV's side of
   mid-scale is the direction.
5. **Pulse output**: MV -> pulse frequency and direction bit with the
   region's range (inverted 0-7,500 Hz, pendulum 4,000-9,500 Hz), clamped to
   the CP1H output's limit; written to ``pulse_frequency`` (Hz) and
   ``direction`` (0/1).

Faults (values, latched; pulses stopped at once): the checks of rung 1,
:class:`~rtctl.machines.cp1h_cart.plc_inputs.InputRung` (angle word out of the sensor's
range or frozen while pulses move, cart at the travel limit).  Rung 1b, not
in the seed, as the ``plc-flow``'s: when the profile has a ``travel`` axis on
the cart position, its :class:`~rtctl.blocks.travel_guard.TravelGuard`
(:func:`~rtctl.machines.cp1h_cart.travel_rung.travel_guard`): once the
stopping point at the present speed reaches the limit, the pulses brake the
cart to 0 at the axis's deceleration (frequency = speed / the drive's travel
per pulse, from the plant), then the flow faults.  A PID(190)
word out of range is refused when the program is built or changed online
(ConfigError naming the field).

Online parameters: the PID words of each region (``inverted.proportional_band``
...), taken by the block as the instruction would (SV at the next execution;
P, Tik, Tdk on the next region entry unless ``constant_change_enable``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Literal

from rtctl.blocks.pid190 import Pid190
from rtctl.blocks.pid190_words import Pid190Words, words_from_gains
from rtctl.blocks.program import BlockSet
from rtctl.machines.cp1h_cart.plc_inputs import InputRung
from rtctl.control.program import Program
from rtctl.blocks.zoning import INVERTED, PENDULUM, REGION_NAMES, Zoning, region_summary
from rtctl.errors import ConfigError
from rtctl.image import ProcessImage
from rtctl.profile.fields import number, option, quantity
from rtctl.profile.schema import Profile
from rtctl.blocks.pulse import CP1H_OUTPUT_LIMIT, PulseScaling
from rtctl.blocks.travel_guard import TRAVEL_GUARD, TravelGuard
from rtctl.machines.cp1h_cart.travel_rung import travel_guard
from rtctl.blocks.scl import LinearScale, require_binary



@dataclass(frozen=True)
class RegionPid:
    """One region's PID(190) settings in the PLC's terms, and its pulse range."""

    proportional_gain: float = number(minimum=0.0, exclusive_minimum=True,
                                      doc="Kp, MV counts per PV count (P = 1000/Kp in 0.1 %)")
    frequency: tuple[float, float] = quantity("Hz", doc="pulse frequency at zero and at full deviation")
    integral_time: float | None = quantity("s", None, minimum=0.0, exclusive_minimum=True,
                                           doc="Ti; none = no integral action (Tik = 9999)")
    derivative_time: float = quantity("s", 0.0, minimum=0.0, doc="Td; 0 = none")
    set_value: float = quantity("rad", 0.0, minimum=-math.pi, maximum=math.pi, doc="SV as an angle, 0 upright")
    operation: Literal["reverse", "forward"] = option("forward", doc="forward: MV rises with PV (cart follows +θ)")
    alpha: float = number(0.65, minimum=0.0, maximum=0.99, doc="2-PID α")
    time_unit: Literal["sampling-period", "100ms"] = option("sampling-period", doc="unit of Tik/Tdk")
    constant_change_enable: bool = option(False, doc="take P, Tik, Tdk while the region stays active")
    mv_limits: tuple[int, int] | None = option(None, doc="MV lower/upper limit words (limit control on)")


@dataclass(frozen=True)
class Params:
    angle_input: str = option("pendulum_angle", doc="input channel of the angle sensor (raw word used)")
    position_input: str = option("cart_position", doc="input channel of the cart encoder, m")
    end_stop_input: str | None = option("end_stop", doc="end-stop input (used when the profile has it)")
    frequency_output: str = option("pulse_frequency", doc="output channel, Hz")
    direction_output: str = option("direction", doc="output channel, 0/1")
    angle_word_bits: int = number(16, minimum=8, maximum=32, doc="width of the signed angle word")
    angle_points: tuple[tuple[float, float], tuple[float, float]] | None = option(
        None, doc="SCL points ((word_a, rad_a), (word_b, rad_b)); none = the channel's scaling")
    angle_valid: tuple[float, float] | None = option(None, doc="valid angle words; none = the channel's raw range")
    bits: int = number(12, minimum=8, maximum=16, doc="PID(190) input/output range, bits")
    pv_range: tuple[float, float] = quantity("rad", (-math.pi, math.pi), doc="angles mapped onto PV 0..full scale")
    sampling_period: float = quantity("s", 0.01, minimum=0.01, maximum=99.99, doc="PID(190) sampling period")
    boundary: float = quantity("rad", math.pi / 4, minimum=0.0, exclusive_minimum=True, doc="inverted region |θ| below this")
    hysteresis: float = quantity("rad", 0.0, minimum=0.0, doc="width of the zoning hysteresis band")
    pendulum: RegionPid = option(RegionPid(proportional_gain=10.0, integral_time=0.1, derivative_time=20.0,
                                           set_value=math.radians(46.0), frequency=(4000.0, 9500.0)))
    inverted: RegionPid = option(RegionPid(proportional_gain=3.0, integral_time=1.0, derivative_time=2.0,
                                           set_value=0.0, frequency=(0.0, 7500.0)))
    bumpless: bool = option(False, doc="bumpless region switching (same pulse frequency at the switch)")
    derivative_filter: float = number(0.0, minimum=0.0, doc="PID(190) derivative filter, fraction of Td")
    positive_direction_bit: int = number(0, minimum=0, maximum=1, doc="direction bit that drives toward +x")
    pulse_output: int = number(0, minimum=0, maximum=3, doc="CP1H pulse output number (0/1: 100 kHz, 2/3: 30 kHz)")
    travel_limit: float | None = quantity("m", 0.24, minimum=0.0, doc="fault when |cart position| reaches this")
    frozen_scans: int = number(50, minimum=2, doc="scans without an angle change that mean a frozen sensor ...")
    frozen_frequency: float = quantity("Hz", 2000.0, minimum=0.0,
                                       doc="... while the signed pulse frequency changed by at least this")
    angle_scaling_bcd: bool = option(False, doc="use the SCL(194) BCD variant for the PV (refused: PID takes binary)")


@dataclass(frozen=True)
class LoopScaling:
    """The PLC's unit chain, for converting gains between SI and PID(190) counts."""

    pv_counts_per_rad: float
    hz_per_mv_count: tuple[float, float]  #: (pendulum, inverted), Hz per MV count off mid-scale
    metres_per_pulse: float | None  #: from the plant's drive, when it has one

    def speed_per_mv_count(self, region: int) -> float | None:
        """m/s per MV count for ``region`` (None without a drive model)."""
        if self.metres_per_pulse is None:
            return None
        return self.hz_per_mv_count[region] * self.metres_per_pulse


def region_words(settings: RegionPid, params: Params, name: str) -> Pid190Words:
    """The PID(190) block for one region's settings (ConfigError naming the field when out of range)."""
    full = (1 << params.bits) - 1
    pv = _pv_scale(params)
    limits = settings.mv_limits
    alpha_code = 0x000 if abs(settings.alpha - 0.65) < 1e-9 else 0x100 + int(round(settings.alpha * 100))
    return words_from_gains(
        settings.proportional_gain, settings.integral_time, settings.derivative_time,
        sampling_period=params.sampling_period, time_unit=settings.time_unit, name=name,
        set_value=int(pv(settings.set_value)), operation=settings.operation,
        constant_change_enable=settings.constant_change_enable, zero_deviation_mv="50%",
        alpha=alpha_code, bits=params.bits, mv_limit_control=limits is not None,
        mv_lower_limit=limits[0] if limits else 0, mv_upper_limit=limits[1] if limits else full)


def _pv_scale(params: Params) -> LinearScale:
    full = (1 << params.bits) - 1
    low, high = params.pv_range
    if not low < high:
        raise ConfigError(f"plc-flow: pv_range must be increasing, got {params.pv_range}")
    return LinearScale(low, 0.0, high, float(full), result_range=(0.0, float(full)), rounding=True,
                       bcd=params.angle_scaling_bcd, name="plc-flow PV scaling (angle -> PID(190) PV)")


def loop_scaling(params: Params, profile: Profile | None = None) -> LoopScaling:
    """SI <-> counts factors of the program's chain (and the plant's drive when it has one)."""
    full = (1 << params.bits) - 1
    span = params.pv_range[1] - params.pv_range[0]
    half = full / 2.0
    per_count = tuple((r.frequency[1] - r.frequency[0]) / half for r in (params.pendulum, params.inverted))
    metres = None
    if profile is not None:
        plant = profile.plant.params
        if hasattr(plant, "travel_per_rev") and hasattr(plant, "pulses_per_rev"):
            metres = plant.travel_per_rev / plant.pulses_per_rev
    return LoopScaling(pv_counts_per_rad=full / span, hz_per_mv_count=per_count, metres_per_pulse=metres)


class PlcFlow(BlockSet, Program):
    """Seed 000's zoning + PID(190) + pulse-output program."""

    kind = "plc-flow-fig5"
    summary = "seed 000 CP1H flow: zoning, PID(190) per region, pulse + direction"
    trace_names = ("region", "pv", "mv", "pulse_frequency", "direction", "mv_above", "mv_below",
                   "sampling_error", "transitions")

    def __init__(self, params: Params, angle_scale: LinearScale, angle_valid: tuple[float, float],
                 guard: TravelGuard | None = None, metres_per_pulse: float | None = None) -> None:
        super().__init__()
        self.params = params
        #: the braking-distance travel guard of the cart axis (the profile's ``travel``), or None;
        #: its braking speed goes out at ``metres_per_pulse`` (m per pulse, the drive's gear)
        self.guard = guard
        if guard is not None and metres_per_pulse is None:
            raise ConfigError(f"plc-flow-fig5: the travel guard on {params.position_input} needs the drive's "
                              "travel per pulse (the plant's travel_per_rev / pulses_per_rev)")
        self.metres_per_pulse = metres_per_pulse
        self.angle_scale = angle_scale
        self.input_rung = InputRung(params.angle_word_bits, angle_valid,
                                    math.inf if params.travel_limit is None else params.travel_limit,
                                    params.frozen_scans, params.frozen_frequency)
        self.pv_scale = _pv_scale(params)
        require_binary(self.pv_scale)
        self.zoning = Zoning(params.boundary, params.hysteresis)
        reverse = params.positive_direction_bit == 0  # PulseScaling sets bit 1 for MV above mid-scale
        full = float((1 << params.bits) - 1)
        self.pids = (
            Pid190(region_words(params.pendulum, params, "plc-flow pendulum region PID(190)"),
                   bumpless=params.bumpless, derivative_filter=params.derivative_filter,
                   name="plc-flow pendulum region PID(190)"),
            Pid190(region_words(params.inverted, params, "plc-flow inverted region PID(190)"),
                   bumpless=params.bumpless, derivative_filter=params.derivative_filter,
                   name="plc-flow inverted region PID(190)"),
        )
        #: online parameters: each region's PID(190) words (``inverted.proportional_band`` ...)
        self.named_blocks = dict(zip(REGION_NAMES, self.pids))
        self.pulses = tuple(
            PulseScaling(full, r.frequency[0], r.frequency[1], output=params.pulse_output, reverse=reverse,
                         name=f"plc-flow {name} region pulse output")
            for name, r in (("pendulum", params.pendulum), ("inverted", params.inverted)))
        self.positive_bit = float(params.positive_direction_bit)
        self._reset_state()

    def _reset_state(self) -> None:
        self.fault: str | None = None
        self.region = -1
        self.pv = 0.0
        self.mv = 0.0
        self.frequency = 0.0
        self.direction = 0.0
        self.angle = 0.0
        self.input_rung.reset()
        #: scan time spent in each region, s (PENDULUM, INVERTED)
        self.region_time = [0.0, 0.0]
        self.zoning.reset()
        if self.guard is not None:
            self.guard.reset()

    def travel_axes(self) -> tuple[str, ...]:
        return () if self.guard is None else (self.params.position_input,)

    def bind(self, image: ProcessImage) -> None:
        (self.angle_index, self.position_index, self.end_stop_index, self.frequency_index,
         self.direction_index) = bind_channels(image, self.params)
        self.input_rung.bind(self.angle_index, self.position_index, self.end_stop_index)

    def start(self, t: float) -> None:
        self._reset_state()
        for pid, pulse in zip(self.pids, self.pulses):
            pid.execute(False, 0.0, 0.0)
            pid.track(pulse.centre)  # zero deviation: the slowest pulse rate, for a bumpless first entry

    def scan(self, t: float, dt: float, image: ProcessImage) -> str | None:
        if self.fault is not None:
            return self._stop(image, self.fault)
        rung = self.input_rung
        fault = rung.check(image, self.frequency if self.direction == self.positive_bit else -self.frequency)
        if fault is not None:
            return self._stop(image, fault)
        guard = self.guard
        if guard is not None and guard.update(image.inputs[self.position_index], dt):
            # rung 1b: the stopping point reached the travel limit: brake at the guard's deceleration, then stop
            if guard.stopped:
                return self._stop(image, TRAVEL_GUARD)
            self._braking_output(image, guard.command)
            return None
        angle = self.angle_scale.update(rung.word)
        region = self.zoning.update(angle, t)
        self.region_time[region] += dt
        pv = self.pv_scale.update(angle)
        pids = self.pids
        if region != self.region and self.region >= 0 and self.params.bumpless:
            pids[region].track(self.pulses[region].mv_for(self.frequency, self.direction))
        pids[PENDULUM].execute(region == PENDULUM, pv, dt)
        pids[INVERTED].execute(region == INVERTED, pv, dt)
        active = pids[region]
        mv = active.mv
        pulse = self.pulses[region]
        frequency = pulse.update(mv)
        self.region = region
        self.angle = angle
        self.pv = pv
        self.mv = mv
        self.frequency = frequency
        self.direction = pulse.direction
        outputs = image.outputs
        outputs[self.frequency_index] = frequency
        outputs[self.direction_index] = pulse.direction
        trace = self.trace
        trace[0] = region
        trace[1] = pv
        trace[2] = mv
        trace[3] = frequency
        trace[4] = pulse.direction
        trace[5] = 1.0 if active.mv_above else 0.0
        trace[6] = 1.0 if active.mv_below else 0.0
        trace[7] = 1.0 if active.sampling_error else 0.0
        trace[8] = self.zoning.transitions
        return None

    def _braking_output(self, image: ProcessImage, speed: float) -> None:
        """Rung 1b's pulses: the guard's braking speed (m/s, + toward +x) as frequency and direction."""
        frequency = min(math.floor(abs(speed) / self.metres_per_pulse + 0.5),
                        CP1H_OUTPUT_LIMIT[self.params.pulse_output])
        direction = self.positive_bit if speed >= 0.0 else 1.0 - self.positive_bit
        self.frequency = frequency
        self.direction = direction
        outputs = image.outputs
        outputs[self.frequency_index] = frequency
        outputs[self.direction_index] = direction
        self.trace[3] = frequency
        self.trace[4] = direction

    def _stop(self, image: ProcessImage, reason: str) -> str:
        self.fault = reason
        self.frequency = 0.0
        image.outputs[self.frequency_index] = 0.0
        self.trace[3] = 0.0
        return reason

    # -- operator access (parameters, set_parameter: BlockSet) ----------------------------
    def status(self) -> dict[str, float | str]:
        pid = self.pids[self.region] if self.region >= 0 else self.pids[PENDULUM]
        return {
            "region": REGION_NAMES[self.region] if self.region >= 0 else "-",
            "transitions": self.zoning.transitions,
            "entries": self.zoning.entries,
            "angle_deg": math.degrees(self.angle),
            "pv": self.pv, "mv": self.mv, "pulse_frequency": self.frequency, "direction": self.direction,
            "mv_above": float(pid.mv_above), "mv_below": float(pid.mv_below),
            "sampling_error": float(pid.sampling_error),
            "fault": self.fault or "",
        }

    def run_summary(self) -> dict[str, float | str]:
        return region_summary(self.zoning, self.region_time)


def bind_channels(image: ProcessImage, p) -> tuple[int, int, int, int, int]:
    """Indices of a pulse-cart program's channels: angle, position, end stop (-1 if absent), frequency, direction.

    ``p`` has ``angle_input``, ``position_input``, ``end_stop_input``, ``frequency_output``,
    ``direction_output`` (both PLC flows' Params).
    """
    end_stop = image.input_names.index(p.end_stop_input) if p.end_stop_input in image.input_names else -1
    return (image.input_index(p.angle_input), image.input_index(p.position_input), end_stop,
            image.output_index(p.frequency_output), image.output_index(p.direction_output))


def angle_block(angle_input: str, points, valid_words, profile: Profile,
                kind: str = "plc-flow-fig5") -> tuple[LinearScale, tuple[float, float]]:
    """The SCL block word -> rad for the angle channel, and the valid word range.

    ``points`` ((word_a, rad_a), (word_b, rad_b)) and ``valid_words`` default
    (None) to the channel's own scaling and raw range.
    """
    channel = next((c for c in profile.io.inputs if c.name == angle_input), None)
    if channel is None:
        raise ConfigError(f"{kind}: angle_input {angle_input!r} is not an input channel of "
                          f"profile {profile.name!r} ({', '.join(c.name for c in profile.io.inputs)})")
    if points is not None:
        (wa, ra), (wb, rb) = points
    elif channel.scaling is not None:
        (wa, wb), (ra, rb) = channel.scaling.raw, channel.scaling.eng
    else:
        wa, ra, wb, rb = 0.0, 0.0, 1.0, 1.0
    scale = LinearScale(wa, ra, wb, rb, rounding=False, name=f"{kind} angle scaling (word -> rad)")
    if valid_words is not None:
        valid = valid_words
    elif channel.scaling is not None:
        valid = (min(channel.scaling.raw), max(channel.scaling.raw))
    else:
        valid = (-math.inf, math.inf)
    return scale, valid


def make(params: Params, profile: Profile) -> PlcFlow:
    """Build the program: scaling blocks, both PID(190) blocks (words checked), pulse maps, the travel guard."""
    angle_scale, valid = angle_block(params.angle_input, params.angle_points, params.angle_valid, profile)
    guard = travel_guard(params.position_input, profile, kind="plc-flow-fig5")
    metres = loop_scaling(params, profile).metres_per_pulse if profile.plant is not None else None
    return PlcFlow(params, angle_scale, valid, guard, metres)


def with_region_gains(params: Params, region: str, **changes) -> Params:
    """A copy of ``params`` with one region's settings changed (for experiments and tuning)."""
    current = getattr(params, region)
    return dataclasses.replace(params, **{region: dataclasses.replace(current, **changes)})
