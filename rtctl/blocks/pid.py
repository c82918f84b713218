"""The complete PID block: ISA or parallel form, setpoint weights, filtered D, limits, anti-windup, manual/auto.

Control law (Åström and Hägglund, *Advanced PID Control*, ch. 3), r the
setpoint, y the measurement, s = +1 for reverse action (the output rises
when y < r: heating, level by inflow) and -1 for direct action (cooling)::

    u = sat( P + I + D + ff )                         sat: [output_low, output_high]
    P = s · Kp · (b·r - y)                            b: setpoint_weight (1: P on error, 0: on measurement)
    D = Kd · d/dt (s · (c·r - y)) through 1/(1 + Tf s)   c: derivative_weight (0: D on measurement)
    I = s · Ki · ∫ (r - y) dt                         always on the full error

Forms (chosen at build, named in the parameters):

* ``isa`` (standard): ``gain`` K, ``integral_time`` Ti (s, inf = no
  integral), ``derivative_time`` Td (s): Kp = K, Ki = K/Ti, Kd = K·Td;
  the derivative filter as ``derivative_filter`` N (Tf = Td/N, following
  Td) or as ``filter_time`` Tf (s);
* ``parallel``: ``proportional_gain`` Kp, ``integral_gain`` Ki (1/s),
  ``derivative_gain`` Kd (s), ``filter_time`` Tf (s).

Discretisation on the actual scan interval h (the executor's ``dt``): the
integral by forward rectangles (the output of a scan uses the integral of
the scans before it, so a constant error e gives exactly u = Kp e + Ki e t),
the derivative by backward Euler, ``D[k] = (Tf·D[k-1] + Kd·Δ(s(c r - y))) / (Tf + h)``
(stable for every h and Tf; Tf = 0 is the plain difference).  The first
scan has no previous sample: D = 0.

Anti-windup (``anti_windup``):

* ``clamping`` (conditional integration): an integral step that would drive
  an output already beyond a limit further out is not taken;
* ``back-calculation``: the integral is pulled back by (u - v)·h/Tt, v the
  unsaturated output, Tt = ``tracking_time`` (s; √(Ti·Td) or Ti/2 are the
  usual choices);
* ``none``: the textbook windup, for comparison.

Manual/auto (``auto`` 1/0, ``manual_output``): in manual the output is
``manual_output`` (clamped to the limits); in auto ``manual_output`` tracks
the output, so switching to manual does not move it; switching to auto sets
the integral so that the first auto output equals the last manual one.
Both ways are bumpless.  With integral action, an online change of K or b
moves the integral by the change of P, so a retune does not kick the output.

Every parameter is checked when set (a negative time, a NaN, limits the
wrong way round, a manual output outside the limits): ConfigError, and
nothing changed.  Retained: the integral, the mode and the manual output.
A NaN measurement gives a NaN output for that scan and leaves the integral
and the derivative state as they were.  ``update`` allocates nothing.
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

from rtctl.blocks.block import ANY, SWITCH, TIME, Block, Range
from rtctl.errors import ConfigError

_GAIN = Range(0.0, low_open=True)
_NON_NEGATIVE = Range(0.0)
_INTEGRAL_TIME = Range(0.0, unit="s", low_open=True, infinite=True)
_TRACKING_TIME = Range(0.0, unit="s", low_open=True)
_DIVISOR = Range(0.0, low_open=True, infinite=True)
_WEIGHT = Range(0.0, 1.0)
_LIMIT = Range(infinite=True)

_COMMON = {"setpoint_weight": _WEIGHT, "derivative_weight": _WEIGHT, "output_low": _LIMIT,
           "output_high": _LIMIT, "auto": SWITCH, "manual_output": ANY}
_ISA = {"gain": _GAIN, "integral_time": _INTEGRAL_TIME, "derivative_time": TIME}
_PARALLEL = {"proportional_gain": _NON_NEGATIVE, "integral_gain": _NON_NEGATIVE,
             "derivative_gain": Range(0.0, unit="s")}
_CLAMPING, _BACK_CALCULATION, _NONE = 0, 1, 2  # (update compares the literals)
_MANUAL, _AUTO, _TO_AUTO = 0, 1, 2  # _TO_AUTO: switched to auto, the bumpless start at the next scan
_ANTI_WINDUP = {"clamping": _CLAMPING, "back-calculation": _BACK_CALCULATION, "none": _NONE}


class Pid(Block):
    """PID controller block: ``u = pid.update(setpoint, measurement, dt, feedforward)``.

    Parameters
    ----------
    form
        ``"isa"`` (gain, integral_time, derivative_time) or ``"parallel"``
        (proportional_gain, integral_gain, derivative_gain).
    gain, integral_time, derivative_time
        ISA: K (output units per measurement unit, > 0), Ti (s, > 0, inf =
        none), Td (s, >= 0).
    proportional_gain, integral_gain, derivative_gain
        Parallel: Kp (>= 0), Ki (1/s, >= 0), Kd (s, >= 0).
    derivative_filter
        ISA only: N, the filter time Tf = Td/N (> 0; inf = no filter).
    filter_time
        Tf, s (>= 0), when ``derivative_filter`` is not given (default 0).
    setpoint_weight, derivative_weight
        b and c, 0..1 (defaults 1 and 0: P on error, D on measurement).
    output_low, output_high
        Output limits in output units (low <= high; ±inf for none).
    anti_windup
        ``"clamping"``, ``"back-calculation"`` or ``"none"``.
    tracking_time
        Tt for back-calculation, s (> 0; default: Ti, or 1 s without integral).
    action
        ``"reverse"`` (output rises when the measurement is below the
        setpoint) or ``"direct"``.
    auto
        Start in auto (True) or in manual.
    manual_output
        The output in manual, output units (default 0, clamped into the limits).
    name
        Used in messages.
    """

    __slots__ = ("name", "form", "ranges", "gain", "integral_time", "derivative_time", "proportional_gain",
                 "integral_gain", "derivative_gain", "derivative_filter", "filter_time", "setpoint_weight",
                 "derivative_weight", "output_low", "output_high", "anti_windup", "tracking_time", "action",
                 "_mode", "manual_output", "output", "integral", "d", "saturated",
                 "_kp", "_ki", "_kd", "_tf", "_sign", "_windup", "_started", "_last", "_r", "_y",
                 "_p_gain", "_p_weight", "_i_gain", "_d_weight", "_per_tracking_time", "_p_on_error",
                 "_d_on_measurement", "_minus_sign", "_d_unfiltered")
    retained_ranges: ClassVar[dict[str, Range]] = {"integral": ANY, "auto": SWITCH, "manual_output": ANY}

    def __init__(self, *, form: Literal["isa", "parallel"] = "isa", gain: float = 1.0,
                 integral_time: float = math.inf, derivative_time: float = 0.0,
                 proportional_gain: float = 1.0, integral_gain: float = 0.0, derivative_gain: float = 0.0,
                 derivative_filter: float | None = None, filter_time: float | None = None,
                 setpoint_weight: float = 1.0, derivative_weight: float = 0.0,
                 output_low: float = -math.inf, output_high: float = math.inf,
                 anti_windup: Literal["clamping", "back-calculation", "none"] = "clamping",
                 tracking_time: float | None = None, action: Literal["reverse", "direct"] = "reverse",
                 auto: bool = True, manual_output: float | None = None, name: str = "PID") -> None:
        self.name = name
        if form not in ("isa", "parallel"):
            raise ConfigError(f"{name}: form expected 'isa' or 'parallel', found {form!r}")
        if anti_windup not in _ANTI_WINDUP:
            raise ConfigError(f"{name}: anti_windup expected one of {sorted(_ANTI_WINDUP)}, found {anti_windup!r}")
        if action not in ("reverse", "direct"):
            raise ConfigError(f"{name}: action expected 'reverse' or 'direct', found {action!r}")
        if derivative_filter is not None and (form != "isa" or filter_time is not None):
            raise ConfigError(f"{name}: derivative_filter (N) is for the isa form without filter_time; "
                              f"found form {form!r}, filter_time {filter_time!r}")
        ranges = dict(_ISA if form == "isa" else _PARALLEL)
        ranges["derivative_filter" if derivative_filter is not None else "filter_time"] = (
            _DIVISOR if derivative_filter is not None else TIME)
        if anti_windup == "back-calculation":
            ranges["tracking_time"] = _TRACKING_TIME
        ranges.update(_COMMON)
        self.form = form
        self.ranges = ranges
        self.anti_windup = anti_windup
        self.action = action
        self._windup = _ANTI_WINDUP[anti_windup]
        self._sign = 1.0 if action == "reverse" else -1.0
        values = {"gain": gain, "integral_time": integral_time, "derivative_time": derivative_time,
                  "proportional_gain": proportional_gain, "integral_gain": integral_gain,
                  "derivative_gain": derivative_gain, "derivative_filter": derivative_filter,
                  "filter_time": 0.0 if filter_time is None else filter_time,
                  "setpoint_weight": setpoint_weight, "derivative_weight": derivative_weight,
                  "output_low": output_low, "output_high": output_high,
                  "tracking_time": tracking_time if tracking_time is not None else (
                      integral_time if form == "isa" and math.isfinite(integral_time) else 1.0),
                  "manual_output": 0.0 if manual_output is None else manual_output}
        for key, value in values.items():
            limits = ranges.get(key)
            setattr(self, key, limits.check(name, key, value) if limits is not None else value)
        if manual_output is None:  # 0 clamped into the limits
            self.manual_output = min(max(0.0, self.output_low), self.output_high)
        self._check_limits(self.output_low, self.output_high, self.manual_output)
        self._mode = _AUTO if auto else _MANUAL
        self.output = self.integral = self.d = 0.0
        self.saturated = 0
        self._started = False
        self._last = 0.0
        self._r = self._y = math.nan  # no scan yet
        self._derive()

    # -- parameters ----------------------------------------------------------------------
    def _derive(self) -> None:
        if self.form == "isa":
            k = self.gain
            self._kp = k
            self._ki = 0.0 if math.isinf(self.integral_time) else k / self.integral_time
            self._kd = k * self.derivative_time
            n = self.derivative_filter
            self._tf = (0.0 if n is None or math.isinf(n) else self.derivative_time / n) if "filter_time" not in \
                self.ranges else self.filter_time
        else:
            self._kp, self._ki, self._kd = self.proportional_gain, self.integral_gain, self.derivative_gain
            self._tf = self.filter_time
        # the scan's coefficients, action folded in: P = p_gain·(b r - y), I step = i_gain·(r - y)·h,
        # D input = d_weight·r - s·y; and which of update's shorter forms apply: P = p_gain·(r - y) for
        # b = 1, D input = -s·y for c = 0, D = Kd·Δ/h for Tf = 0 (the filter's formula with Tf = 0)
        s = self._sign
        self._p_gain = s * self._kp
        self._p_weight = self.setpoint_weight
        self._i_gain = s * self._ki
        self._d_weight = s * self.derivative_weight
        self._per_tracking_time = 1.0 / self.tracking_time if self._windup == _BACK_CALCULATION else 0.0
        self._p_on_error = self.setpoint_weight == 1.0
        self._d_on_measurement = self.derivative_weight == 0.0
        self._minus_sign = -s
        self._d_unfiltered = self._tf == 0.0

    def _check_limits(self, low: float, high: float, manual: float) -> None:
        if not low <= high:
            raise ConfigError(f"{self.name}: output_low expected <= output_high, found {low:g} > {high:g}")
        if not low <= manual <= high:
            raise ConfigError(f"{self.name}: manual_output expected within the output limits "
                              f"{low:g}..{high:g}, found {manual:g}")

    def parameters(self) -> dict[str, float]:
        values = {name: float(getattr(self, name)) for name in self.ranges if name != "auto"}
        values["auto"] = 1.0 if self._mode else 0.0
        if self._mode:
            values["manual_output"] = self.output  # in auto the manual output follows the output
        return values

    @property
    def auto(self) -> bool:
        """True in auto; setting it switches bumplessly (to manual at the last output, to auto from it)."""
        return self._mode != _MANUAL

    @auto.setter
    def auto(self, value: bool) -> None:
        if value:
            if self._mode == _MANUAL:
                self._mode = _TO_AUTO
        elif self._mode != _MANUAL:
            self._mode = _MANUAL
            self.manual_output = self.output

    @property
    def p(self) -> float:
        """The proportional term of the last scan, output units."""
        return self._p_gain * (self._p_weight * self._r - self._y)

    def _cross_check(self, name: str, value: float) -> None:
        if name in ("output_low", "output_high"):
            low = value if name == "output_low" else self.output_low
            high = value if name == "output_high" else self.output_high
            self._check_limits(low, high, min(max(self.manual_output, low), high))
        elif name == "manual_output":
            self._check_limits(self.output_low, self.output_high, value)

    def _apply(self, name: str, value: float) -> None:
        if name == "auto":
            self.auto = value == 1.0
            return
        p_before = self._proportional(self._r, self._y)
        kd_before = self._kd
        setattr(self, name, value)
        if name in ("output_low", "output_high"):
            self.manual_output = min(max(self.manual_output, self.output_low), self.output_high)
        self._derive()
        if name in ("derivative_time", "derivative_gain", "derivative_filter", "filter_time"):
            self._started = self._started and self._kd != 0.0 and kd_before != 0.0  # D restarts from a sample
        if self._y == self._y and self._ki > 0.0:  # a retune of K or b does not kick the output: the integral
            self.integral += p_before - self._proportional(self._r, self._y)  # takes up the change of P

    def _proportional(self, r: float, y: float) -> float:
        return self._p_gain * (self._p_weight * r - y)

    def set_auto(self, auto: bool) -> None:
        """Auto (True) or manual (False); bumpless both ways (see the module doc)."""
        self.auto = bool(auto)

    # -- retained state ------------------------------------------------------------------
    def retained(self) -> dict[str, float]:
        return {"integral": self.integral, "auto": 1.0 if self._mode else 0.0,
                "manual_output": self.output if self._mode else self.manual_output}

    def check_restore(self, values):
        checked = super().check_restore(values)
        if "manual_output" in checked:
            self._check_limits(self.output_low, self.output_high, checked["manual_output"])
        return checked

    def _restore(self, values) -> None:
        if "integral" in values:
            self.integral = values["integral"]
        if "manual_output" in values:
            self.manual_output = values["manual_output"]
        if "auto" in values:  # the integral is the restored one: no bumpless start on top of it
            self._mode = _AUTO if values["auto"] == 1.0 else _MANUAL

    # -- the scan ----------------------------------------------------------------------------
    def update(self, setpoint: float, measurement: float, dt: float, feedforward: float = 0.0) -> float:
        """One scan: setpoint r and measurement y (same unit), ``dt`` s since the last scan, feed-forward
        in output units; returns the output u.

        The coefficients are the ones :meth:`_derive` computed when a parameter was last set; the auto
        path is written out with one branch per limit (clamping's condition decided there), manual
        is :meth:`_manual`."""
        error = setpoint - measurement
        if error != error:  # a NaN input: NaN out, the state as it was
            self.output = error
            return error
        if self._p_on_error:
            p = self._p_gain * error
        else:
            p = self._p_gain * (self._p_weight * setpoint - measurement)
        kd = self._kd
        if kd == 0.0:
            d = self.d
        else:
            if self._d_on_measurement:
                ed = self._minus_sign * measurement
            else:
                ed = self._d_weight * setpoint - self._sign * measurement
            if dt > 0.0 and self._started:
                if self._d_unfiltered:
                    self.d = d = kd * (ed - self._last) / dt
                else:
                    tf = self._tf
                    self.d = d = (tf * self.d + kd * (ed - self._last)) / (tf + dt)
            else:
                self._started = True  # (already, when dt is 0: the filter holds)
                d = self.d
            self._last = ed
        self._r = setpoint
        self._y = measurement
        if self._mode != 1:  # not _AUTO
            if self._mode == _MANUAL:
                return self._manual()
            self._mode = _AUTO  # _TO_AUTO, bumpless: the first auto output is the last manual one
            self.integral = self.output - p - d - feedforward
        integral = self.integral
        v = p + integral + d + feedforward
        step = self._i_gain * error * dt
        windup = self._windup
        if v > self.output_high:
            u = self.output_high
            self.saturated = 1
            if windup == 0:  # clamping: no step that drives the output further out
                if not step > 0.0:
                    self.integral = integral + step
                self.output = u
                return u
        elif v < self.output_low:
            u = self.output_low
            self.saturated = -1
            if windup == 0:
                if step > 0.0:
                    self.integral = integral + step
                self.output = u
                return u
        else:
            u = v
            self.saturated = 0
            if windup == 0:
                self.integral = integral + step
                self.output = u
                return u
        if windup == 1:  # back-calculation
            self.integral = integral + (step + (u - v) * dt * self._per_tracking_time)
        else:
            self.integral = integral + step
        self.output = u
        return u

    def _manual(self) -> float:
        """The rest of :meth:`update` in manual: the manual output within the limits, no integral step."""
        v = self.manual_output
        high, low = self.output_high, self.output_low
        self.saturated = 1 if v > high else (-1 if v < low else 0)
        self.output = u = high if v > high else (low if v < low else v)
        return u
