"""A socketcand client (raw mode) that reads the daemon's stream as a stream.

python-can's ``socketcand`` interface compares each handshake reply with one
``recv`` byte for byte: a CAN frame that arrives in the same TCP segment as
``< ok >`` (a busy bus starts streaming the moment raw mode is on) makes it
raise, and a refused bus name comes out as a ``CanError`` naming the raw
reply.  This client cuts the stream into ``< ... >`` messages first, so the
handshake takes the first message and whatever follows stays queued as
frames; a refusal is :class:`SocketcandRefused` with the daemon's words.

Protocol (socketcand's README, raw mode)::

    daemon: < hi >             client: < open BUS >
    daemon: < ok >             client: < rawmode >
    daemon: < ok >             (frames from now on)
    client: < send ID DLC B0 .. >
    daemon: < frame ID SECONDS.MICROS DATAHEX >
    client: < echo >           daemon: < echo >     (liveness)
    daemon: < error TEXT >     (a request it refused)

Frame text is converted with python-can's own helpers, so frames read the
same as through its interface.
"""

from __future__ import annotations

import select
import socket
from collections import deque

import can
from can.interfaces.socketcand.socketcand import (convert_ascii_message_to_can_message,
                                                  convert_can_message_to_ascii_message)

#: longest ``< ... >`` message kept while waiting for its end (socketcand's frames are < 60 chars)
MAX_MESSAGE = 200


class SocketcandRefused(can.CanError):
    """The daemon answered the handshake with something else than what was asked (its words in the message)."""


class SocketcandBus(can.BusABC):
    """A CAN bus served by socketcand at ``host:port``, bus name ``channel``.

    Parameters
    ----------
    channel
        The bus name on the daemon (its ``-i`` interfaces, e.g. ``can0``).
    host, port
        The daemon's address.
    timeout
        s for the connect and for each handshake reply.
    """

    def __init__(self, channel: str, host: str, port: int, timeout: float = 2.0, **kwargs) -> None:
        self._socket = socket.create_connection((host, port), timeout=timeout)
        self._socket.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._text = ""
        self._messages: deque[str] = deque()
        self.channel_info = f"socketcand on {channel}@{host}:{port}"
        try:
            self._expect("< hi >", "the greeting", timeout)
            self._say(f"< open {channel} >")
            self._expect("< ok >", f"< open {channel} >", timeout)
            self._say("< rawmode >")
            self._expect("< ok >", "< rawmode >", timeout)
        except BaseException:
            self._socket.close()
            raise
        self._socket.settimeout(None)   # blocking; reads only after select says readable
        super().__init__(channel=channel, **kwargs)

    # -- the stream ----------------------------------------------------------------
    def _say(self, text: str) -> None:
        self._socket.sendall(text.encode("ascii"))

    def _fill(self, timeout: float | None) -> bool:
        """Read what the daemon sent (waiting up to ``timeout`` s) into whole messages; False when nothing came."""
        if not select.select((self._socket,), (), (), timeout)[0]:
            return False
        data = self._socket.recv(4096)
        if not data:
            raise can.CanError(f"{self.channel_info}: the daemon closed the connection")
        text = self._text + data.decode("ascii", "replace")
        while (end := text.find(">")) >= 0:
            start = text.rfind("<", 0, end)
            if start >= 0:
                self._messages.append(text[start:end + 1])
            text = text[end + 1:]
        self._text = text if len(text) <= MAX_MESSAGE else ""
        return True

    def _expect(self, wanted: str, asked: str, timeout: float) -> None:
        while not self._messages:
            if not self._fill(timeout):
                raise SocketcandRefused(f"no answer to {asked} within {timeout:g} s")
        got = self._messages.popleft()
        if " ".join(got.split()) != wanted:
            raise SocketcandRefused(f"the daemon answered {asked} with {got!r}")

    # -- BusABC ----------------------------------------------------------------------
    def _recv_internal(self, timeout: float | None):
        messages = self._messages
        while True:
            while messages:
                text = messages.popleft()
                if text.startswith("< frame "):
                    message = convert_ascii_message_to_can_message(text)
                    if message is not None:
                        message.channel = self.channel_info
                        return message, False
            try:
                if not self._fill(timeout):
                    return None, False
            except OSError as error:
                raise can.CanError(f"{self.channel_info}: {error}") from error
            timeout = 0.0   # what came in is parsed; do not wait again for this call

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        try:
            self._say(convert_can_message_to_ascii_message(msg))
        except OSError as error:
            raise can.CanError(f"{self.channel_info}: {error}") from error

    def shutdown(self) -> None:
        super().shutdown()
        self._socket.close()
