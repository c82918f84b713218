"""Who may read the dashboard and who may change anything through it.

The rules, checked in the web process before a request reaches the runtime:

* **Host** (DNS rebinding): every request must name the dashboard by an
  address it serves -- a loopback name when bound to loopback, else the bind
  address or one of ``web.hosts`` -- with the port it listens on.  A wildcard
  bind (``0.0.0.0``, ``::``) is reached by names nobody listed, so it needs
  ``web.hosts`` (:func:`wildcard_refusal`; the dashboard refuses to start
  without) and then serves those names and the loopback names.
* **Writes** (parameter changes, stop) are refused when ``web.read_only``, and
  when bound off loopback without a token: off loopback the page is read-only
  unless the profile names one.
* **Cross-site requests** (CSRF): a write must be ``application/json``, its
  ``Origin`` (when sent) must be the page's own ``http://HOST:PORT``, a
  ``Sec-Fetch-Site`` header (when sent) must say ``same-origin``, and it must
  carry a per-session token in the ``X-Rtctl-Session`` header, handed out by
  ``GET /api/session`` to pages of the same origin (bounded, bound to the
  client address, created at a bounded rate: :mod:`rtctl.web.sessions`) (the answer carries no CORS
  header, so a page of another origin cannot read it, and a custom header
  makes the browser ask first, which the server never allows).
* **Token**: when the profile names one, every write carries
  ``Authorization: Bearer TOKEN`` (compared in constant time).
"""

from __future__ import annotations

import hmac
from collections.abc import Mapping

from rtctl.web.address import LOOPBACK_NAMES, is_loopback, url_host
from rtctl.log.logsafe import printable
from rtctl.web.sessions import SessionTable

SESSION_HEADER = "x-rtctl-session"
WILDCARDS = ("0.0.0.0", "::", "[::]")


def wildcard_refusal(bind: str, hosts: tuple[str, ...]) -> str | None:
    """Why a dashboard bound to ``bind`` with these ``web.hosts`` may not start, or None."""
    if bind in WILDCARDS and not hosts:
        return (f"web.bind: {bind} (every interface) expected web.hosts to name the host names the page is "
                "reached by (a DNS-rebinding page names any other), found none")
    return None


class AccessPolicy:
    """The access rules of one dashboard.

    Parameters
    ----------
    bind, port
        Where it listens (the port actually bound).
    token
        The write token, or None.
    read_only
        Refuse every write.
    hosts
        Extra host names it may be reached by.
    """

    def __init__(self, bind: str, port: int, token: str | None = None, read_only: bool = False,
                 hosts: tuple[str, ...] = ()) -> None:
        self.bind = bind
        self.port = port
        self.token = token
        self.loopback = is_loopback(bind)
        self.read_only = read_only
        refusal = wildcard_refusal(bind, hosts)
        if refusal:
            raise ValueError(refusal)
        names = set(LOOPBACK_NAMES) if self.loopback or bind in WILDCARDS else {url_host(bind)}
        names.update(hosts)
        self.hosts = frozenset(names)
        self.sessions = SessionTable()

    @property
    def write_refusal(self) -> str | None:
        """Why this dashboard accepts no write at all, or None."""
        if self.read_only:
            return "the dashboard is read-only (web.read_only)"
        if not self.loopback and not self.token:
            return (f"the dashboard is read-only: it serves {self.bind}, off loopback, and the profile "
                    "names no web.token")
        return None

    @property
    def mode(self) -> str:
        """``read-only``, ``token`` (writes need the token) or ``open`` (loopback, no token)."""
        if self.write_refusal:
            return "read-only"
        return "token" if self.token else "open"

    def host_refusal(self, host: str | None) -> str | None:
        """Why a request with this ``Host`` header is refused, or None."""
        if not host:
            return "no Host header"
        if host.endswith("]") or ":" not in host:
            name, port = host, "80"           # a browser leaves out the default port
        else:
            name, _, port = host.rpartition(":")
        if not name or port != str(self.port):
            return f"Host {host!r} does not name this dashboard's port {self.port}"
        if name in self.hosts:
            return None
        return f"Host {host!r} is not a name of this dashboard ({', '.join(sorted(self.hosts))})"

    def origin_refusal(self, headers: Mapping[str, str]) -> str | None:
        """Why a request from another origin is refused (Origin, Sec-Fetch-Site), or None."""
        origin = headers.get("origin")
        own = f"http://{headers.get('host', '')}"
        if origin is not None and origin != own:
            return f"cross-origin request refused: Origin {printable(origin)} is not {printable(own)}"
        site = headers.get("sec-fetch-site")
        if site is not None and site not in ("same-origin", "none"):
            return f"cross-site request refused (Sec-Fetch-Site: {printable(site)})"
        return None

    def new_session(self, address: str) -> str:
        """A fresh per-session token for a page of this origin at client ``address``.

        Raises
        ------
        rtctl.web.sessions.SessionRefused
            When ``address`` asks too fast, or every session is a live writing page's.
        """
        return self.sessions.create(address)

    def write_check(self, headers: Mapping[str, str], address: str) -> tuple[int, str] | None:
        """Why a write from client ``address`` is refused, as ``(HTTP status, reason)``, or None.

        A write that passes every check makes its session a writing session
        (never forgotten while active: :mod:`rtctl.web.sessions`).
        """
        reason = self.write_refusal
        if reason:
            return 403, reason
        reason = self.host_refusal(headers.get("host")) or self.origin_refusal(headers)
        if reason:
            return 403, reason
        if headers.get("content-type", "").split(";")[0].strip() != "application/json":
            return 415, "a write must be application/json"
        session = headers.get(SESSION_HEADER, "")
        if not self.sessions.valid(session, address):
            return 403, "no valid session token (X-Rtctl-Session): reload the page"
        if self.token:
            scheme, _, given = headers.get("authorization", "").partition(" ")
            if scheme.lower() != "bearer" or not hmac.compare_digest(given.strip().encode(), self.token.encode()):
                return 401, "this dashboard needs its access token for writes"
        self.sessions.wrote(session)
        return None
