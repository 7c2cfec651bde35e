"""Stores at fsspec URLs: an S3-compatible server on loopback (moto) and ``memory://``.
Generate, verify, resume and load through a DataLoader; the episodes equal a local store's."""

import json

import fsspec
import numpy as np
import pytest
from helpers import block_args
from moto.server import ThreadedMotoServer
from torch.utils.data import DataLoader

from p2p_data.cli.data import main as data_main
from p2p_data.cli.gen import main as gen_main
from p2p_data.store.commits import marker_location
from p2p_data.store.dataset import EpisodeDataset


@pytest.fixture(scope="module")
def bucket():
    """``s3://p2p-test`` on a moto server at 127.0.0.1 (no network beyond loopback)."""
    with pytest.MonkeyPatch.context() as mp:
        for k, v in (("AWS_ACCESS_KEY_ID", "test"), ("AWS_SECRET_ACCESS_KEY", "test"),
                     ("AWS_DEFAULT_REGION", "us-east-1")):
            mp.setenv(k, v)
        server = ThreadedMotoServer(ip_address="127.0.0.1", port=0, verbose=False)
        server.start()
        host, port = server.get_host_and_port()
        mp.setitem(fsspec.config.conf, "s3", {"endpoint_url": f"http://{host}:{port}"})
        fsspec.filesystem("s3").mkdir("p2p-test")
        yield "s3://p2p-test"
        server.stop()


def _same_episodes(a, b):
    assert a.indices == b.indices and len(a) > 0
    for i in range(len(a)):
        x, y = a[i], b[i]
        assert x.keys() == y.keys()
        assert all(np.array_equal(x[k].numpy(), y[k].numpy()) for k in x)


def _markers(store, n_shards=2):
    return [json.loads(marker_location(store, k).read_text()) for k in range(n_shards)]


def test_generate_verify_and_load_from_s3(bucket, block_store, capsys):
    url = f"{bucket}/block"
    assert gen_main(block_args(url, workers=2)) == 0
    assert f"{url}: made 4 episodes" in capsys.readouterr().out
    assert data_main(["verify", url]) == 0
    assert "4 committed episodes checked, OK" in capsys.readouterr().out
    assert data_main(["info", url]) == 0
    assert "4/4 episodes committed" in capsys.readouterr().out
    assert _markers(url) == _markers(block_store)
    _same_episodes(EpisodeDataset(url), EpisodeDataset(block_store))
    loader = DataLoader(EpisodeDataset(url, keys=["captures/depth"]), batch_size=2,
                        num_workers=2)
    local = EpisodeDataset(block_store, keys=["captures/depth"])
    got = np.concatenate([b["captures/depth"].numpy() for b in loader])
    want = np.stack([local[i]["captures/depth"].numpy() for i in range(len(local))])
    assert np.array_equal(got, want)


def test_resume_on_s3_remakes_only_the_missing_shard(bucket, block_store, capsys):
    url = f"{bucket}/resumed"
    assert gen_main(block_args(url)) == 0
    marker_location(url, 1).delete()
    assert len(EpisodeDataset(url)) == 2  # shard 1 is not committed: not readable
    assert gen_main([*block_args(url), "--resume"]) == 0
    assert "made 2 episodes" in capsys.readouterr().out
    _same_episodes(EpisodeDataset(url), EpisodeDataset(block_store))
    assert gen_main(block_args(url)) == 2
    assert "already holds a store" in capsys.readouterr().err


def test_memory_url_round_trip(block_store, capsys):
    url = "memory://p2p/block"
    assert gen_main(block_args(url)) == 0
    _same_episodes(EpisodeDataset(url, cache=True), EpisodeDataset(block_store))
    assert data_main(["verify", url]) == 0


def test_an_unknown_store_url_is_a_one_line_error(bucket, capsys):
    assert data_main(["verify", f"{bucket}/nothing-here"]) == 2
    err = capsys.readouterr().err
    assert "s3://p2p-test/nothing-here is not a pick2place episode store" in err
    assert err.count("\n") == 1
