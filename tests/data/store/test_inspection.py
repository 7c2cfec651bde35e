"""p2p-data info and verify: what a store holds, and damaged chunks named by episode."""

import json
import shutil

import numpy as np

from p2p_data.cli.data import main as data_main
from p2p_data.store.episodes import ZARR_DIR, open_store, read_arrays
from p2p_data.store.schema import REASONS


def test_info_json_has_the_documented_keys(block_store, capsys):
    assert data_main(["info", str(block_store), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert {"task", "split", "schema_version", "episodes", "bytes_per_episode",
            "arrays"} <= set(info)
    assert (info["task"], info["split"], info["episodes"]) == ("block-insertion", "train", 4)
    rgb = info["arrays"]["captures/rgb"]
    assert rgb["shape"] == [4, 3, 24, 32, 3] and rgb["dtype"] == "uint8"
    assert 0 < rgb["stored_bytes"] < 4 * 3 * 24 * 32 * 3
    assert info["bytes_per_episode"] * 4 <= info["size_on_disk"]
    assert data_main(["info", str(block_store)]) == 0
    assert "4/4 episodes committed" in capsys.readouterr().out


def test_info_counts_the_stored_attempts_by_outcome(block_store, capsys):
    store = open_store(block_store, mode="r")
    codes = [int(read_arrays(store, i, ["attempts/reason"])["attempts/reason"][0])
             for i in range(4)]  # one demonstration per block episode
    want = {r: codes.count(k) for k, r in enumerate(REASONS) if codes.count(k)}
    assert data_main(["info", str(block_store), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["attempts"] == want
    assert data_main(["info", str(block_store)]) == 0
    assert "4 stored attempts: " + ", ".join(f"{k} {v}" for k, v in want.items()) in \
        capsys.readouterr().out


def _shard_entry(shard_file, n_chunks, k):
    """(offset, nbytes) of inner chunk ``k`` from a zarr shard's index (at its end:
    n_chunks x (offset, nbytes) uint64 little endian, then a 4-byte CRC-32C)."""
    raw = shard_file.read_bytes()
    index = np.frombuffer(raw[-(16 * n_chunks + 4):-4], "<u8").reshape(n_chunks, 2)
    return int(index[k, 0]), int(index[k, 1])


def test_verify_names_the_episode_whose_chunk_is_corrupt(block_store, tmp_path, capsys):
    copy = tmp_path / "s"
    shutil.copytree(block_store, copy)
    assert data_main(["verify", str(copy)]) == 0
    assert "4 committed episodes checked, OK" in capsys.readouterr().out
    shard = copy / ZARR_DIR / "captures" / "depth" / "c" / "1" / "0" / "0" / "0"
    offset, nbytes = _shard_entry(shard, 2, 1)  # episode 3 = shard 1, second chunk
    raw = bytearray(shard.read_bytes())
    for i in range(offset + nbytes // 2, offset + nbytes // 2 + 8):
        raw[i] ^= 0xFF
    shard.write_bytes(bytes(raw))
    assert data_main(["verify", str(copy)]) == 1
    out = capsys.readouterr().out
    assert "episode 3: BAD: captures/depth" in out
    assert "episode 0" not in out and "episode 1" not in out and "episode 2" not in out


def test_verify_reports_a_truncated_shard(block_store, tmp_path, capsys):
    copy = tmp_path / "s"
    shutil.copytree(block_store, copy)
    shard = copy / ZARR_DIR / "object_view" / "rgb" / "c" / "0" / "0" / "0" / "0"
    shard.write_bytes(shard.read_bytes()[:-7])
    assert data_main(["verify", str(copy)]) == 1
    out = capsys.readouterr().out
    assert "episode 0: BAD: object_view/rgb" in out and "episode 1: BAD" in out
    assert "episode 2" not in out


def test_not_a_store_is_a_one_line_error(tmp_path, capsys):
    for cmd in ("info", "verify"):
        assert data_main([cmd, str(tmp_path / "missing")]) == 2
        err = capsys.readouterr().err
        assert "not a pick2place episode store" in err and err.count("\n") == 1


def test_verify_shows_progress_with_a_rate(block_store, capsys):
    from p2p_data.store.inspection import verify_store

    report = verify_store(block_store, progress=True)
    err = capsys.readouterr().err
    assert report.checked == 4 and "verify" in err and "4/4" in err
    assert "ep/s" in err or "s/ep" in err
