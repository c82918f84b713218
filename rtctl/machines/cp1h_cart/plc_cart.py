"""Kind ``plc-flow``: seed 000's Fig. 5 flow made to work on a machine with a finite rail.

The seed's structure is kept: the angle word through an SCL block, zoning
(inverted region |θ| < 45°), a PID(190) stage in the inverted region, and
|MV - 50 %| -> pulse frequency, side of 50 % -> direction.  Two things are
added that the seed's flow lacks and a real machine needs, each in PLC
instructions a CP1H runs:

* **Pendulum region: energy swing-up rungs** (:class:`~rtctl.machines.cp1h_cart.energy_pump.EnergyPump`,
  floating-point +F/-F/*F, COS, LIMT) instead of a PID on the angle with a
  46° set value: they bring the pendulum from hanging at rest to the edge
  of the inverted region while a weak PD keeps the cart near the centre.
* **Inverted region: two PID(190) blocks, summed** — one on the angle
  (SV 0°), one on the cart position (SV 0 mm), each with "MV 50 % at zero
  deviation", added by an arithmetic rung
  ``MV = 50 % + span·(MV_angle - 50 %) + span·(MV_cart - 50 %)`` and limited to
  the MV range.  ``block_span`` (span) is each block's speed at full MV
  deviation in units of ``frequency_max``: with 2, a block alone may ask for
  twice the drive's speed, so the cart block pulling outward near the rail no
  longer cancels the angle block's demand toward the centre (both pinned at
  their limits, the sum 0 m/s); the sum rung's limit is the drive's.  With
  the drive as a velocity source, a PI on θ plus a PI on x summed in the
  speed command is exactly an LQR state feedback on [x, ẋ, θ, θ̇] for the
  cart *acceleration*, integrated once
  (``rtctl design --profile cp1h-cart`` computes the gains and prints the
  PID(190) words).

One scan, rung by rung:

1. angle word -> θ (SCL), cart counter -> x (the channel's scaling, m);
   faults (:class:`~rtctl.machines.cp1h_cart.plc_inputs.InputRung`, as the seed's flow):
   angle word outside the sensor's range or frozen while pulses move, |x| at
   ``travel_limit`` or the end-stop input;
1b. the travel guard (:class:`~rtctl.blocks.travel_guard.TravelGuard`, the
   profile's ``travel`` axis on the cart position, when it has one): once the
   stopping point at the present speed reaches its limit, the speed command is
   braked to 0 at its deceleration (rung 4's pulses) and then the flow faults;
2. identification rung (the rod's ω0² for the energy rung,
   :class:`~rtctl.machines.cp1h_cart.pendulum_frequency.FrequencyRung`; it takes
   samples unless the previous scan was in the inverted region, and holds its
   estimate there), angle-rate rung and zoning;
3. pendulum region: swing-up rungs -> speed register V;
   inverted region: cart PID(190) on the x PV word, angle PID(190) on the θ
   PV word (bumpless on the OFF->ON edge: it starts at the MV that keeps the
   speed the swing-up rungs last commanded), sum rung (``block_span`` times
   each block's deviation, limited), V = (MV - 50 %)·speed per count;
4. pulse output: f = |V| / travel per pulse, limited to ``frequency_max``
   and the CP1H output's limit; direction from the sign of V.

Leaving the inverted region (a fall) hands the last speed back to the
swing-up rungs, which catch the pendulum again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from rtctl.machines.cp1h_cart.energy_pump import EnergyPump
from rtctl.machines.cp1h_cart.pendulum_frequency import FrequencyRung
from rtctl.machines.cp1h_cart.set_points import SetPoints
from rtctl.blocks.limits import Limit
from rtctl.blocks.pid190 import Pid190
from rtctl.blocks.pid190_words import Pid190Words, words_from_gains
from rtctl.blocks.program import BlockSet
from rtctl.machines.cp1h_cart.plc_flow import angle_block, bind_channels
from rtctl.machines.cp1h_cart.plc_inputs import InputRung
from rtctl.control.program import Program
from rtctl.blocks.zoning import INVERTED, PENDULUM, REGION_NAMES, Zoning, region_summary
from rtctl.errors import ConfigError
from rtctl.image import ProcessImage
from rtctl.profile.fields import number, option, quantity
from rtctl.profile.schema import Profile
from rtctl.blocks.pulse import CP1H_OUTPUT_LIMIT
from rtctl.blocks.scl import LinearScale
from rtctl.blocks.travel_guard import TRAVEL_GUARD, TravelGuard
from rtctl.machines.cp1h_cart.travel_rung import travel_guard

_floor, _sqrt = math.floor, math.sqrt

#: the two PID(190) blocks of the inverted region, as named in parameters and the HMI
LOOPS = ("angle", "cart")


@dataclass(frozen=True, kw_only=True)
class LoopPid:
    """One PID(190) block of the inverted region, in the PLC's terms."""

    proportional_gain: float = number(minimum=0.0, exclusive_minimum=True,
                                      doc="Kp, MV counts per PV count (P = 1000/Kp in 0.1 %)")
    integral_time: float | None = quantity("s", None, minimum=0.0, exclusive_minimum=True,
                                           doc="Ti; none = no integral action (Tik = 9999)")
    derivative_time: float = quantity("s", 0.0, minimum=0.0, doc="Td; 0 = none")
    operation: Literal["reverse", "forward"] = option("forward", doc="forward: MV rises with PV")


