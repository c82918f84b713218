"""The end-of-run verdict of a set-point loop (a level, a speed, a temperature): does it settle?

:class:`SettleVerdict` watches the profile's ``settle:`` section (see
:class:`~rtctl.profile.schema.SettleWatch`): one signal (``input:NAME`` or
``trace:NAME``) against its set-point (a constant in the signal's unit, or a
signal), from ``start`` on.  The step is ``setpoint - y(start)``; the band is
``band`` x |step| (a percentage) or ``band`` itself (an absolute value).  It
keeps a handful of floats, updated each cycle without allocating:

* **settling time**: from ``start`` to the moment the signal last entered the
  band and stayed in it to the end of the run;
* **overshoot**: the largest excursion past the set-point in the step's
  direction, as a fraction of |step|;
* **steady-state error**: set-point minus signal, the mean of the last
  ``window`` s of samples (fewer when it settled more recently); the last
  error when it never settled.

The verdict line: ``settles in 3.42 s (±2 % of a 0.5 m step to 0.5 m), overshoot
4.1 %, steady-state error 0.31 mm`` or ``does not settle: ...``; limits the
profile states (``settling_time``, ``overshoot``, ``steady_state_error``) are
judged after it.
"""

from __future__ import annotations

import math

from rtctl.errors import ConfigError


def _source_index(source: str, image, program) -> tuple[list[float], int]:
    kind, _, name = source.partition(":")
    if kind == "input" and name in image.input_names:
        return image.inputs, image.input_index(name)
    if kind == "output" and name in image.output_names:
        return image.outputs, image.output_index(name)
    if kind == "trace" and name in program.trace_names:
        return program.trace, program.trace_names.index(name)
    known = ([f"input:{n}" for n in image.input_names] + [f"output:{n}" for n in image.output_names]
             + [f"trace:{n}" for n in program.trace_names])
    raise ConfigError(f"settle: expected a signal of the running program ({', '.join(known)}), found {source!r}")


