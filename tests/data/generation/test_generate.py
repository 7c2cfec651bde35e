"""p2p-gen: worker counts, kills and interrupts never change the store's bytes."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers import SMALL, block_args, tree_digest

from p2p_data.cli.gen import main as gen_main
from p2p_data.store.commits import COMMITS, marker_path

GEN = str(Path(sys.executable).parent / "p2p-gen")


def test_one_and_two_workers_give_identical_files(block_store, tmp_path):
    out = tmp_path / "two"
    assert gen_main(block_args(out, workers=2)) == 0
    assert tree_digest(out) == tree_digest(block_store)


def test_shelf_with_exploration_is_identical_across_worker_counts(tmp_path):
    args = ["--task", "shelf", "--n", "2", "--shard-size", "1", "--attempts", "1", *SMALL]
    for w in ("1", "2"):
        assert gen_main([*args, "--workers", w, "--out", str(tmp_path / w)]) == 0
    assert tree_digest(tmp_path / "1") == tree_digest(tmp_path / "2")
    marker = json.loads(marker_path(tmp_path / "1", 0).read_text())
    assert len(marker["episodes"][0]["meta"]["attempts"]) == 1


def _start_and_stop(args, out, sig, after_commits):
    # Ctrl-C as a terminal delivers it: a suite started in the background by a
    # non-interactive shell inherits SIGINT ignored, and the run would finish (exit 0)
    proc = subprocess.Popen([GEN, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list((out / COMMITS).glob("shard-*.json"))) >= after_commits:
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the run finished before it could be stopped"
    os.kill(proc.pid, sig)
    _, err = proc.communicate(timeout=60)
    return proc.returncode, err


@pytest.mark.parametrize("sig,rc", [(signal.SIGKILL, -signal.SIGKILL),
                                    (signal.SIGINT, 130)])
def test_stopped_then_resumed_equals_uninterrupted(tmp_path, sig, rc):
    full, cut = tmp_path / "full", tmp_path / "cut"
    args = lambda out: block_args(out, n=6, shard=1, workers=2)  # noqa: E731
    assert gen_main(args(full)) == 0
    code, err = _start_and_stop(args(cut), cut, sig, after_commits=2)
    assert code == rc
    if sig == signal.SIGINT:
        assert "--resume" in err and "Traceback" not in err
    done = len(list((cut / COMMITS).glob("shard-*.json")))
    assert 2 <= done < 6
    assert gen_main([*args(cut), "--resume"]) == 0
    assert tree_digest(cut) == tree_digest(full)


def test_torn_marker_is_regenerated_on_resume(block_store, tmp_path, capsys):
    import shutil
    copy = tmp_path / "s"
    shutil.copytree(block_store, copy)
    path = marker_path(copy, 1)
    path.write_text(path.read_text()[:100])
    (path.parent / f".{path.name}.123.tmp").write_text("{")  # a writer died before renaming
    assert gen_main([*block_args(copy), "--resume"]) == 0
    assert "made 2 episodes" in capsys.readouterr().out
    assert tree_digest(copy) == tree_digest(block_store)


def test_existing_stores_are_never_mixed_or_overwritten_silently(block_store, tmp_path, capsys):
    import shutil
    copy = tmp_path / "s"
    shutil.copytree(block_store, copy)
    assert gen_main(block_args(copy)) == 2
    assert "--resume" in capsys.readouterr().err
    assert gen_main([*block_args(copy), "--resume"]) == 0  # complete: nothing to make
    assert "made 0 episodes" in capsys.readouterr().out
    assert gen_main([*block_args(copy, workers=2), "--resume"]) == 0  # and no worker pool
    assert "made 0 episodes" in capsys.readouterr().out
    other = [*block_args(copy), "--seed", "9"]
    assert gen_main([*other, "--resume"]) == 2
    err = capsys.readouterr().err
    assert "another config" in err and "seed: 0 -> 9" in err and err.count("\n") == 1
    assert gen_main([*other, "--overwrite"]) == 0
    assert tree_digest(copy) != tree_digest(block_store)
    assert gen_main([*block_args(copy), "--resume", "--overwrite"]) == 2
    assert "exclude each other" in capsys.readouterr().err


def test_a_folder_that_is_not_a_store_is_left_alone(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("keep me")
    assert gen_main([*block_args(tmp_path), "--overwrite"]) == 2
    assert "not a pick2place store" in capsys.readouterr().err
    assert (tmp_path / "notes.txt").read_text() == "keep me"


def test_a_failing_episode_is_named_with_its_seed(tmp_path, monkeypatch, capsys):
    import p2p_data.generation.episode as gen

    def broken(cfg, index, library=None, source=None):
        raise RuntimeError("no stable scene")

    monkeypatch.setattr(gen, "record_episode", broken)
    assert gen_main(block_args(tmp_path / "s")) == 2
    err = capsys.readouterr().err
    assert "episode 0 (seed " in err and "no stable scene" in err and err.count("\n") == 1