@dataclass(frozen=True)
class Swing:
    """The swing-up rungs' constants (see :mod:`rtctl.machines.cp1h_cart.energy_pump`)."""

    gain: float = number(0.05, minimum=0.0, doc="pump gain, (m/s^2) per (rad^2/s^2) of missing energy")
    accel_limit: float = quantity("m/s^2", 3.0, minimum=0.0, doc="largest pump acceleration")
    centring: float = number(4.0, minimum=0.0, doc="cart position feedback on the acceleration, 1/s^2")
    damping: float = number(3.0, minimum=0.0, doc="cart speed feedback on the acceleration, 1/s")
    rate_filter: float = quantity("s", 0.01, minimum=0.0, doc="angle-rate filter time constant")
    target: float = number(0.0, doc="energy the pump aims at, rad^2/s^2 (0: just enough to reach upright)")


@dataclass(frozen=True)
class Identify:
    """The identification rung's constants (see :mod:`rtctl.machines.cp1h_cart.pendulum_frequency`)."""

    filter_time: float = quantity("s", 0.01, minimum=0.0, doc="time constant of each of the two lags on phi and y")
    excitation: float = number(10.0, minimum=0.0, doc="sum of phi^2 from which the estimate is used")
    bounds: tuple[float, float] = number((0.5, 2.0), minimum=0.0, exclusive_minimum=True,
                                         doc="factors on the nominal omega0^2 inside which the estimate is used")
    gravity: float = quantity("m/s^2", 9.81, minimum=0.0, exclusive_minimum=True, doc="g")


