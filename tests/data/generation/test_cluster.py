"""Generation on a Dask cluster (a LocalCluster of 2 worker processes) equals a local run."""

import distributed
import pytest
from helpers import block_args, tree_digest

from p2p_data.cli.gen import main as gen_main


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None, silence_logs=40) as c:
        yield c


def test_cluster_generation_is_identical_to_local(block_store, cluster, tmp_path, capsys):
    out = tmp_path / "dask"
    assert gen_main([*block_args(out), "--scheduler", cluster.scheduler_address]) == 0
    assert "made 4 episodes" in capsys.readouterr().out
    assert tree_digest(out) == tree_digest(block_store)


def test_cluster_resume_makes_only_the_missing_shard(block_store, cluster, tmp_path, capsys):
    import shutil

    from p2p_data.store.commits import marker_path

    out = tmp_path / "s"
    shutil.copytree(block_store, out)
    marker_path(out, 1).unlink()
    assert gen_main([*block_args(out), "--resume", "--scheduler",
                     cluster.scheduler_address]) == 0
    assert "made 2 episodes" in capsys.readouterr().out
    assert tree_digest(out) == tree_digest(block_store)


def test_an_unreachable_scheduler_is_a_one_line_error(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("p2p_data.generation.cluster.CONNECT_TIMEOUT_S", 2)
    assert gen_main([*block_args(tmp_path / "s"), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in err
    assert err.count("\n") == 1
