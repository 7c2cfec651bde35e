"""Damaged stores: each gives a clear error naming the path and the problem, or is skipped
and reported by ``verify``; never a traceback, never silently wrong arrays."""

import json
import shutil

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from p2p_bench.cli.main import main as bench_main
from p2p_data.cli.data import index_ranges
from p2p_data.cli.data import main as data_main
from p2p_data.errors import UserError
from p2p_data.store.commits import marker_path
from p2p_data.store.dataset import EpisodeDataset
from p2p_data.store.episodes import ZARR_DIR


@pytest.fixture
def copy(block_store, tmp_path):
    out = tmp_path / "s"
    shutil.copytree(block_store, out)
    return out


def _one_line_error(capsys, *needles):
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in err, err
    return err


def test_a_missing_array_metadata_file_is_named(copy, capsys):
    (copy / ZARR_DIR / "captures" / "rgb" / "zarr.json").unlink()
    for cmd in ("info", "verify"):
        assert data_main([cmd, str(copy)]) == 2
        _one_line_error(capsys, str(copy / ZARR_DIR), "array captures/rgb is missing or damaged")
    with pytest.raises(UserError, match="captures/rgb is missing or damaged"):
        EpisodeDataset(copy)


def test_a_missing_group_metadata_file_is_not_a_store(copy, capsys):
    (copy / ZARR_DIR / "zarr.json").unlink()
    assert data_main(["verify", str(copy)]) == 2
    _one_line_error(capsys, str(copy), "has no episodes.zarr/zarr.json")


def test_a_truncated_group_metadata_file_is_damaged(copy, capsys):
    meta = copy / ZARR_DIR / "zarr.json"
    meta.write_text(meta.read_text()[:50])
    assert data_main(["info", str(copy)]) == 2
    _one_line_error(capsys, str(copy / ZARR_DIR), "cannot open", "metadata is damaged")


def test_a_wrong_schema_version_is_refused(copy, capsys):
    meta = copy / ZARR_DIR / "zarr.json"
    doc = json.loads(meta.read_text())
    doc["attributes"]["schema_version"] = 999
    meta.write_text(json.dumps(doc))
    assert data_main(["verify", str(copy)]) == 2
    _one_line_error(capsys, str(copy), "schema version 999, this package reads version 2")
    assert bench_main(["train", "--method", "gt-state", "--data", str(copy), "--out",
                       str(copy.parent / "x.pt")]) == 2
    _one_line_error(capsys, "schema version 999")


def test_an_episode_without_its_commit_marker_is_skipped_and_reported(copy, capsys):
    marker_path(copy, 1).unlink()  # shard 1: episodes 2 and 3
    assert data_main(["verify", str(copy)]) == 0
    out = capsys.readouterr().out
    assert "2 committed episodes checked, OK; 2 episodes not committed: 2-3 (finish" in out
    ds = EpisodeDataset(copy)
    assert ds.indices == [0, 1]
    with pytest.raises(IndexError, match="2 committed episodes"):
        ds[2]


def test_a_store_of_another_task_is_refused_by_training(copy, capsys):
    assert bench_main(["train", "--task", "shelf", "--data", str(copy), "--out",
                       str(copy.parent / "x.pt")]) == 2
    _one_line_error(capsys, str(copy), "holds block-insertion episodes, not shelf")


def test_a_truncated_chunk_is_an_error_on_read_not_wrong_arrays(copy):
    shard = copy / ZARR_DIR / "object_view" / "rgb" / "c" / "0" / "0" / "0" / "0"
    shard.write_bytes(shard.read_bytes()[:-7])
    ds = EpisodeDataset(copy, keys=["object_view/rgb"])
    with pytest.raises(UserError, match=r"episode 0, array object_view/rgb cannot be read"):
        ds[0]
    assert ds[2]["object_view/rgb"].shape == (120, 160, 3)  # shard 1 is untouched


def _chunk_files(store):
    return sorted(p for p in (store / ZARR_DIR).rglob("*")
                  if p.is_file() and p.name != "zarr.json")


@settings(max_examples=30, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_random_damage_never_yields_silently_wrong_arrays(block_store, tmp_path_factory, data):
    """Flip bytes in, or truncate, a random chunk file: every episode then reads exactly as
    before or raises a UserError, and ``verify`` flags exactly the episodes that raise."""
    store = tmp_path_factory.mktemp("dmg") / "s"
    shutil.copytree(block_store, store)
    files = _chunk_files(store)
    path = files[data.draw(st.integers(0, len(files) - 1), label="file")]
    raw = bytearray(path.read_bytes())
    if data.draw(st.booleans(), label="truncate"):
        raw = raw[:data.draw(st.integers(0, len(raw) - 1), label="length")]
    else:
        start = data.draw(st.integers(0, len(raw) - 1), label="offset")
        for i in range(start, min(start + data.draw(st.integers(1, 16)), len(raw))):
            raw[i] ^= data.draw(st.integers(1, 255), label="xor")
    path.write_bytes(bytes(raw))
    good, bad = EpisodeDataset(block_store), EpisodeDataset(store)
    raised = set()
    for i in range(len(good)):
        try:
            item = bad[i]
        except UserError as exc:
            assert str(store) in str(exc) and f"episode {bad.indices[i]}" in str(exc)
            raised.add(bad.indices[i])
            continue
        ref = good[i]
        assert all(np.array_equal(item[k].numpy(), ref[k].numpy()) for k in ref)
    from p2p_data.store.inspection import verify_store
    assert set(verify_store(store).bad) == raised


def test_index_ranges_are_compact():
    assert index_ranges([9, 2, 3, 4]) == "2-4, 9"
    assert index_ranges([5]) == "5" and index_ranges([]) == ""
