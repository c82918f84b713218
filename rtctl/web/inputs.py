"""What a request to the dashboard may carry: a write's JSON body and a URL query, checked.

Each malformed request is a :class:`BadRequest` (an HTTP status and a
reason naming what is wrong and where), which the app answers as its refusal
``{"refused": REASON, "status": STATUS}`` -- never a 500.

A write's body (``POST /api/params``, ``/api/ack``, ``/api/stop``):

* at most :data:`MAX_BODY` bytes (413 past it; reading stops there);
* UTF-8 (400), JSON (400, with the parser's line and column), nested at most
  :data:`MAX_DEPTH` levels (400, checked before parsing: no recursion limit is
  ever reached);
* numbers a float64 holds: integers of at most :data:`MAX_INTEGER` in
  magnitude (2**53, exact as a float64), decimals that stay finite (``1e400``
  overflows); ``NaN``, ``Infinity`` and ``-Infinity`` are not JSON (400);
* an object whose keys appear once each (a second ``"gain"`` is refused, not
  taken) and are the endpoint's own.

A URL query (every ``/api`` path): each key the endpoint's own, at most
once, with a value (``?k=``, ``?k`` and ``?k=a&k=b`` are 400 naming ``k``).
"""

from __future__ import annotations

import json
import math
import re

from starlette.requests import Request

from rtctl.log.logsafe import printable

#: longest request body accepted for a write, bytes (a group of a dozen parameters is < 1 KiB)
MAX_BODY = 4096
#: deepest nesting of objects and arrays in a write's body (the shapes taken are 2 deep)
MAX_DEPTH = 8
#: largest integer magnitude in a body: every integer up to it is exact as a float64
MAX_INTEGER = 2 ** 53
_MAX_DIGITS = len(str(MAX_INTEGER))
#: a JSON string (its escapes included), skipped when the nesting is counted
_STRING = re.compile(r'"(?:[^"\\]|\\.)*"', re.DOTALL)
_BRACKETS = re.compile(r"[\[\]{}]")
#: longest request text quoted in a reason, characters
_QUOTED = 40


class BadRequest(Exception):
    """A request the dashboard refuses before it reaches the runtime: ``status`` (HTTP) and ``reason``."""

    def __init__(self, status: int, reason: str) -> None:
        super().__init__(reason)
        self.status = status
        self.reason = reason


def quoted(text: str) -> str:
    """``text`` as a reason quotes it: repr, escaped for a terminal, cut at :data:`_QUOTED` characters."""
    shown = repr(text if len(text) <= _QUOTED else text[:_QUOTED])
    return printable(shown if len(text) <= _QUOTED else f"{shown}... ({len(text)} characters)")


def kind(value) -> str:
    """The JSON name of ``value``'s type, for a reason (``a string``, ``an array``, ``true``)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    return {str: "a string", list: "an array", dict: "an object"}.get(type(value), "a number")


async def read_body(request: Request) -> bytes:
    """The request's body, at most :data:`MAX_BODY` bytes; BadRequest 413 past it."""
    body = b""
    async for chunk in request.stream():
        body += chunk
        if len(body) > MAX_BODY:
            raise BadRequest(413, f"body over {MAX_BODY} bytes: a write takes at most {MAX_BODY} bytes")
    return body


def parse_object(body: bytes, keys: tuple[str, ...], empty_ok: bool = False) -> dict:
    """``body`` as a JSON object with no key but ``keys``; an empty body is ``{}`` when ``empty_ok``."""
    if not body.strip():
        if empty_ok:
            return {}
        raise BadRequest(400, "empty body: expected a JSON object")
    try:
        text = body.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise BadRequest(400, f"body is not UTF-8: byte 0x{body[exc.start]:02x} at offset {exc.start}") from None
    deepest = _depth(text)
    if deepest > MAX_DEPTH:
        raise BadRequest(400, f"body nested {deepest} levels deep: a write takes at most {MAX_DEPTH}")
    try:
        data = json.loads(text, parse_int=_integer, parse_float=_decimal, parse_constant=_constant,
                          object_pairs_hook=_unique)
    except json.JSONDecodeError as exc:
        raise BadRequest(400, f"body is not JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    if not isinstance(data, dict):
        raise BadRequest(400, f"expected a JSON object, found {kind(data)}")
    unknown = [key for key in data if key not in keys]
    if unknown:
        taken = ", ".join(f'"{key}"' for key in keys) or "none"
        raise BadRequest(400, f"unknown key {quoted(unknown[0])} in the body: this write takes {taken}")
    return data


def query(request: Request, keys: tuple[str, ...]) -> dict[str, str]:
    """The request's URL query as ``{key: value}``: only ``keys``, each at most once, none empty."""
    found: dict[str, str] = {}
    for key, value in request.query_params.multi_items():
        if key not in keys:
            taken = ", ".join(f"?{k}=" for k in keys) or "no query"
            raise BadRequest(400, f"unknown query key {quoted(key)}: {request.url.path} takes {taken}")
        if key in found:
            raise BadRequest(400, f"query key {quoted(key)} given twice: give it once")
        if not value:
            raise BadRequest(400, f"query key {quoted(key)} has no value")
        found[key] = value
    return found


def _depth(text: str) -> int:
    """The deepest nesting of arrays and objects in JSON ``text`` (strings skipped)."""
    depth = deepest = 0
    for bracket in _BRACKETS.findall(_STRING.sub("", text)):
        depth += 1 if bracket in "[{" else -1
        deepest = max(deepest, depth)
    return deepest


def _integer(text: str) -> int:
    digits = text.lstrip("-")
    if len(digits) > _MAX_DIGITS or abs(int(text)) > MAX_INTEGER:
        raise BadRequest(400, f"integer {quoted(text)} in the body: beyond ±2**53 a float64 does not hold it "
                              "exactly")
    return int(text)


def _decimal(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise BadRequest(400, f"number {quoted(text)} in the body overflows a float64")
    return value


def _constant(text: str):
    raise BadRequest(400, f"{text} in the body is not JSON: a value must be a finite number")


def _unique(pairs: list[tuple[str, object]]) -> dict:
    data: dict = {}
    for key, value in pairs:
        if key in data:
            raise BadRequest(400, f"key {quoted(key)} given twice in one object: give it once")
        data[key] = value
    return data
