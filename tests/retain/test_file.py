"""The retain file: round trip, every kind of damage refused with its reason, the atomic write under SIGKILL."""

from __future__ import annotations

import json
import random
import signal
import subprocess
import sys
import time

import pytest

from rtctl.retain.file import RetainFileError, encode, read_record, temp_path, write_atomic
from tests.conftest import REPO

RECORD = {"format": "rtctl-retain", "version": 1, "profile": "p", "controller": "c",
          "written": "2026-12-19T01:02:03Z", "cycle": 12, "reason": "stopped", "fingerprint": "sha256:00",
          "meaning": {"gain": {"kind": "parameter", "ranges": []}}, "values": {"gain": 0.1 + 0.2}}


def test_a_written_record_reads_back_bit_for_bit(tmp_path):
    path = tmp_path / "x.retain.json"
    write_atomic(path, encode(RECORD))
    assert read_record(path) == RECORD
    assert read_record(path)["values"]["gain"] == 0.30000000000000004   # the same float, not a rounded one
    assert not temp_path(path).exists()


def test_a_second_write_replaces_the_first(tmp_path):
    path = tmp_path / "x.retain.json"
    write_atomic(path, encode(RECORD))
    write_atomic(path, encode({**RECORD, "cycle": 13}))
    assert read_record(path)["cycle"] == 13
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.retain.json"]


def _damaged(tmp_path, data: bytes):
    path = tmp_path / "x.retain.json"
    path.write_bytes(data)
    with pytest.raises(RetainFileError) as caught:
        read_record(path)
    return str(caught.value)


def test_each_damage_is_refused_with_its_reason(tmp_path):
    good = encode(RECORD)
    assert _damaged(tmp_path, b"") == "is empty (0 bytes)"
    assert _damaged(tmp_path, good[:len(good) // 2]).startswith("is truncated:")
    assert _damaged(tmp_path, good.replace(b'"cycle": 12', b'"cycle": 12,,')).startswith("is not JSON:")
    assert _damaged(tmp_path, good.replace(b"0.30000000000000004", b"0.4")).startswith("has a bad checksum")
    assert _damaged(tmp_path, b'{"a": 1}\n').startswith("is not a retain file")
    assert _damaged(tmp_path, b"\xff\xfe{}").startswith(("is not JSON", "is truncated"))


def test_a_checksummed_record_of_the_wrong_shape_is_refused(tmp_path):
    for key, value, reason in (("format", "other", "is not a rtctl-retain version 1 file"),
                               ("cycle", "12", "has a malformed record: 'cycle' is not a int"),
                               ("values", {"gain": "x"}, "has a malformed record: the value of 'gain' is 'x'")):
        assert _damaged(tmp_path, encode({**RECORD, key: value})).startswith(reason)


def test_nan_is_never_written():
    with pytest.raises(ValueError):
        encode({**RECORD, "values": {"gain": float("nan")}})
    assert json.loads(encode(RECORD))["checksum"].startswith("sha256:")


#: a writer that starts from the file's set and replaces it as fast as it can, each set one cycle newer, until killed
LOOP_WRITER = """
import sys
from pathlib import Path
from rtctl.retain.file import encode, read_record, write_atomic
record = {"format": "rtctl-retain", "version": 1, "profile": "p", "controller": "c", "written": "x", "cycle": 0,
          "reason": "online change", "fingerprint": "sha256:00", "meaning": {}, "values": {}}
path = Path(sys.argv[1])
n = read_record(path)["cycle"]
print("writing", flush=True)
while True:
    n += 1
    record["cycle"] = n
    record["values"] = {f"value{i}": float(n) for i in range(200)}   # ~4 kB: a write is several syscalls
    write_atomic(path, encode(record))
"""


def test_killed_at_random_instants_the_file_is_always_one_complete_set(tmp_path):
    path = tmp_path / "loop.retain.json"
    write_atomic(path, encode({**RECORD, "cycle": 0, "values": {f"value{i}": 0.0 for i in range(200)}}))
    rng = random.Random(7)
    cycles, inside = [], 0
    while inside < 3 and len(cycles) < 80:          # until 3 kills have landed inside a write (~1 in 4 does)
        writer = subprocess.Popen([sys.executable, "-c", LOOP_WRITER, str(path)], cwd=REPO, stdout=subprocess.PIPE,
                                  text=True)
        assert writer.stdout.readline() == "writing\n"
        time.sleep(rng.uniform(0.01, 0.05))          # a random instant inside the write loop, not a timed check
        writer.send_signal(signal.SIGKILL)
        writer.wait(30)
        writer.stdout.close()
        inside += temp_path(path).exists()          # killed inside a write: its temp file is left
        record = read_record(path)                   # complete: never a torn or half-written set
        assert set(record["values"].values()) == {float(record["cycle"])}
        cycles.append(record["cycle"])
    assert cycles == sorted(cycles) and cycles[-1] > cycles[0]   # each run went on from the last complete set
    assert inside == 3, f"only {inside} of {len(cycles)} kills landed inside a write"
