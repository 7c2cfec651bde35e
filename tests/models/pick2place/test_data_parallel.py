"""Pick2Place training under torchrun: 2 CPU processes (gloo) train the same model as one."""

import subprocess
import sys
from pathlib import Path

import pytest
import torch

from p2p_bench.cli.main import main as bench_main
from p2p_data.cli.gen import main as gen_main
from p2p_models.checkpoints import load_affordance
from p2p_models.pick2place.data_parallel import World

TORCHRUN = str(Path(sys.executable).parent / "torchrun")


def test_a_rank_takes_every_world_size_th_sample():
    assert World(1, 2).share(list("abcd")) == ["b", "d"]
    assert World(0, 1).share(list("abc")) == ["a", "b", "c"] and World(0, 1).is_main


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    out = tmp_path_factory.mktemp("ddp") / "block"
    assert gen_main(["--task", "block-insertion", "--n", "2", "--out", str(out), "--workers",
                     "1", "--no-progress"]) == 0
    return out


def _train(demos, out, batch=2, steps=3):
    return ["train", "--data", str(demos), "--episodes", "2", "--steps", str(steps), "--batch",
            str(batch), "--seed", "1", "--out", str(out), "--no-progress"]


def test_two_processes_train_and_rank_0_alone_writes(demos, tmp_path):
    """The default suite's smoke of data-parallel training (the equivalence test is slow;
    no refit: it would train a second time the same way)."""
    out = tmp_path / "two.pt"
    run = subprocess.run([TORCHRUN, "--standalone", "--nproc-per-node", "2", "-m",
                          "p2p_bench.cli.main", *_train(demos, out, steps=1), "--no-refit"],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.count("on 2 process(es)") == 1  # rank 0 alone reports
    assert load_affordance(out)[1]["metrics"]["processes"] == 2


@pytest.mark.slow  # three trainings, about 3 minutes
def test_two_processes_train_the_same_model_as_one(demos, tmp_path, capsys):
    one, two = tmp_path / "one.pt", tmp_path / "two.pt"
    assert bench_main(_train(demos, one)) == 0
    assert "on 1 process(es)" in capsys.readouterr().out
    run = subprocess.run([TORCHRUN, "--standalone", "--nproc-per-node", "2", "-m",
                          "p2p_bench.cli.main", *_train(demos, two)],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.count("on 2 process(es)") == 1  # rank 0 alone reports
    _, meta1 = load_affordance(one)
    _, meta2 = load_affordance(two)
    assert meta2["metrics"]["processes"] == 2
    assert meta2["metrics"]["first_loss"] == pytest.approx(meta1["metrics"]["first_loss"],
                                                           rel=1e-5)
    # Adam turns float-rounding differences of near-zero gradients into steps of up to lr
    # (the summation order differs between one batch of 2 and two all-reduced batches of 1,
    # and between CPUs' kernels), so compare the updates against a yardstick: DDP's update must
    # be far closer to one process's than the update from another batch (one sample per step).
    # Measured: DDP 0.2% here and 2.0% on the CI machine; the other batch 36% (18% since
    # block insertion's views leave the table out)
    half = tmp_path / "half.pt"
    assert bench_main(_train(demos, half, batch=1)) == 0
    u1, u2, uh = (_update(p) for p in (one, two, half))
    ddp, other = ((u1 - u).norm() / u1.norm() for u in (u2, uh))
    assert ddp < 0.08, f"DDP update differs by {ddp:.1%} from one process's"
    assert other > 0.1 and ddp < other / 4, (ddp, other)


def _update(path):
    """The weights' change from their seeded initialisation, flattened."""
    from p2p_models.pick2place.affordance import AffordanceModel

    model, _ = load_affordance(path)
    with torch.random.fork_rng():
        torch.manual_seed(1)
        init = AffordanceModel(model.cfg).state_dict()
    return torch.cat([(v - init[k]).flatten() for k, v in model.state_dict().items()])


def test_online_training_is_refused_under_torchrun(demos, tmp_path):
    run = subprocess.run([TORCHRUN, "--standalone", "--nproc-per-node", "2", "-m",
                          "p2p_bench.cli.main", "train", "--task", "shelf", "--online", "1",
                          "--batch", "2", "--out", str(tmp_path / "x.pt"), "--no-progress"],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode != 0
    assert "online trial and error runs in one process" in run.stderr
