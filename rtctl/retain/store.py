"""One run's retained values: checked at start-up, restored all or nothing, written off the scan.

:meth:`RetainStore.for_run` checks the profile's ``retain.names`` against the
program that will run (each an online parameter, ``parameters()``, or a block
state, ``retained_state()``; else one line, exit 2) and fixes what each name
means: its kind and the ranges of the writable ``param:`` registers the HMI map
serves for it (minimum, maximum, PID(190) word check, word type).  The
fingerprint of that meaning goes into the file.

:meth:`RetainStore.restore` reads the file before the first cycle.  A file
that is damaged, written for another profile or controller, or that no longer
fits (a name gone or added, a kind changed, a value outside today's range, a
value the program refuses) is one line on stderr; the run starts from the
profile's values and the file is renamed ``FILE.bad-TIMESTAMP``.  Nothing is
half-restored: the parameters are set through the program's own
``set_parameter`` and the block states checked by its ``restore_state``, and
on any refusal everything it had changed is set back.

Writing never runs in the scan's timing.  The scan's only part is the count
the mailbox already keeps of applied groups (``Mailbox.applied``, one integer
at the cycle boundary that applied a change); :meth:`RetainStore.changed` runs
in the thread that posted the change (the HMI or dashboard bridge, off the
scan), which reads the set and writes the file before it answers its client;
:meth:`RetainStore.save` writes the final set after the run's last cycle.
Block states in a write after an online change are read while the scan runs
(each value one the scan had, not necessarily all of one cycle); the set
written at the stop is exactly the one after the last cycle.
"""

from __future__ import annotations

import math
import os
import threading
import time
from pathlib import Path

from rtctl.errors import ConfigError
from rtctl.hmi.register_map import RegisterMap, WriteRefused, served_registers
from rtctl.profile.lines import key_where
from rtctl.profile.schema import Profile
from rtctl.retain.file import FORMAT, VERSION, RetainFileError, digest, encode, read_record, temp_path, write_atomic

PARAMETER, STATE = "parameter", "state"


def state_directory() -> Path:
    """Where retain files live by default.

    ``$RTCTL_STATE_DIR``, else systemd's ``$STATE_DIRECTORY`` (``StateDirectory=rtctl``:
    ``/var/lib/rtctl``), else ``$XDG_STATE_HOME/rtctl``, else ``~/.local/state/rtctl``.
    """
    for variable in ("RTCTL_STATE_DIR", "STATE_DIRECTORY"):
        value = os.environ.get(variable, "").split(os.pathsep)[0]
        if value:
            return Path(value)
    xdg = os.environ.get("XDG_STATE_HOME")
    return Path(xdg) / "rtctl" if xdg else Path.home() / ".local" / "state" / "rtctl"


def retain_path(profile: Profile, controller: str) -> Path:
    """The retain file of ``profile`` running ``controller``: ``retain.file`` or ``PROFILE.CONTROLLER.retain.json``."""
    file = profile.retain.file
    if file is None:
        return state_directory() / f"{profile.name}.{controller}.retain.json".replace(os.sep, "_")
    path = Path(os.path.expanduser(file))
    return path if path.is_absolute() else state_directory() / path


def applies(profile: Profile, controller: str) -> bool:
    """True when ``profile`` retains values while ``controller`` runs."""
    retain = profile.retain
    return retain is not None and (not retain.controllers or controller in retain.controllers)


def retained_kinds(profile: Profile, program) -> dict[str, str]:
    """Each of ``retain.names`` -> PARAMETER or STATE of ``program``; ConfigError (``FILE:LINE``) for one it lacks."""
    parameters, states = program.parameters(), program.retained_state()
    kinds: dict[str, str] = {}
    for i, name in enumerate(profile.retain.names):
        if name in parameters and name in states:
            raise ConfigError(f"{key_where(profile.path, ('retain', 'names', i))}: expected a name that is "
                              f"either a parameter or a block state of {program.kind}, found {name!r}, both")
        if name not in parameters and name not in states:
            raise ConfigError(f"{key_where(profile.path, ('retain', 'names', i))}: expected an online parameter "
                              f"({', '.join(sorted(parameters)) or 'none'}) or a block state "
                              f"({', '.join(sorted(states)) or 'none'}) of {program.kind}, found {name!r}")
        kinds[name] = PARAMETER if name in parameters else STATE
    return kinds


def _utc(seconds: float, compact: bool = False) -> str:
    return time.strftime("%Y%m%dT%H%M%SZ" if compact else "%Y-%m-%dT%H:%M:%SZ", time.gmtime(seconds))


