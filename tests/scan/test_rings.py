"""The scan's shared-memory hand-off: rows, drop-oldest, torn rows, requests and verdicts (rtctl.scan.rings, control_block)."""

from __future__ import annotations

import struct

from hypothesis import given, settings, strategies as st

from rtctl.scan.control_block import CHANGE, STOP, ControlBlock
from rtctl.scan.rings import HEADER_BYTES, WRITTEN, SharedRing


def _write(ring: SharedRing, *values: float) -> None:
    w = ring.header[WRITTEN]
    struct.pack_into(f"{ring.width}d", ring.buffer, HEADER_BYTES + (w & ring.mask) * 8 * ring.width, *values)
    ring.header[WRITTEN] = w + 1


def test_a_second_mapping_of_the_file_takes_every_row_the_writer_wrote():
    ring = SharedRing.create(3, 16)
    reader = SharedRing(ring.fd, 3, 16)      # what the housekeeping process maps from the inherited descriptor
    for n in range(10):
        _write(ring, n, n * 0.001, -n)
    payload, rows = reader.take()
    assert rows == 10 and reader.lost == 0
    assert [r[0] for r in struct.iter_unpack("3d", payload)] == list(range(10))
    assert ring.header[1] == 10               # the reader's count, seen by the writer (its lossless wait)
    assert reader.take() == (b"", 0)
    reader.header.release(), reader.data.release()
    ring.close()


@settings(max_examples=50, deadline=None)
@given(st.lists(st.integers(min_value=0, max_value=40), min_size=1, max_size=8))
def test_a_reader_that_falls_behind_loses_the_oldest_rows_and_counts_them(bursts):
    ring = SharedRing.create(2, 8)
    n = 0
    taken = []
    for burst in bursts:
        for _ in range(burst):
            _write(ring, n, 0.0)
            n += 1
        payload, rows = ring.take()
        taken += [int(r[0]) for r in struct.iter_unpack("2d", payload)]
    assert taken == sorted(taken) and len(set(taken)) == len(taken)
    assert len(taken) + ring.lost == n
    assert not taken or taken[-1] == n - 1
    ring.close()


def test_a_parameter_group_and_its_verdict_round_trip_and_a_stop_carries_its_reason():
    control = ControlBlock.create(states=2)
    assert control.free()
    number = control.post_change([(1, 2.5), (0, -1.0)])
    assert not control.free()
    assert control.request() == (CHANGE, [(1, 2.5), (0, -1.0)])
    control.answer(number, 12, 11, None, ["sp: ramping from 0 to 2.5 at 1/s"], 3, [0.5, 7.0])
    assert control.free()
    assert control.verdict() == (12, 11, None, ["sp: ramping from 0 to 2.5 at 1/s"], 3, [0.5, 7.0])
    number = control.post_change([(0, 99.0)])
    control.answer(number, 20, 19, "sp: a step of +99 is larger than its max_step 1", [], 3, [0.5, 7.0])
    assert control.verdict()[2:4] == ("sp: a step of +99 is larger than its max_step 1", [])
    control.post_stop("stop from the web dashboard (127.0.0.1:5000)")
    assert control.request() == (STOP, "stop from the web dashboard (127.0.0.1:5000)")
    control.publish_status('{"mode": "balance"}')
    control.publish_final("duration reached")
    assert control.status() == '{"mode": "balance"}' and control.final_reason() == "duration reached"
    control.close()
