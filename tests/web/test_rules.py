"""The dashboard's pure parts: access rules off loopback, ``--web`` addresses, the scan's ring."""

from __future__ import annotations

import struct

import pytest

from rtctl.web.address import is_loopback, parse_web_address
from rtctl.web.feed import FeedRing
from rtctl.log.logsafe import printable
from rtctl.web.security import AccessPolicy
from rtctl.web.sessions import MAX_SESSIONS, SESSION_BURST, WRITER_IDLE, SessionRefused, SessionTable

PLANT_NET = "192.0.2.10"     # documentation address: nothing is sent, only rules evaluated
PAGE = "192.0.2.20"          # the operator's tablet
FLOOD = "192.0.2.66"


class Clock:
    """Monotonic seconds a test advances by hand."""

    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


def _write_headers(policy: AccessPolicy, host: str, **extra) -> dict:
    headers = {"host": host, "origin": f"http://{host}", "content-type": "application/json",
               "x-rtctl-session": policy.new_session(PAGE)}
    headers.update(extra)
    return headers


def test_off_loopback_without_a_token_is_read_only():
    policy = AccessPolicy(PLANT_NET, 8080)
    assert policy.mode == "read-only"
    status, reason = policy.write_check(_write_headers(policy, f"{PLANT_NET}:8080"), PAGE)
    assert status == 403 and "off loopback" in reason and "web.token" in reason
    assert policy.host_refusal(f"{PLANT_NET}:8080") is None            # reading is still allowed


def test_off_loopback_with_a_token_every_write_must_carry_it():
    policy = AccessPolicy(PLANT_NET, 8080, token="t0ken")
    host = f"{PLANT_NET}:8080"
    assert policy.mode == "token"
    assert policy.write_check(_write_headers(policy, host), PAGE)[0] == 401
    assert policy.write_check(_write_headers(policy, host, authorization="Bearer nope"), PAGE)[0] == 401
    assert policy.write_check(_write_headers(policy, host, authorization="Bearer t0ken"), PAGE) is None
    # the token does not lift the cross-origin rule
    status, reason = policy.write_check(_write_headers(policy, host, authorization="Bearer t0ken",
                                                       origin="http://evil.example"), PAGE)
    assert status == 403 and "cross-origin" in reason


def test_host_names_and_wildcards():
    loopback = AccessPolicy("127.0.0.1", 8080)
    assert loopback.host_refusal("localhost:8080") is None and loopback.host_refusal("[::1]:8080") is None
    assert loopback.host_refusal("127.0.0.1:9999") is not None              # another port
    assert "not a name" in loopback.host_refusal("rebound.example:8080")     # DNS rebinding
    assert AccessPolicy("127.0.0.1", 80).host_refusal("127.0.0.1") is None   # default port left out
    named = AccessPolicy("0.0.0.0", 8080, token="x", hosts=("rig-7.plant",))
    assert named.host_refusal("rig-7.plant:8080") is None and named.host_refusal("other:8080") is not None
    assert named.host_refusal("localhost:8080") is None                    # the machine's own browser


@pytest.mark.parametrize("bind", ["0.0.0.0", "::"])
def test_a_wildcard_bind_without_hosts_is_refused(bind):
    """S4: bound to every interface with no web.hosts, any Host (a rebinding page's) would be served."""
    with pytest.raises(ValueError, match=r"web.bind: .* expected web.hosts .* found none"):
        AccessPolicy(bind, 8080, token="x")


def test_control_characters_in_request_fields_are_escaped():
    """S1: an Origin carrying ESC sequences (or C1 controls, newlines, bidi overrides) is never written raw."""
    origin = "http://a\x1b]0;owned\x07\x1b[2J\x9b31m\r\nrtctl run: web: forged\u202e"
    reason = AccessPolicy("127.0.0.1", 8080).origin_refusal({"host": "127.0.0.1:8080", "origin": origin})
    assert all(c.isprintable() for c in reason)
    assert r"a\x1b]0;owned\x07\x1b[2J\x9b31m\r\nrtctl run: web: forged\u202e" in reason
    site = AccessPolicy("127.0.0.1", 8080).origin_refusal({"host": "h", "sec-fetch-site": "cross\x1b[8m"})
    assert site.endswith(r"(Sec-Fetch-Site: cross\x1b[8m)")
    assert printable("plain text, 1.5 rad") == "plain text, 1.5 rad"
    assert printable(printable(origin)) == printable(origin)      # each layer may apply it