@dataclass(frozen=True, kw_only=True)
class Params:
    angle_input: str = option("pendulum_angle", doc="input channel of the angle sensor (raw word used)")
    position_input: str = option("cart_position", doc="input channel of the cart encoder, m")
    end_stop_input: str | None = option("end_stop", doc="end-stop input (used when the profile has it)")
    frequency_output: str = option("pulse_frequency", doc="output channel, Hz")
    direction_output: str = option("direction", doc="output channel, 0/1")
    angle_word_bits: int = number(16, minimum=8, maximum=32, doc="width of the signed angle word")
    travel_per_pulse: float = quantity("m", minimum=0.0, exclusive_minimum=True,
                                       doc="cart travel per command pulse (the drive's gear: pulley / Pn008)")
    pendulum_frequency: float = quantity("rad/s", minimum=0.0, exclusive_minimum=True,
                                         doc="nominal ω0 = sqrt(m g l / J): the energy rung's start and fallback")
    boundary: float = quantity("rad", math.pi / 4, minimum=0.0, exclusive_minimum=True,
                               doc="inverted region |θ| below this (seed: 45°)")
    hysteresis: float = quantity("rad", 0.0, minimum=0.0, doc="width of the zoning hysteresis band")
    bits: int = number(16, minimum=8, maximum=16, doc="PID(190) input/output range, bits")
    angle_pv_range: tuple[float, float] = quantity("rad", (-math.pi, math.pi), doc="angles onto PV 0..full scale")
    cart_pv_range: tuple[float, float] = quantity("m", (-0.25, 0.25), doc="cart positions onto PV 0..full scale")
    sampling_period: float = quantity("s", 0.01, minimum=0.01, maximum=99.99, doc="PID(190) sampling period")
    frequency_max: float = quantity("Hz", minimum=0.0, exclusive_minimum=True,
                                    doc="pulse frequency at full MV deviation, and the largest sent")
    block_span: float = number(1.0, minimum=1.0,
                               doc="speed at each PID(190) block's full MV deviation, in units of frequency_max "
                                   "(the sum rung limits their sum to frequency_max)")
    angle: LoopPid = option(doc="angle PID(190), SV 0° (upright)")
    cart: LoopPid = option(doc="cart-position PID(190), SV 0 m (centre)")
    swing: Swing = option(Swing())
    identify: Identify = option(Identify())
    positive_direction_bit: int = number(0, minimum=0, maximum=1, doc="direction bit that drives toward +x")
    pulse_output: int = number(0, minimum=0, maximum=3, doc="CP1H pulse output number (0/1: 100 kHz, 2/3: 30 kHz)")
    travel_limit: float | None = quantity("m", 0.24, minimum=0.0, doc="fault when |cart position| reaches this")
    frozen_scans: int = number(50, minimum=2, doc="scans without an angle change that mean a frozen sensor ...")
    frozen_frequency: float = quantity("Hz", 2000.0, minimum=0.0,
                                       doc="... while the signed pulse frequency changed by at least this")


def pv_scale(low: float, high: float, bits: int, name: str) -> LinearScale:
    """SCL block: an SI range onto the PID(190) PV word 0..2^bits - 1, rounded and clamped."""
    full = float((1 << bits) - 1)
    if not low < high:
        raise ConfigError(f"{name}: PV range must be increasing, got ({low}, {high})")
    return LinearScale(low, 0.0, high, full, result_range=(0.0, full), rounding=True, name=name)


def loop_words(loop: LoopPid, params: Params, scale: LinearScale, name: str) -> Pid190Words:
    """The PID(190) block of one loop (SV at the scale's 0), ConfigError naming the field when out of range."""
    return words_from_gains(loop.proportional_gain, loop.integral_time, loop.derivative_time,
                            sampling_period=params.sampling_period, name=name, set_value=int(scale(0.0)),
                            operation=loop.operation, zero_deviation_mv="50%", bits=params.bits)


