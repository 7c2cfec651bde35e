"""Crashes never lose or corrupt data: repeated SIGKILLs, and one writer per store."""

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from helpers import SMALL, tree_digest

from p2p_data.cli.gen import main as gen_main
from p2p_data.store.commits import COMMITS
from p2p_data.store.locks import lock_path

GEN = str(Path(sys.executable).parent / "p2p-gen")
ARGS = ["--task", "block-insertion", "--n", "32", "--shard-size", "2", "--workers", "1",
        *SMALL]
SHARDS = 16


def _commits(out: Path) -> int:
    return len(list((out / COMMITS).glob("shard-*.json")))


def _run_and_kill(out: Path, rng: np.random.Generator) -> tuple[int, int]:
    """Start ``p2p-gen --resume``, SIGKILL it after a random number (0-2) of new commits
    plus a random delay (0-0.3 s): at a random moment of its work, start-up and store
    creation included; the commits before and at the kill."""
    before = _commits(out)
    proc = subprocess.Popen([GEN, *ARGS, "--out", str(out), "--resume"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wait_for, deadline = before + int(rng.integers(0, 3)), time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None and _commits(out) < wait_for:
        time.sleep(0.01)
    time.sleep(float(rng.uniform(0.0, 0.3)))
    assert proc.poll() is None, "the run finished before it could be killed"
    proc.kill()
    proc.wait(timeout=60)
    return before, _commits(out)


def test_five_random_kills_then_resume_equal_an_uninterrupted_run(tmp_path):
    ref, out = tmp_path / "ref", tmp_path / "killed"
    assert gen_main([*ARGS, "--out", str(ref)]) == 0
    rng = np.random.default_rng(2026)
    kills = [_run_and_kill(out, rng) for _ in range(5)]
    print("commits before and at each kill:", kills)
    assert all(b <= a < SHARDS for b, a in kills)  # each killed mid-run, none lost commits
    assert gen_main([*ARGS, "--out", str(out), "--resume"]) == 0
    assert tree_digest(out) == tree_digest(ref)


def test_a_second_generator_on_a_store_being_written_is_refused(tmp_path, capsys):
    out = tmp_path / "s"
    proc = subprocess.Popen([GEN, *ARGS, "--out", str(out)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not (out.exists() and _commits(out) >= 1):
            time.sleep(0.01)
        assert gen_main([*ARGS, "--out", str(out), "--resume"]) == 2
        err = capsys.readouterr().err
        assert f"is being written by another generator (pid {proc.pid})" in err
        assert err.count("\n") == 1
    finally:
        proc.kill()
        proc.wait(timeout=60)
    # the operating system released the killed writer's lock: no stale lock to clear
    assert gen_main([*ARGS, "--out", str(out), "--resume"]) == 0
    assert lock_path(out).read_text() == ""  # holder's pid cleared on release
    assert _commits(out) == SHARDS
