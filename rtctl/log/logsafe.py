"""Request fields made safe for a terminal and a log file before they are written.

A header, a parameter name or a reason quoting either comes from whoever sent
the request.  Written raw, an ``ESC [`` sequence in an ``Origin`` header
redraws the operator's terminal (moves the cursor, hides lines, retitles the
window), a newline forges a log line, and a bidi override turns the text
round.  :func:`printable` writes every character that is not printable as an
escape (``\\x1b``, ``\\u202e``, ``\\n``).  Its answer is printable, so applying
it again changes nothing: the reason made from a header and the line that
writes it may both apply it.
"""

from __future__ import annotations


_NAMED = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def _escape(character: str) -> str:
    named = _NAMED.get(character)
    if named is not None:
        return named
    code = ord(character)
    if code < 0x100:
        return f"\\x{code:02x}"
    return f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}"


def printable(text: str) -> str:
    """``text`` with every control, format and separator character (but the space) escaped.

    Headers are decoded as latin-1, so a byte 0x80-0x9f arrives as a C1
    control character (0x9b is a one-byte CSI to some terminals): escaped too.
    """
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else _escape(c) for c in text)