class PlcSwingBalance(BlockSet, Program):
    """Zoning + energy swing-up rungs + angle and cart PID(190) summed + pulse output."""

    kind = "plc-flow"
    summary = "seed 000 flow for a finite rail: zoning, swing-up rungs, angle + cart PID(190) summed, pulses"
    trace_names = ("region", "pulse_frequency", "direction", "cart_speed", "energy", "mv_angle", "mv_cart",
                   "transitions", "omega0", "omega0_trusted")

    def __init__(self, params: Params, angle_scale: LinearScale, angle_valid: tuple[float, float],
                 guard: TravelGuard | None = None) -> None:
        super().__init__()
        self.params = params
        #: the braking-distance travel guard of the cart axis (the profile's ``travel``), or None
        self.guard = guard
        self.angle_scale = angle_scale
        self.input_rung = InputRung(params.angle_word_bits, angle_valid,
                                    math.inf if params.travel_limit is None else params.travel_limit,
                                    params.frozen_scans, params.frozen_frequency)
        bits = params.bits
        self.angle_pv = pv_scale(*params.angle_pv_range, bits, "angle PV scaling (rad -> PID(190) PV)")
        self.cart_pv = pv_scale(*params.cart_pv_range, bits, "cart PV scaling (m -> PID(190) PV)")
        self.pids = tuple(
            Pid190(loop_words(getattr(params, loop), params, scale, f"{loop} PID(190)"), name=f"{loop} PID(190)",
                   bumpless=loop == "angle")
            for loop, scale in zip(LOOPS, (self.angle_pv, self.cart_pv)))
        full = float((1 << bits) - 1)
        self.centre = full / 2.0
        #: the sum rung's limit to the MV range
        self.mv_range = Limit(0.0, full, name="plc-flow sum rung")
        limit = CP1H_OUTPUT_LIMIT[params.pulse_output]
        if params.frequency_max > limit:
            raise ConfigError(f"plc-flow: frequency_max {params.frequency_max:g} Hz exceeds the CP1H "
                              f"output {params.pulse_output} limit of {limit:g} Hz")
        self.frequency_max = params.frequency_max
        self.per_pulse = params.travel_per_pulse
        #: m/s per MV count off 50 % of the sum rung's MV (the pulse output's)
        self.speed_per_count = params.frequency_max / self.centre * params.travel_per_pulse
        #: sum-rung MV counts per MV count of a block (block_span: a block alone may ask for more than
        #: frequency_max, so two blocks pulling apart do not pin each other; the sum rung limits the total)
        self.block_span = params.block_span
        self.speed_max = params.frequency_max * params.travel_per_pulse
        s = params.swing
        self.pump = EnergyPump(params.pendulum_frequency ** 2, s.gain, s.accel_limit, self.speed_max,
                               s.centring, s.damping, s.rate_filter, s.target)
        ident = params.identify
        self.frequency_rung = FrequencyRung(params.pendulum_frequency ** 2, ident.gravity, ident.filter_time,
                                            ident.excitation, ident.bounds, name="plc-flow identify")
        self.zoning = Zoning(params.boundary, params.hysteresis)
        #: online parameters: both PID(190) blocks' words, the swing-up rungs' gain, accel_limit, target,
        #: and both SV words as engineering set points (setpoint.angle in rad, setpoint.cart in m)
        self.set_points = SetPoints(dict(zip(LOOPS, self.pids)), {"angle": self.angle_pv, "cart": self.cart_pv})
        self.named_blocks = {**dict(zip(LOOPS, self.pids)), "swing": self.pump, "setpoint": self.set_points}
        self.forward_bit = float(params.positive_direction_bit)
        self.reverse_bit = 1.0 - self.forward_bit
        self._reset_state()

    def _reset_state(self) -> None:
        self.fault: str | None = None
        self.region = -1
        self.angle = 0.0
        self.position = 0.0
        self.speed = 0.0
        self.mv = self.centre
        self.frequency = 0.0
        self.direction = self.forward_bit
        self.region_time = [0.0, 0.0]
        self.zoning.reset()
        self.frequency_rung.reset()
        self.pump.omega0_sq = self.frequency_rung.omega0_sq
        self.pump.reset()
        self.input_rung.reset()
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
        for pid in self.pids:
            pid.execute(False, 0.0, 0.0)
            pid.track(self.centre)

    def scan(self, t: float, dt: float, image: ProcessImage) -> str | None:
        if self.fault is not None:
            return self._stop(image, self.fault)
        # rung 1: inputs, faults
        rung = self.input_rung
        fault = rung.check(image, self.frequency if self.direction == self.forward_bit else -self.frequency)
        if fault is not None:
            return self._stop(image, fault)
        position = image.inputs[self.position_index]
        guard = self.guard
        trace = self.trace
        if guard is not None and guard.update(position, dt):
            # rung 1b: the stopping point reached the travel limit: brake at the guard's deceleration, then stop
            if guard.stopped:
                return self._stop(image, TRAVEL_GUARD)
            speed = guard.command
        else:
            angle = self.angle_scale.update(rung.word)
            # rung 2: ω0² identified while the pendulum swings (the previous scan's region; held from the
            # scan it enters the inverted region, rung 3b, while it balances), angle rate and energy, zoning
            pump = self.pump
            identify = self.frequency_rung
            if self.region != INVERTED:
                pump.omega0_sq = omega0_sq = identify.update(angle, position, dt)
                trace[8] = _sqrt(omega0_sq)
                trace[9] = 1.0 if identify.trusted else 0.0
            pump.observe(angle, dt)
            zoning = self.zoning
            region = zoning.update(angle, t)
            self.region_time[region] += dt
            angle_pid, cart_pid = self.pids
            centre = self.centre
            if region == PENDULUM:
                # rung 3a: swing-up
                if self.region == INVERTED:
                    pump.speed = self.speed  # hand the last speed back (bumpless)
                angle_pid.execute(False, 0.0, dt)
                cart_pid.execute(False, 0.0, dt)
                speed = pump.update(position, dt)
                mv = centre + speed / self.speed_per_count
            else:
                # rung 3b: cart PID(190), angle PID(190) (bumpless edge), sum rung
                if self.region != INVERTED:
                    identify.hold()  # its ω0² (pump.omega0_sq, trace) stays until the pendulum swings again
                    if self.region == PENDULUM:
                        pump.update(position, dt)  # the speed the swing-up would command now
                cart_mv = cart_pid.execute(True, self.cart_pv.update(position), dt)
                if not angle_pid.active:
                    angle_pid.track(centre + pump.speed / (self.block_span * self.speed_per_count)
                                    - (cart_mv - centre))
                angle_mv = angle_pid.execute(True, self.angle_pv.update(angle), dt)
                mv = self.mv_range.update(centre + self.block_span * (angle_mv + cart_mv - 2.0 * centre))
                speed = (mv - centre) * self.speed_per_count
            self.region = region
            self.angle = angle
            self.position = position
            self.mv = mv
            trace[0] = region
            trace[4] = pump.energy
            trace[5] = angle_pid.mv
            trace[6] = cart_pid.mv
            trace[7] = zoning.transitions
        # rung 4: the speed command (m/s, + toward +x) as pulse frequency and direction, limited to frequency_max
        if speed >= 0.0:
            frequency = speed / self.per_pulse
            direction = self.forward_bit
        else:
            frequency = -speed / self.per_pulse
            direction = self.reverse_bit
        frequency = _floor(frequency + 0.5)
        if frequency > self.frequency_max:
            frequency = self.frequency_max
        self.speed = speed
        self.frequency = frequency
        self.direction = direction
        outputs = image.outputs
        outputs[self.frequency_index] = frequency
        outputs[self.direction_index] = direction
        trace[1] = frequency
        trace[2] = direction
        trace[3] = speed
        return None

    def _stop(self, image: ProcessImage, reason: str) -> str:
        self.fault = reason
        self.frequency = 0.0
        image.outputs[self.frequency_index] = 0.0
        self.trace[1] = 0.0
        return reason

    # -- operator access (parameters, set_parameter: BlockSet) ----------------------------
    def status(self) -> dict[str, float | str]:
        return {
            "region": REGION_NAMES[self.region] if self.region >= 0 else "-",
            "angle_deg": math.degrees(self.angle),
            "cart_mm": 1e3 * self.position,
            "pulse_frequency": self.frequency if self.direction == self.forward_bit else -self.frequency,
            "transitions": self.zoning.transitions,
            "fault": self.fault or "",
        }

    def run_summary(self) -> dict[str, float | str]:
        return region_summary(self.zoning, self.region_time)


def make(params: Params, profile: Profile) -> PlcSwingBalance:
    """Build the program: scaling blocks, both PID(190) blocks (words checked), swing-up rungs."""
    plant = profile.plant.params
    if hasattr(plant, "travel_per_rev") and hasattr(plant, "pulses_per_rev"):
        drive = plant.travel_per_rev / plant.pulses_per_rev
        if abs(drive - params.travel_per_pulse) > 1e-6 * drive:
            raise ConfigError(f"plc-flow: travel_per_pulse {params.travel_per_pulse * 1e6:g} um does not "
                              f"match the drive's gear ({plant.travel_per_rev * 1e3:g} mm per {plant.pulses_per_rev:g} "
                              f"pulses = {drive * 1e6:g} um)")
    scale, valid = angle_block(params.angle_input, None, None, profile, kind="plc-flow")
    return PlcSwingBalance(params, scale, valid, travel_guard(params.position_input, profile))

