"""The dashboard's HTTP interface (Starlette): the page, its assets, an event stream, two writes.

==========================  ==========================================================
``GET /``                   the page (``static/index.html``); assets under ``/static``
``GET /api/session``        a per-session token, the access mode, signals, parameters
                            (429 when one address asks too fast)
``GET /api/history``        the trend history so far, the status, the latency figures
``GET /api/trend.csv``      the trend history as CSV (units in the header, the run id);
                            ``?from=T0&to=T1`` a window of scan time, s (finite, T0 <= T1)
``GET /api/events?session`` server-sent events: first the trend ``history``, then one
                            update per ``web.refresh`` (samples since the last as a binary
                            block, :mod:`~rtctl.web.frames`; status, latency, audit), ``end``;
                            a page refused a live slot gets one ``refused`` event saying why
``POST /api/params``        ``{"values": {NAME: value}}``: one checked change, applied at a
                            cycle boundary; 200 with the cycle, or the refusal and its reason
``POST /api/stop``          a normal stop (safe outputs)
``POST /api/ack``           ``{"id": N}``: an operator acknowledges alarm N (audited)
==========================  ==========================================================

Every request passes :class:`~rtctl.web.security.AccessPolicy`'s ``Host``
check, every ``/api`` request its ``Origin`` check and the check of its URL
query, every write all of its write rules and the check of its body
(:mod:`rtctl.web.inputs`: a malformed one is 400, 413 when too large, never
500).  Every answer is counted (:mod:`rtctl.web.answers`).  Responses carry a
content security policy that allows only this origin's scripts and no framing
(no stop button inside someone else's page).
"""

from __future__ import annotations

import json
import math
import re
from importlib.resources import files

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, PlainTextResponse, Response, StreamingResponse
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from rtctl.web.export import trend_csv
from rtctl.web.hub import Hub
from rtctl.web.inputs import BadRequest, kind, parse_object, query, quoted, read_body
from rtctl.web.security import AccessPolicy
from rtctl.web.sessions import SessionRefused

STATIC = files("rtctl.web") / "static"
_HEADERS = [
    (b"content-security-policy", b"default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
                                 b"img-src 'self' data:; connect-src 'self'; frame-ancestors 'none'; "
                                 b"base-uri 'none'; form-action 'none'"),
    (b"x-frame-options", b"DENY"),
    (b"x-content-type-options", b"nosniff"),
    (b"referrer-policy", b"no-referrer"),
    (b"cross-origin-resource-policy", b"same-origin"),
]


class _Guard:
    """ASGI middleware: the Host check for every request, Origin for ``/api``, security headers."""

    def __init__(self, app, policy: AccessPolicy, hub: Hub) -> None:
        self.app = app
        self.policy = policy
        self.hub = hub

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        reason = self.policy.host_refusal(headers.get("host"))
        if reason is None and scope["path"].startswith("/api/"):
            reason = self.policy.origin_refusal(headers)
        if reason is not None:
            if scope["method"] == "POST":
                self.hub.refuse(_client(scope), 403, reason)
            response = PlainTextResponse(reason + "\n", status_code=403)
            return await response(scope, receive, self._secured(send))
        await self.app(scope, receive, self._secured(send))

    def _secured(self, send):
        async def secured(message) -> None:
            if message["type"] == "http.response.start":
                self.hub.answers.answered(message["status"])
                message = dict(message, headers=list(message.get("headers", [])) + _HEADERS)
            await send(message)
        return secured


def _client(scope) -> str:
    client = scope.get("client")
    return f"{client[0]}:{client[1]}" if client else "?"


def _address(scope) -> str:
    client = scope.get("client")
    return client[0] if client else "?"


def _event_stream(messages, **headers) -> StreamingResponse:
    return StreamingResponse(messages, media_type="text/event-stream",
                             headers={"cache-control": "no-store", "x-accel-buffering": "no", **headers})