class RetainStore:
    """The retained values of one ``rtctl run`` (see the module docstring).

    Parameters
    ----------
    profile, controller
        The loaded profile (with a ``retain`` section) and the controller that runs.
    program
        That controller's program, built (its names are checked here).
    write
        Write the file (False: ``--fast``, read only).
    say
        Called with each one-line message (stderr in ``rtctl run``).
    """

    def __init__(self, profile: Profile, controller: str, program, *, write: bool = True, say=None) -> None:
        self.profile_name = profile.name
        self.controller = controller
        self.names = profile.retain.names
        self.write = write
        self.say = say or (lambda line: None)
        self.path = retain_path(profile, controller)
        self.kinds = retained_kinds(profile, program)
        self._ranges = self._range_maps(profile, controller)
        self.meaning = {name: {"kind": self.kinds[name],
                               "ranges": [_range_of(m) for m in self._ranges.get(name, ())]} for name in self.names}
        self.fingerprint = digest(self.meaning)
        if write:
            self._prepare_directory(profile)
        self._lock = threading.Lock()
        self._executor = None
        self._saved_generation = 0
        #: figures for the end of the run and --stats-json
        self.restored = 0
        self.writes = 0
        self.failures = 0

    @classmethod
    def for_run(cls, profile: Profile, controller: str, program, *, enabled: bool = True, write: bool = True,
                say=None) -> RetainStore | None:
        """The store of this run, or None (no ``retain``, ``--no-retain``, another controller: said in one line)."""
        say = say or (lambda line: None)
        retain = profile.retain
        if retain is None:
            return None
        if not applies(profile, controller):
            say(f"retain: nothing kept for controller {controller} "
                f"(retain.controllers: {', '.join(retain.controllers)})")
            return None
        if not enabled:
            say(f"retain: --no-retain: {retain_path(profile, controller)} is neither read nor written")
            return None
        return cls(profile, controller, program, write=write, say=say)

    # -- start-up -------------------------------------------------------------------------
    def _range_maps(self, profile: Profile, controller: str) -> dict[str, list[RegisterMap]]:
        """Each name's writable ``param:`` registers, each as a one-register map (the dashboard's own checks)."""
        maps: dict[str, list[RegisterMap]] = {}
        if profile.hmi is None:
            return maps
        for register in served_registers(profile.hmi.registers, controller):
            kind, _, target = register.source.partition(":")
            if kind == "param" and register.writable and target in self.kinds:
                maps.setdefault(target, []).append(RegisterMap((register,), where=f"{profile.path}: hmi.registers"))
        return maps

    def _prepare_directory(self, profile: Profile) -> None:
        directory = self.path.parent
        try:
            directory.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"{profile.path}: retain.file: expected a directory the run can write, found "
                              f"{directory} cannot be created: {exc.strerror or exc}") from None
        if not os.access(directory, os.W_OK | os.X_OK):
            raise ConfigError(f"{profile.path}: retain.file: expected a directory the run can write, found "
                              f"{directory} is not writable")

    def restore(self, program) -> dict[str, float]:
        """Read the file and set its values in ``program``, all or nothing; say one line.

        Returns
        -------
        The block states the executor hands to ``program.restore_state`` after
        ``program.start`` (empty when nothing was restored).
        """
        temp = temp_path(self.path)
        leftover = ""
        if temp.exists():
            try:
                temp.unlink()
                leftover = f"; removed {temp.name}, an incomplete write of an interrupted run"
            except OSError as exc:
                leftover = f"; could not remove {temp.name}: {exc.strerror or exc}"
        if not self.path.exists():
            self.say(f"retain: no {self.path} yet: starting from the profile's values{leftover}")
            return {}
        try:
            record = read_record(self.path)
            values = self._fit(record)
            states = self._apply(program, values)
        except RetainFileError as exc:
            self.say(f"retain: {self.path} not restored: it {exc}; starting from the profile's values, "
                     f"{self._put_aside()}{leftover}")
            return {}
        self.restored = len(values)
        written = record["written"].replace("T", " ").replace("Z", " UTC")
        changed = "" if record["fingerprint"] == self.fingerprint else "; ranges changed since, every value within them"
        self.say(f"retain: restored {len(values)} values from {self.path} (written {written}, cycle {record['cycle']}, "
                 f"{record['reason']}): " + ", ".join(f"{name}={value!r}" for name, value in values.items())
                 + changed + leftover)
        return states

    def _fit(self, record: dict) -> dict[str, float]:
        """The record's values in profile order, if it is this run's and fits today's names and ranges."""
        if record["profile"] != self.profile_name:
            raise RetainFileError(f"was written for profile {record['profile']!r}, not {self.profile_name!r}")
        if record["controller"] != self.controller:
            raise RetainFileError(f"was written for controller {record['controller']!r}, not {self.controller!r}")
        values, meaning = record["values"], record["meaning"]
        gone = [name for name in values if name not in self.kinds]
        if gone:
            raise RetainFileError(f"holds {', '.join(gone)}, no longer in retain.names")
        missing = [name for name in self.names if name not in values]
        if missing:
            raise RetainFileError(f"holds no value for {', '.join(missing)} (retained since it was written)")
        for name in self.names:
            kind = meaning.get(name, {}).get("kind") if isinstance(meaning.get(name), dict) else None
            if kind != self.kinds[name]:
                raise RetainFileError(f"holds {name} as a {kind}, the program has it as a {self.kinds[name]}")
            for checks in self._ranges.get(name, ()):
                register = checks.holding[0].config.name
                try:
                    checks.decode_values({register: float(values[name])})
                except WriteRefused as exc:
                    raise RetainFileError(f"no longer fits: {name}={values[name]!r} is refused by "
                                          f"hmi register {exc.reason}") from None
        return {name: float(values[name]) for name in self.names}

    def _apply(self, program, values: dict[str, float]) -> dict[str, float]:
        """Set the parameters and check the block states; on a refusal, set back all it changed."""
        parameters = {n: v for n, v in values.items() if self.kinds[n] == PARAMETER}
        states = {n: v for n, v in values.items() if self.kinds[n] == STATE}
        before, before_states = program.parameters(), program.retained_state()
        done: list[str] = []
        try:
            if states:
                program.restore_state(dict(states))
            for name, value in parameters.items():
                program.set_parameter(name, value)
                done.append(name)
        except (ConfigError, ValueError) as exc:
            for name in reversed(done):
                program.set_parameter(name, before[name])
            if states:
                program.restore_state({n: before_states[n] for n in states})
            raise RetainFileError(f"no longer fits: the program refuses it: {exc}") from None
        return states

    def _put_aside(self) -> str:
        """Rename the file ``FILE.bad-TIMESTAMP`` (never over an older one); what was done, for the line."""
        stamp = _utc(time.time(), compact=True)
        bad = self.path.with_name(f"{self.path.name}.bad-{stamp}")
        n = 1
        while bad.exists():
            n += 1
            bad = self.path.with_name(f"{self.path.name}.bad-{stamp}-{n}")
        try:
            os.replace(self.path, bad)
        except OSError as exc:
            return f"the file left in place (cannot rename it: {exc.strerror or exc})"
        return f"the file kept as {bad}"

    # -- writing, off the scan ------------------------------------------------------------
    def attach(self, executor) -> None:
        """Write at every online change ``executor``'s mailbox applies (called by the poster, off the scan)."""
        self._executor = executor
        if self.write:
            executor.mailbox.listeners.append(self.changed)

    def changed(self, request) -> None:
        """A mailbox listener: write the set after an applied change (the bridge's thread, never the scan's)."""
        executor = self._executor
        self.save(executor.program, request.cycle, "online change", executor.mailbox.applied)

    def save(self, program, cycle: int, reason: str, generation: int | None = None) -> None:
        """Read the retained set from ``program`` and write it; say one line.

        ``generation`` is the mailbox's count of applied groups the set
        includes: a write for a generation already written is skipped (two
        bridges reporting one state).  None (the stop) always writes.
        """
        if not self.write:
            return
        with self._lock:
            if generation is not None and generation <= self._saved_generation:
                return
            try:
                parameters = program.parameters()
                states = program.retained_state() if STATE in self.kinds.values() else {}
                values = {name: float((parameters if self.kinds[name] == PARAMETER else states)[name])
                          for name in self.names}
            except (KeyError, TypeError, ValueError) as exc:   # a program that dropped a name: never kill the bridge
                self.failures += 1
                self.say(f"retain: not written ({reason}, cycle {cycle}): the program's set cannot be read: "
                         f"{type(exc).__name__}: {exc}; {self.path} keeps the previous set")
                return
            bad = [f"{name}={value!r}" for name, value in values.items() if not math.isfinite(value)]
            if bad:
                self.failures += 1
                self.say(f"retain: not written ({reason}, cycle {cycle}): {', '.join(bad)} is not a finite "
                         f"number; {self.path} keeps the previous set")
                return
            record = {"format": FORMAT, "version": VERSION, "profile": self.profile_name,
                      "controller": self.controller, "written": _utc(time.time()), "cycle": int(cycle),
                      "reason": reason, "fingerprint": self.fingerprint, "meaning": self.meaning, "values": values}
            try:
                write_atomic(self.path, encode(record))
            except OSError as exc:
                self.failures += 1
                self.say(f"retain: not written ({reason}, cycle {cycle}): {self.path}: {exc.strerror or exc}; "
                         "it keeps the previous set")
                return
            if generation is not None:
                self._saved_generation = generation
            self.writes += 1
            self.say(f"retain: wrote {len(values)} values to {self.path} ({reason}, cycle {cycle})")

    def figures(self) -> dict:
        """The file, values restored at the start, writes and failed writes (``--stats-json``)."""
        return {"file": str(self.path), "restored": self.restored, "writes": self.writes, "failures": self.failures}


def _range_of(checks: RegisterMap) -> dict:
    """What a register allows, for the fingerprint."""
    c = checks.holding[0].config
    return {"register": c.name, "type": c.type, "unit": c.unit, "scale": c.scale, "offset": c.offset,
            "minimum": c.minimum, "maximum": c.maximum, "check": c.check}
