"""TransporterNet-SE(3) through ``p2p-bench train`` and ``evaluate``, and its overfit run."""

import csv

import numpy as np
import pytest
from helpers import SMALL, block_args

from p2p_bench.cli.main import main as bench_main
from p2p_bench.methods.evaluation import COLUMNS
from p2p_bench.methods.rollout import rollout
from p2p_bench.methods.transporter import collect_samples, transporter_decider
from p2p_data.cli.gen import main as gen_main
from p2p_data.generation.config import GenConfig
from p2p_data.store.episodes import committed_episodes, open_store, read_arrays, write_shard
from p2p_data.store.schema import REASONS, EpisodeRecord
from p2p_models.baselines.heightmap import HeightmapConfig
from p2p_models.checkpoints import load_transporter

OVERFIT_STEPS = 2000


@pytest.fixture(scope="module")
def five_demos(tmp_path_factory):
    out = tmp_path_factory.mktemp("tn") / "block5"
    assert gen_main(block_args(out, n=5, shard=5)) == 0
    return out


def test_each_demo_gives_one_sample_on_the_task_map(five_demos):
    store = open_store(five_demos, mode="r")
    hm = HeightmapConfig.for_task("block-insertion")
    samples = collect_samples(store, sorted(committed_episodes(store)), hm, progress=False)
    assert len(samples) == 5
    a = read_arrays(store, 0, ["attempts/T_pick"])
    assert np.array_equal(samples[0].T_pick, a["attempts/T_pick"][0])
    assert samples[0].image.shape == (6, *hm.shape)


def test_train_and_evaluate_transporter(five_demos, tmp_path, capsys):
    ckpt, rows_csv = tmp_path / "tn.pt", tmp_path / "rows.csv"
    assert bench_main(["train", "--method", "transporter", "--data", str(five_demos),
                       "--steps", "2", "--seed", "3", "--out", str(ckpt),
                       "--no-progress"]) == 0
    assert "transporter: 5 successful attempts from 5 stored episodes" in \
        capsys.readouterr().out
    model, meta = load_transporter(ckpt)
    assert meta["training"]["n_demos"] == 5 and meta["seeds"] == {"train": 3}
    assert meta["training"]["optim"]["steps"] == 2 and meta["training"]["optim"]["lr"] == 1e-3
    assert abs(float(model.pick_depth)) < 0.002  # the suction cup's lip on the top face
    assert bench_main(["evaluate", "--method", "transporter", "--task", "block-insertion",
                       "--episodes", "1", "--checkpoint", str(ckpt), "--out", str(rows_csv),
                       "--no-progress"]) == 0
    rows = list(csv.DictReader(rows_csv.open()))
    assert tuple(rows[0]) == COLUMNS and len(rows) == 1
    assert (rows[0]["method"], rows[0]["n_demos"], rows[0]["train_seed"]) == \
        ("transporter", "5", "3")
    assert bench_main(["evaluate", "--method", "transporter", "--task", "shelf",
                       "--episodes", "1", "--checkpoint", str(ckpt), "--out", str(rows_csv),
                       "--no-progress"]) == 2
    assert "trained on block-insertion, not shelf" in capsys.readouterr().err


def test_transporter_refuses_online_training_and_bad_numbers(five_demos, tmp_path, capsys):
    assert bench_main(["train", "--method", "transporter", "--data", str(five_demos),
                       "--online", "2", "--out", str(tmp_path / "x.pt")]) == 2
    assert "drop --online" in capsys.readouterr().err
    for flag in ("--steps", "--lr"):
        assert bench_main(["train", "--method", "transporter", "--data", str(five_demos),
                           flag, "0", "--out", str(tmp_path / "x.pt"), "--no-progress"]) == 2
        assert "must be >= 1 and lr > 0" in capsys.readouterr().err


def _with_rewards(path, rewards):
    """Rewrite the store's one episode with these attempt rewards (a known success where the
    explorer found none), committed like any shard."""
    store = open_store(path)
    entry = committed_episodes(store)[0]
    arrays = read_arrays(store, 0)
    arrays["attempts/reward"] = np.asarray(rewards, np.float32)
    arrays["attempts/reason"] = np.asarray([REASONS.index("success") if r else
                                            REASONS.index("collision") for r in rewards],
                                           np.int8)
    write_shard(store, 0, [EpisodeRecord(0, entry["seed"], arrays, entry["meta"])])


@pytest.mark.parametrize("rewards", [(1.0, 0.0), (0.0, 0.0)])
def test_shelf_learns_from_successful_attempts_only(tmp_path, capsys, rewards):
    store = tmp_path / "shelf"
    assert gen_main(["--task", "shelf", "--n", "1", "--attempts", "2", "--out", str(store),
                     "--workers", "1", *SMALL]) == 0
    _with_rewards(store, rewards)
    code = bench_main(["train", "--method", "transporter", "--task", "shelf", "--data",
                       str(store), "--steps", "1", "--out", str(tmp_path / "tn.pt"),
                       "--no-progress"])
    assert code == (0 if any(rewards) else 2)
    captured = capsys.readouterr()
    if any(rewards):
        assert "transporter: 1 successful attempts from 1 stored episodes" in captured.out
        _, meta = load_transporter(tmp_path / "tn.pt")
        assert meta["metrics"]["samples"] == 1
    else:
        assert "no successful attempt to learn from" in captured.err
    assert bench_main(["train", "--method", "transporter", "--task", "block-insertion",
                       "--data", str(store), "--out", str(tmp_path / "x.pt")]) == 2
    assert "holds shelf episodes, not block-insertion" in capsys.readouterr().err


@pytest.mark.slow
def test_transporter_overfits_five_demos_and_solves_their_scenes(tmp_path, capsys):
    """The issue's overfit check: 5 ID demos (full captures), the loss falls by >= 90% and
    the trained networks solve >= 4 of the 5 training scenes in the simulator. Measured
    (results/transporter-block-id-5-overfit/run-2000.log): loss 27.4 -> 0.027, 5/5 solved.
    About 15-25 minutes on 2 cores."""
    demos, ckpt = tmp_path / "demos", tmp_path / "tn.pt"
    assert gen_main(["--task", "block-insertion", "--n", "5", "--setting", "id", "--out",
                     str(demos), "--no-progress"]) == 0
    assert bench_main(["train", "--method", "transporter", "--data", str(demos),
                       "--episodes", "5", "--steps", str(OVERFIT_STEPS), "--no-augment",
                       "--out", str(ckpt), "--no-progress"]) == 0
    model, meta = load_transporter(ckpt)
    m = meta["metrics"]
    assert m["final_loss"] <= 0.1 * m["first_loss"]
    store = open_store(demos, mode="r")
    task_cfg = GenConfig(task="block-insertion", n=5, split="train", setting="id").task_config()
    solved = 0
    for i in range(5):
        seed = int(read_arrays(store, i, ["episode/seed"])["episode/seed"])
        solved += rollout(transporter_decider(model, "block-insertion"), "block-insertion",
                          task_cfg, seed).success
    assert solved >= 4
