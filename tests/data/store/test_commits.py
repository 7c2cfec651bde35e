"""Commit markers: round trip, and torn or edited markers read as absent."""

import json

import numpy as np

from p2p_data.store.commits import (
    damaged_markers,
    jsonable,
    marker_path,
    read_marker,
    remove_temporaries,
    write_marker,
)


def test_marker_round_trip(tmp_path):
    body = {"episodes": [{"index": 3, "seed": np.int64(7), "crc32": {"a": 1}}]}
    write_marker(tmp_path, 1, body)
    back = read_marker(tmp_path, 1)
    assert back == {"episodes": [{"index": 3, "seed": 7, "crc32": {"a": 1}}], "shard": 1}
    assert read_marker(tmp_path, 0) is None  # never written
    assert damaged_markers(tmp_path, 2) == []


def test_torn_or_edited_markers_are_absent(tmp_path):
    write_marker(tmp_path, 0, {"episodes": [{"index": 0}]})
    path = marker_path(tmp_path, 0)
    text = path.read_text()
    path.write_text(text[: len(text) // 2])  # a write cut short
    assert read_marker(tmp_path, 0) is None
    data = json.loads(text)
    data["episodes"][0]["index"] = 5  # content changed, checksum not
    path.write_text(json.dumps(data))
    assert read_marker(tmp_path, 0) is None
    assert damaged_markers(tmp_path, 1) == [str(path)]


def test_jsonable_converts_numpy():
    assert jsonable({"a": np.float32(0.5), "b": np.arange(2), "c": (np.bool_(True),)}) == {
        "a": 0.5, "b": [0, 1], "c": [True]}


def test_a_dead_writer_s_temporaries_are_removed_and_nothing_else(tmp_path):
    write_marker(tmp_path, 0, {"episodes": [{"index": 0}]})
    chunks = tmp_path / "episodes.zarr" / "captures" / "depth" / "c" / "0"
    chunks.mkdir(parents=True)
    (chunks / "0").write_bytes(b"chunk")
    torn = chunks / "1.0cee2a6b9d3c47c28bcccd3183f7385c.partial"  # zarr's, killed mid-write
    torn.write_bytes(b"")
    marker_tmp = marker_path(tmp_path, 1).parent / ".shard-000001.json.4242.tmp"
    marker_tmp.write_text("{")
    remove_temporaries(tmp_path)
    assert not torn.exists() and not marker_tmp.exists()
    assert (chunks / "0").read_bytes() == b"chunk" and read_marker(tmp_path, 0) is not None