def build_app(hub: Hub, policy: AccessPolicy) -> Starlette:
    """The dashboard application of one run."""
    setup = hub.setup
    config = hub.config

    async def index(request: Request) -> Response:
        return FileResponse(str(STATIC / "index.html"), headers={"cache-control": "no-store"})

    @_refusing
    async def session(request: Request) -> Response:
        query(request, ())
        try:
            token = policy.new_session(_address(request.scope))
        except SessionRefused as refused:
            return JSONResponse({"refused": refused.reason, "status": refused.status}, status_code=refused.status,
                                headers={"retry-after": str(max(1, round(refused.retry_after))),
                                         "cache-control": "no-store"})
        return JSONResponse({
            "session": token, "run": hub.run, "linger": config.linger, "mode": policy.mode, "write_refusal": policy.write_refusal,
            "profile": setup["profile"], "controller": setup["controller"], "summary": setup["summary"],
            "period": setup["period"], "signals": hub.signals, "params": setup["params"],
            "outputs": setup["outputs"], "refresh": config.refresh, "history": config.history,
        }, headers={"cache-control": "no-store"})

    @_refusing
    async def history(request: Request) -> Response:
        query(request, ())
        return JSONResponse(hub.snapshot(), headers={"cache-control": "no-store"})

    @_refusing
    async def trend(request: Request) -> Response:
        given = query(request, ("from", "to"))
        window = None
        if given:
            window = (_seconds(given, "from", -math.inf), _seconds(given, "to", math.inf))
            if window[0] > window[1]:
                raise BadRequest(400, f"?from={window[0]:g} is after ?to={window[1]:g}: expected T0 <= T1, "
                                      "s of scan time")
        text = trend_csv(list(hub.history), hub.signals, hub.run, setup, window, 1.0 / (setup["period"] * hub.stride))
        stem = re.sub(r"[^A-Za-z0-9._-]", "_", f"rtctl-{setup['profile']}-{hub.run}")
        name = f"{stem}{'' if window is None else '-window'}.csv"
        return Response(text, media_type="text/csv; charset=utf-8",
                        headers={"cache-control": "no-store", "content-disposition": f'attachment; filename="{name}"'})

    @_refusing
    async def events(request: Request) -> Response:
        session, address = query(request, ("session",)).get("session", ""), _address(request.scope)
        if not policy.sessions.valid(session, address):
            reason = "no valid session (?session=): reload the page"
        else:
            reason = hub.slot_refusal(session, address)
        if reason is not None:
            # a browser's EventSource cannot read the body of an error status: say it as an event, and
            # ask it not to come back for a minute (the page closes the stream on reading it)
            hub.answers.stream_refused()
            refusal = json.dumps({"type": "refused", "run": hub.run, "reason": reason})
            return _event_stream(iter([f"retry: 60000\ndata: {refusal}\n\n"]))
        subscriber = hub.subscribe(session, address)
        policy.sessions.page_opened(session)

        async def stream():
            try:
                yield "retry: 1000\n\n"
                while True:
                    # one write per wake-up, however many updates queued while the page was slow
                    batch = await subscriber.batch()
                    ended = None in batch
                    yield "".join(f"data: {message}\n\n" for message in batch if message is not None)
                    if ended:
                        return
            finally:
                hub.unsubscribe(subscriber)
                policy.sessions.page_closed(session)

        return _event_stream(stream())

    def write(what: str, keys: tuple[str, ...], empty_ok: bool = False):
        """A write endpoint: the write rules, no query, a body of ``keys``; a bad one audited as ``what``.

        The handler takes the body and the client and answers (HTTP status, JSON body), or raises BadRequest.
        """
        def endpoint(handler):
            async def answer(request: Request) -> Response:
                client = _client(request.scope)
                verdict = policy.write_check({k.lower(): v for k, v in request.headers.items()},
                                             _address(request.scope))
                if verdict is not None:
                    status, result = hub.refuse(client, *verdict)
                    return JSONResponse(result, status_code=status)
                try:
                    query(request, ())
                    status, result = await handler(parse_object(await read_body(request), keys, empty_ok), client)
                except BadRequest as bad:
                    status, result = hub.refuse(client, bad.status, bad.reason, what)
                return JSONResponse(result, status_code=status)
            return answer
        return endpoint

    @write("write", ("values",))
    async def params(body: dict, client: str) -> tuple[int, dict]:
        values = body.get("values")
        if not isinstance(values, dict) or not values:
            found = kind(values) if "values" in body else 'no "values"'
            raise BadRequest(400, f'expected {{"values": {{"NAME": number, ...}}}}, found {found}')
        for name, value in values.items():
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                raise BadRequest(400, f"values: {quoted(name)}: expected a number, found {kind(value)}")
        return await hub.change(values, client)

    @write("write", (), empty_ok=True)
    async def stop(body: dict, client: str) -> tuple[int, dict]:
        return await hub.stop(client)

    @write("acknowledge", ("id",))
    async def ack(body: dict, client: str) -> tuple[int, dict]:
        event_id = body.get("id")
        if not isinstance(event_id, int) or isinstance(event_id, bool):
            found = kind(event_id) if "id" in body else "no id"
            raise BadRequest(400, f'expected {{"id": ALARM}} (an integer), found {found}')
        return hub.acknowledge(event_id, client)

    app = Starlette(routes=[
        Route("/", index),
        Route("/api/session", session),
        Route("/api/history", history),
        Route("/api/trend.csv", trend),
        Route("/api/events", events),
        Route("/api/params", params, methods=["POST"]),
        Route("/api/stop", stop, methods=["POST"]),
        Route("/api/ack", ack, methods=["POST"]),
        Mount("/static", StaticFiles(directory=str(STATIC)), name="static"),
    ])
    return _Guard(app, policy, hub)


def _refusing(handler):
    """A read endpoint that answers a BadRequest it raises as the refusal ``{"refused", "status"}``."""
    async def answer(request: Request) -> Response:
        try:
            return await handler(request)
        except BadRequest as bad:
            return JSONResponse({"refused": bad.reason, "status": bad.status}, status_code=bad.status)
    return answer


def _seconds(given: dict[str, str], key: str, default: float) -> float:
    """``?KEY=`` of a query as a finite number of seconds, or ``default`` when not given."""
    text = given.get(key)
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise BadRequest(400, f"?{key}={quoted(text)}: expected seconds of scan time, a finite number")
    return value
