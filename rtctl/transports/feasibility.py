"""Timing feasibility: can a link carry one scan's I/O within its budget?

Each link states the time one scan's exchange needs, from its baud rate and
frame sizes (Modbus RTU, CAN, serial) or from a measured figure (Modbus TCP,
where the time is software, not bits).  :func:`check` rejects a profile whose
I/O budget (a fraction of ``scan.period``) is shorter, with the arithmetic in
the message, e.g.::

    modbus-rtu cannot carry a 1 ms scan: FC23 request 21 B + reply 17 B = 38 chars x 11 bit /
    115200 bit/s = 3.628 ms, + 2 silent intervals x 1.75 ms, + slave delay 1 x 0.5 ms = 7.628 ms
    > I/O budget 0.8 x 1 ms = 0.8 ms; a scan.period of at least 9.536 ms fits

All times are in seconds.
"""

from __future__ import annotations

from collections.abc import Sequence

from rtctl.errors import InfeasibleError
from rtctl.profile.record import record


@record
class Estimate:
    """Time one scan's exchange needs on a link, and how it was worked out."""

    seconds: float
    arithmetic: str


def _ms(seconds: float) -> str:
    return f"{seconds * 1e3:.4g} ms"


def modbus_rtu_silent_interval(baudrate: float, bits_per_char: int) -> float:
    """The 3.5-character silent interval; fixed at 1.75 ms above 19200 baud (Modbus serial line spec)."""
    return 1.75e-3 if baudrate > 19200 else 3.5 * bits_per_char / baudrate


def modbus_rtu(baudrate: float, bits_per_char: int, read_registers: int, write_registers: int,
               combined: bool, response_delay: float) -> Estimate:
    """One scan over Modbus RTU: FC23, or FC3 read then FC16 write.

    Frame sizes (bytes, address and CRC included): FC23 request 13 + 2 n_write,
    reply 5 + 2 n_read; FC3 request 8, reply 5 + 2 n_read; FC16 request
    9 + 2 n_write, reply 8.  Each frame is followed by a silent interval and
    each request by the slave's ``response_delay``.
    """
    if combined:
        frames = [("FC23 request", 13 + 2 * write_registers), ("reply", 5 + 2 * read_registers)]
    else:
        frames = [("FC3 request", 8), ("reply", 5 + 2 * read_registers),
                  ("FC16 request", 9 + 2 * write_registers), ("reply", 8)]
    chars = sum(size for _, size in frames)
    transactions = len(frames) // 2
    gap = modbus_rtu_silent_interval(baudrate, bits_per_char)
    bytes_time = chars * bits_per_char / baudrate
    total = bytes_time + len(frames) * gap + transactions * response_delay
    sizes = " + ".join(f"{name} {size} B" for name, size in frames)
    text = (f"{sizes} = {chars} chars x {bits_per_char} bit / {baudrate:g} bit/s = {_ms(bytes_time)}, "
            f"+ {len(frames)} silent intervals x {_ms(gap)}, + slave delay {transactions} x "
            f"{_ms(response_delay)} = {_ms(total)}")
    return Estimate(total, text)


def modbus_tcp(measured: float, combined: bool) -> Estimate:
    """One scan over Modbus TCP from a measured transaction time (p99, s)."""
    transactions = 1 if combined else 2
    total = transactions * measured
    kind = "one FC23 transaction" if combined else "FC3 + FC16 transactions"
    return Estimate(total, f"{kind}: {transactions} x measured {_ms(measured)} = {_ms(total)}")


def can_frame_bits(data_bytes: int, extended: bool = False) -> int:
    """Worst-case bits of one classical CAN data frame with bit stuffing, interframe space included.

    11-bit id: 44 + 8 n bits of frame, of which 34 + 8 n are stuffable (one stuff
    bit per 4 in the worst case), + 3 bits interframe space.
    """
    fixed, stuffable = (64, 54) if extended else (44, 34)
    return fixed + 8 * data_bytes + (stuffable + 8 * data_bytes - 1) // 4 + 3


def can(bitrate: float, frame_data_bytes: Sequence[int], host_latency: float) -> Estimate:
    """One scan over CAN: the listed frames back to back, plus the host round trip."""
    bits = sum(can_frame_bits(n) for n in frame_data_bytes)
    bus = bits / bitrate
    total = bus + host_latency
    sizes = "+".join(str(n) for n in frame_data_bytes)
    text = (f"{len(frame_data_bytes)} frames ({sizes} data bytes) = {bits} bit worst case / "
            f"{bitrate:g} bit/s = {_ms(bus)}, + host round trip {_ms(host_latency)} = {_ms(total)}")
    return Estimate(total, text)


def serial(baudrate: float, bits_per_char: int, request_bytes: int, reply_bytes: int,
           response_delay: float) -> Estimate:
    """One request/reply over a UART: bytes at the baud rate plus the device's turnaround."""
    chars = request_bytes + reply_bytes
    bytes_time = chars * bits_per_char / baudrate
    total = bytes_time + response_delay
    text = (f"request {request_bytes} B + reply {reply_bytes} B = {chars} chars x {bits_per_char} bit / "
            f"{baudrate:g} bit/s = {_ms(bytes_time)}, + device delay {_ms(response_delay)} = {_ms(total)}")
    return Estimate(total, text)


def check(link: str, estimate: Estimate, period: float, budget: float) -> None:
    """Raise InfeasibleError when ``estimate`` exceeds ``budget`` x ``period``."""
    allowed = budget * period
    if estimate.seconds > allowed:
        raise InfeasibleError(
            f"{link} cannot carry a {_ms(period)} scan: {estimate.arithmetic} > I/O budget "
            f"{budget:g} x {_ms(period)} = {_ms(allowed)}; a scan.period of at least "
            f"{_ms(estimate.seconds / budget)} fits")
