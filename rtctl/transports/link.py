"""What the field links (Modbus, CAN, serial) share: URL parsing, link settings, I/O budget.

A link URL selects the transport by its scheme and says where the device is::

    modbus-tcp://127.0.0.1:5020
    modbus-rtu:///dev/ttyUSB0?baud=115200
    can://socketcand/127.0.0.1:29536/can0      can://socketcan/can0      can://virtual/bus0
    serial:///dev/ttyACM0?baud=115200

Query parameters override fields of the link's ``io.links.<name>`` section.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any
from urllib.parse import parse_qsl, urlsplit

from rtctl.errors import ConfigError
from rtctl.profile.record import record
from rtctl.transports.base import Transport

#: s a link's close waits for the device to acknowledge the safe outputs and the disable, retrying,
#: before the disable is reported unconfirmed (``Transport.shutdown``)
DISABLE_TIME = 1.0


@record
class LinkUrl:
    scheme: str
    host: str
    port: int | None
    path: str
    query: dict[str, str]


def parse_url(url: str, scheme: str) -> LinkUrl:
    """Split ``url``; a bare ``scheme`` (the backend name alone) gives empty parts.

    Refused, one line each: a malformed URL (``modbus-tcp://[::1``), nothing
    after ``://``, a port without a host, and a port outside 1-65535 (port 0
    is refused rather than left to a default).
    """
    if url == scheme:
        return LinkUrl(scheme, "", None, "", {})
    try:
        parts = urlsplit(url)
    except ValueError as exc:
        raise ConfigError(f"io URL {url!r}: malformed ({exc})") from None
    if parts.scheme != scheme:
        raise ConfigError(f"io URL {url!r}: expected scheme {scheme!r}, found {parts.scheme!r}")
    if not parts.netloc and not parts.path:
        raise ConfigError(f"io URL {url!r}: expected a host or a device after '{scheme}://'")
    try:
        port = parts.port
    except ValueError:
        port_text = parts.netloc.rpartition(":")[2]
        if port_text.isdigit():
            raise ConfigError(f"io URL {url!r}: port must be 1-65535, found {port_text}") from None
        raise ConfigError(f"io URL {url!r}: port must be a number 1-65535, found {port_text!r}") from None
    if port is not None and not 1 <= port <= 65535:
        raise ConfigError(f"io URL {url!r}: port must be 1-65535, found {port}")
    if parts.netloc and not parts.hostname:
        raise ConfigError(f"io URL {url!r}: expected a host before the port")
    return LinkUrl(scheme, parts.hostname or "", port, parts.path, dict(parse_qsl(parts.query)))


def link_params(profile: Any, name: str, params_type: type, query: dict[str, str]) -> Any:
    """The ``io.links.<name>`` section (defaults when absent), with URL query overrides applied.

    Each query value is checked like the profile field it overrides (type,
    unit, range, finite), so ``?baud=0`` is refused as the profile would refuse it.
    """
    from rtctl.profile.loader import convert_field

    links = profile.io.links or {}
    params = links.get(name)
    if params is None:
        try:
            params = params_type()
        except TypeError:
            raise ConfigError(f"{profile.path}: io.links.{name} is required for the {name} transport "
                              f"(register map / PDO mapping)") from None
    if isinstance(params, dict):
        params = params_type(**params)
    overrides = {}
    fields = {f.name: f for f in dataclasses.fields(params_type)}
    for key, text in query.items():
        if key not in fields:
            raise ConfigError(f"io URL: unknown parameter {key!r} for {name}; known: {', '.join(fields)}")
        overrides[key] = convert_field(params_type, key, text, where=f"io URL ?{key}=")
    return dataclasses.replace(params, **overrides) if overrides else params


def io_timeout(period: float, budget: float) -> float:
    """Longest time (s) one scan may wait on the link: ``budget`` x ``period``."""
    if not 0.0 < budget <= 1.0 or not math.isfinite(period):
        raise ConfigError(f"io_budget must be in (0, 1], got {budget}")
    return budget * period


class StaleCounter:
    """Flags a device value (sample counter, heartbeat) that stops advancing.

    ``update(value)`` returns True once the value has not changed for
    ``cycles`` consecutive calls.
    """

    __slots__ = ("cycles", "_last", "_same")

    def __init__(self, cycles: int) -> None:
        self.cycles = cycles
        self._last: float | None = None
        self._same = 0

    def update(self, value: float) -> bool:
        if value == self._last:
            self._same += 1
        else:
            self._last = value
            self._same = 0
        return self._same >= self.cycles

    def reset(self) -> None:
        self._last = None
        self._same = 0


class FieldTransport(Transport):
    """A transport to a device over a link that can drop: reconnecting keeps it open.

    While the link is down after a failed reconnect the transport stays open
    and its reads report ``DISCONNECTED`` (the base class would report
    ``NOT_OPEN``, which names the runtime's state, not the link's).
    """

    #: True while :meth:`reconnect` closes the broken link: ``_close`` then does not wait for the
    #: device to confirm a disable (that wait, up to :data:`DISABLE_TIME`, is for the final close)
    reconnecting = False

    def reconnect(self) -> bool:
        """Try once to re-establish the link; True when it is up again.  Never raises."""
        if not self.is_open:
            return False
        try:
            self.reconnecting = True
            try:
                self._close()
            finally:
                self.reconnecting = False
            self._open()
        except OSError:
            return False
        return True
