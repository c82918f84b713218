"""The dashboard's HTTP interface (Starlette): the page, its assets, an event stream, two writes.

==========================  ==========================================================
``GET /``                   the page (``static/index.html``); assets under ``/static``
``GET /api/session``        a per-session token, the access mode, signals, parameters
                            (429 when one address asks too fast)
``GET /api/history``        the trend history so far, the status, the latency figures
``GET /api/trend.csv``      the trend history as CSV (units in the header, the run id);
                            ``?from=T0&to=T1`` a window of scan time, s
``GET /api/events?session`` server-sent events: one update per ``web.refresh`` (samples
                            since the last, status, latency, audit), ``end`` at the stop;
                            a page refused a live slot gets one ``refused`` event saying why
``POST /api/params``        ``{"values": {NAME: value}}``: one checked change, applied at a
                            cycle boundary; 200 with the cycle, or the refusal and its reason
``POST /api/stop``          a normal stop (safe outputs)
``POST /api/ack``           ``{"id": N}``: an operator acknowledges alarm N (audited)
==========================  ==========================================================

Every request passes :class:`~rtctl.web.security.AccessPolicy`'s ``Host``
check, every ``/api`` request its ``Origin`` check, every write all of its
write rules.  Responses carry a content security policy that allows only this
origin's scripts and no framing (no stop button inside someone else's page).
"""

from __future__ import annotations

import json
import re
from importlib.resources import files

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, PlainTextResponse, Response, StreamingResponse
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from rtctl.web.export import trend_csv
from rtctl.web.hub import Hub
from rtctl.web.security import AccessPolicy
from rtctl.web.sessions import SessionRefused

STATIC = files("rtctl.web") / "static"
#: longest request body accepted for a write, bytes
MAX_BODY = 4096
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

    @staticmethod
    def _secured(send):
        async def secured(message) -> None:
            if message["type"] == "http.response.start":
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

    async def session(request: Request) -> Response:
        try:
            token = policy.new_session(_address(request.scope))
        except SessionRefused as refused:
            return JSONResponse({"refused": refused.reason, "status": refused.status}, status_code=refused.status,
                                headers={"retry-after": str(max(1, round(refused.retry_after))),
                                         "cache-control": "no-store"})
        return JSONResponse({
            "session": token, "run": hub.run, "linger": config.linger, "mode": policy.mode, "write_refusal": policy.write_refusal,
            "profile": setup["profile"], "controller": setup["controller"], "summary": setup["summary"],
            "period": setup["period"], "signals": setup["signals"], "params": setup["params"],
            "outputs": setup["outputs"], "refresh": config.refresh, "history": config.history,
        }, headers={"cache-control": "no-store"})

    async def history(request: Request) -> Response:
        return JSONResponse(hub.snapshot(), headers={"cache-control": "no-store"})

    async def trend(request: Request) -> Response:
        window = None
        if "from" in request.query_params or "to" in request.query_params:
            try:
                window = (float(request.query_params.get("from", "-inf")),
                          float(request.query_params.get("to", "inf")))
            except ValueError:
                return PlainTextResponse("expected ?from=T0&to=T1 in seconds of scan time\n", status_code=400)
        text = trend_csv(list(hub.history), hub.signals, hub.run, setup, window, 1.0 / (setup["period"] * hub.stride))
        stem = re.sub(r"[^A-Za-z0-9._-]", "_", f"rtctl-{setup['profile']}-{hub.run}")
        name = f"{stem}{'' if window is None else '-window'}.csv"
        return Response(text, media_type="text/csv; charset=utf-8",
                        headers={"cache-control": "no-store", "content-disposition": f'attachment; filename="{name}"'})

    async def events(request: Request) -> Response:
        session, address = request.query_params.get("session", ""), _address(request.scope)
        if not policy.sessions.valid(session, address):
            reason = "no valid session (?session=): reload the page"
        else:
            reason = hub.slot_refusal(session, address)
        if reason is not None:
            # a browser's EventSource cannot read the body of an error status: say it as an event, and
            # ask it not to come back for a minute (the page closes the stream on reading it)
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

    async def params(request: Request) -> Response:
        refused, body = await _write_body(request)
        if refused is not None:
            return refused
        values = body.get("values") if isinstance(body, dict) else None
        if not isinstance(values, dict) or not values or not all(
                isinstance(k, str) and isinstance(v, (int, float)) and not isinstance(v, bool)
                for k, v in values.items()):
            status, result = hub.refuse(_client(request.scope), 400,
                                        'expected {"values": {"NAME": number, ...}}')
            return JSONResponse(result, status_code=status)
        status, result = await hub.change(values, _client(request.scope))
        return JSONResponse(result, status_code=status)

    async def stop(request: Request) -> Response:
        refused = await _write_refused(request)
        if refused is not None:
            return refused
        status, result = await hub.stop(_client(request.scope))
        return JSONResponse(result, status_code=status)

    async def ack(request: Request) -> Response:
        refused, body = await _write_body(request)
        if refused is not None:
            return refused
        event_id = body.get("id") if isinstance(body, dict) else None
        if not isinstance(event_id, int) or isinstance(event_id, bool):
            status, result = hub.refuse(_client(request.scope), 400, 'expected {"id": ALARM}', "acknowledge")
            return JSONResponse(result, status_code=status)
        status, result = hub.acknowledge(event_id, _client(request.scope))
        return JSONResponse(result, status_code=status)

    async def _write_body(request: Request) -> tuple[Response | None, object]:
        """(the refusal, None) when the write rules refuse it, else (None, its JSON body or None)."""
        refused = await _write_refused(request)
        return (refused, None) if refused is not None else (None, await _json_body(request))

    async def _write_refused(request: Request) -> Response | None:
        verdict = policy.write_check({k.lower(): v for k, v in request.headers.items()}, _address(request.scope))
        if verdict is None:
            return None
        status, result = hub.refuse(_client(request.scope), *verdict)
        return JSONResponse(result, status_code=status)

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


async def _json_body(request: Request):
    body = b""
    async for chunk in request.stream():
        body += chunk
        if len(body) > MAX_BODY:
            return None
    try:
        return json.loads(body)
    except ValueError:
        return None