class SettleVerdict:
    """Accumulates the settling figures of one run.

    Parameters
    ----------
    watch
        The profile's :class:`~rtctl.profile.schema.SettleWatch`.
    unit
        SI dimension of the watched signal, for the text.
    period
        Scan period, s: the last sample stands for one period.
    """

    def __init__(self, watch, unit: str = "1", period: float = 0.0) -> None:
        self.watch = watch
        self.executor = None
        self.unit = unit
        self.period = period
        self.constant = not isinstance(watch.setpoint, str)
        self._signal: tuple[list[float], int] = ([0.0], 0)
        self._setpoint: tuple[list[float], int] = ([float(watch.setpoint) if self.constant else 0.0], 0)
        self.cycles = 0
        self.t = 0.0
        self.y0 = math.nan
        self.step = 0.0
        self.setpoint = math.nan
        self.error = math.nan
        self.inside = False
        self.entered_at = math.nan
        self.left_at = math.nan
        self.peak = 0.0
        #: the last errors since the signal entered the band, a preallocated ring of ``window`` s
        self._errors = [0.0] * max(1, int(round(watch.window / period)) if period > 0.0 else 1)
        self._written = 0
        #: the fault that ended the run, if one did (set by the caller after the run)
        self.fault: str | None = None

    @classmethod
    def for_profile(cls, profile) -> SettleVerdict | None:
        """The verdict the profile's ``settle:`` section asks for (None without one)."""
        watch = getattr(profile, "settle", None)
        if watch is None:
            return None
        units = {f"input:{c.name}": c.unit for c in profile.io.inputs}
        units.update({f"output:{c.name}": c.unit for c in profile.io.outputs})
        return cls(watch, units.get(watch.signal, "1"), profile.scan.period)

    def bind(self, image, program) -> None:
        """Resolve the watched signal and set-point in the image or the program's trace (ConfigError if absent)."""
        self._signal = _source_index(self.watch.signal, image, program)
        if not self.constant:
            self._setpoint = _source_index(self.watch.setpoint, image, program)

    # -- housekeeper interface (scan thread) -------------------------------------------
    def start(self, executor) -> None:
        self.executor = executor
        self.bind(executor.image, executor.program)

    def on_cycle(self, n: int, t: float, image, program) -> None:
        values, index = self._signal
        reference, at = self._setpoint
        self.update(t, values[index], reference[at])

    def stop(self) -> None:
        """Take the scan the program faulted in (no ``on_cycle`` saw it), then let go of the executor."""
        executor = self.executor
        if executor is not None and executor.fault_inputs_read:
            self.on_cycle(executor.cycle, executor.t, executor.image, executor.program)
        self.executor = None

    def update(self, t: float, y: float, setpoint: float) -> None:
        """One sample: the signal ``y`` and its set-point at scan time ``t`` (s), SI."""
        self.t = t
        self.cycles += 1
        if t < self.watch.start:
            return
        if self.y0 != self.y0:  # NaN: the first sample judged
            self.y0 = y
        self.setpoint = setpoint
        step = setpoint - self.y0
        self.step = step
        error = setpoint - y
        band = self.watch.band * (abs(step) if abs(step) > 0.0 else abs(setpoint)) if self.watch.relative \
            else self.watch.band
        if step > 0.0 and -error > self.peak:
            self.peak = -error
        elif step < 0.0 and error > self.peak:
            self.peak = error
        if -band <= error <= band:
            if not self.inside:
                self.inside = True
                self.entered_at = t
                self._written = 0
            errors = self._errors
            errors[self._written % len(errors)] = error
            self._written += 1
        elif self.inside:
            self.inside = False
            self.left_at = t
        self.error = error

    # -- off the scan ------------------------------------------------------------------
    @classmethod
    def of_run(cls, profile, run) -> SettleVerdict | None:
        """The verdict of a recorded run (a :class:`~rtctl.scan.session.SimulationResult`)."""
        verdict = cls.for_profile(profile)
        if verdict is None:
            return None
        signal = _recorded(run, verdict.watch.signal)
        setpoint = None if verdict.constant else _recorded(run, verdict.watch.setpoint)
        constant = float(verdict.watch.setpoint) if verdict.constant else 0.0
        for i, t in enumerate(run.t.tolist()):
            verdict.update(t, float(signal[i]), constant if setpoint is None else float(setpoint[i]))
        verdict.fault = run.fault
        return verdict

    def result(self) -> dict[str, float | bool | str | None]:
        """The verdict as numbers (SI): settled, settling time, overshoot (fraction), steady-state error."""
        judged = self.y0 == self.y0
        settled = self.inside and not self.fault
        if settled:
            count = min(self._written, len(self._errors))
            recent = [self._errors[(self._written - 1 - k) % len(self._errors)] for k in range(count)]
            sse = sum(recent) / count
        else:
            sse = self.error if judged else None
        result = {
            "outcome": "settled" if settled else "fault" if self.fault else "not settled",
            "settled": settled,
            "settling_time_s": self.entered_at - self.watch.start if settled else None,
            "overshoot": self.peak / abs(self.step) if judged and self.step != 0.0 else None,
            "steady_state_error": sse,
            "setpoint": self.setpoint if judged else None,
            "step": self.step if judged else None,
            "band": self._band_width() if judged else None,
            "unit": self.unit,
            "fault": self.fault,
        }
        result["misses"] = self._misses(result)
        return result

    def _band_width(self) -> float:
        w = self.watch
        return w.band * (abs(self.step) if self.step else abs(self.setpoint)) if w.relative else w.band

    def _misses(self, r: dict) -> list[str]:
        w, found = self.watch, []
        if w.settling_time is not None and r["settled"] and r["settling_time_s"] > w.settling_time:
            found.append(f"settling time {r['settling_time_s']:.3g} s > {w.settling_time:g} s")
        if w.overshoot is not None and r["overshoot"] is not None and r["overshoot"] > w.overshoot:
            found.append(f"overshoot {100 * r['overshoot']:.3g} % > {100 * w.overshoot:g} %")
        sse = r["steady_state_error"]
        if w.steady_state_error is not None and sse is not None and abs(sse) > w.steady_state_error:
            found.append(f"steady-state error {self._q(abs(sse))} > {self._q(w.steady_state_error)}")
        return found

    def _q(self, value: float) -> str:
        return f"{value:.4g} {self.unit}" if self.unit != "1" else f"{value:.4g}"

    def text(self) -> str:
        """One line, e.g. ``settles in 3.42 s (within ±2 % of the 0.5 m step to 0.5 m), overshoot 4.1 %, ...``."""
        r = self.result()
        w = self.watch
        if r["setpoint"] is None:
            return f"does not settle: the run ended before the judged start at {w.start:g} s"
        band = f"±{100 * w.band:g} % of the {self._q(abs(r['step']))} step" if w.relative else f"±{self._q(w.band)}"
        where = f"{band} to {self._q(r['setpoint'])}"
        overshoot = "" if r["overshoot"] is None else f", overshoot {100 * r['overshoot']:.3g} %"
        if r["settled"]:
            head = f"settles in {r['settling_time_s']:.3g} s ({where}){overshoot}, steady-state error " \
                   f"{self._q(r['steady_state_error'])}"
        elif self.fault:
            head = f"does not settle: stopped by a fault at {self.t:.2f} s ({where}): {self.fault}"
        else:
            last = f"; last left the band at {self.left_at:.2f} s" if self.left_at == self.left_at else ""
            head = (f"does not settle within {where} by {self.t:.2f} s (error {self._q(r['steady_state_error'])} "
                    f"at the end{last}){overshoot}")
        if r["misses"]:
            head += "; misses " + ", ".join(r["misses"])
        elif r["settled"] and any(v is not None for v in (w.settling_time, w.overshoot, w.steady_state_error)):
            head += "; meets its limits"
        return head


def _recorded(run, source: str):
    kind, _, name = source.partition(":")
    table = {"input": run.inputs, "output": run.outputs, "trace": run.trace}.get(kind, {})
    if name not in table:
        raise ConfigError(f"settle: the recorded run has no {source!r}")
    return table[name]