def test_a_flood_of_sessions_never_evicts_a_writing_page():
    """S2: the table forgets the idle unauthenticated oldest first, and never a live writing page."""
    table = SessionTable(capacity=8, clock=Clock())
    writer = table.create(PAGE)
    table.wrote(writer)
    table.page_opened(writer)
    viewer = table.create(PAGE)
    table.page_opened(viewer)
    closed_tab = table.create(PAGE)
    for n in range(300):                        # from many addresses, so the rate limit does not stop it
        table.create(f"198.51.100.{n % 250}")
    assert table.valid(writer, PAGE) and table.valid(viewer, PAGE)
    assert not table.valid(closed_tab, PAGE) and len(table) == 8 and table.evicted == 295
    assert not table.valid(writer, FLOOD)       # bound to the address it was made for


def test_only_live_writing_pages_left_refuses_a_new_session():
    clock = Clock()
    table = SessionTable(capacity=3, clock=clock)
    writers = [table.create(PAGE) for _ in range(2)]
    for session in writers:
        table.wrote(session)
    viewer = table.create(PAGE)
    table.page_opened(viewer)
    newcomer = table.create(FLOOD)               # the live viewer that never wrote goes first
    assert not table.valid(viewer, PAGE) and table.valid(newcomer, FLOOD)
    table.wrote(newcomer)
    with pytest.raises(SessionRefused) as refused:
        table.create(FLOOD)
    assert refused.value.status == 503 and "live and writing" in refused.value.reason
    clock.now += WRITER_IDLE + 1                  # writers long idle, pages closed: they may go again
    assert table.valid(table.create(FLOOD), FLOOD)
    assert sum(table.valid(s, PAGE) for s in writers) == 1


def test_session_creation_is_rate_limited_per_address():
    clock = Clock()
    table = SessionTable(clock=clock)
    for _ in range(SESSION_BURST):
        table.create(FLOOD)
    with pytest.raises(SessionRefused) as refused:
        table.create(FLOOD)
    assert refused.value.status == 429 and FLOOD in refused.value.reason and refused.value.retry_after > 0
    assert table.valid(table.create(PAGE), PAGE)   # another address is not held up
    clock.now += 1.0
    assert table.valid(table.create(FLOOD), FLOOD)  # the bucket refills at the rate
    assert table.capacity == MAX_SESSIONS


@pytest.mark.parametrize("text, expected", [
    ("8080", (None, 8080)), ("0", (None, 0)), ("0.0.0.0:8080", ("0.0.0.0", 8080)),
    ("[::1]:8081", ("::1", 8081)), ("localhost:80", ("localhost", 80)),
])
def test_web_addresses(text, expected):
    assert parse_web_address(text) == expected


@pytest.mark.parametrize("text", ["", "http", "70000", "rig:8080", "[::1]8080", "1.2.3.4:"])
def test_bad_web_addresses(text):
    with pytest.raises(ValueError, match="expected"):
        parse_web_address(text)


def test_loopback():
    assert is_loopback("127.0.0.1") and is_loopback("127.4.5.6") and is_loopback("::1") and is_loopback("localhost")
    assert not is_loopback("0.0.0.0") and not is_loopback(PLANT_NET) and not is_loopback("rig")


def _rows(payload: bytes, width: int) -> list[tuple[float, ...]]:
    return list(struct.iter_unpack(f"{width}d", payload))


def _write(ring: FeedRing, n: int) -> None:
    """What the scan's on_cycle does: store by index, then advance the counter."""
    i = (ring.written & ring.mask) * ring.width
    ring.data[i] = n
    ring.data[i + 1] = 2.0 * n
    ring.written += 1


def test_the_ring_hands_over_every_row_in_order_across_the_wrap():
    ring = FeedRing(2, 8)
    taken = []
    for n in range(30):
        _write(ring, n)
        if n % 3 == 2:
            payload, rows = ring.take()
            taken += _rows(payload, 2)
            assert rows == len(payload) // 16
    assert [row[0] for row in taken] == list(range(30)) and ring.lost == 0


def test_a_reader_that_falls_behind_loses_the_oldest_rows_never_the_scan_its_time():
    ring = FeedRing(2, 8)
    for n in range(20):
        _write(ring, n)
    payload, rows = ring.take()
    # the newest capacity - 1 rows survive (the slot after them is the one the scan writes next)
    assert [row[0] for row in _rows(payload, 2)] == list(range(13, 20))
    assert ring.lost == 13
    assert ring.take() == (b"", 0)
