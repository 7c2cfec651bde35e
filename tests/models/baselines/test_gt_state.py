"""GT-State MLP: featurisation, action round trip, overfitting 5 demos, the CLI path."""

import csv
import math

import numpy as np
import pytest
import torch
from helpers import block_args

from p2p_bench.cli.main import main as bench_main
from p2p_bench.methods.gt_state import collect_pairs
from p2p_bench.methods.trainer import loss_log_path, read_loss_log
from p2p_data.cli.gen import main as gen_main
from p2p_data.geometry import euler_to_matrix, make_transform
from p2p_data.store.episodes import committed_episodes, open_store
from p2p_data.store.schema import MAX_BODIES
from p2p_models.baselines.gt_state import (
    GTStateConfig,
    GTStateMLP,
    GTStateTrainConfig,
    action_of,
    featurise,
    fit_gt_state,
    poses_of,
)
from p2p_models.checkpoints import load_gt_state


def test_features_are_pose_cos_sin_without_static_bodies():
    block = make_transform(euler_to_matrix((0.0, 0.0, 0.3)), (0.5, 0.1, 0.02))
    table = make_transform(translation=(0.5, 0.0, -0.025))
    f = featurise(np.stack([table, block]), ("table", "block"), 2).reshape(2, 3, 6)
    v = np.array([0.5, 0.1, 0.02, 0.0, 0.0, 0.3])
    assert np.allclose(f[0], [v, np.cos(v), np.sin(v)], atol=1e-6)
    assert np.allclose(f[1], 0.0)  # an empty slot adds nothing
    with pytest.raises(ValueError, match="max_objects"):
        featurise(np.stack([block, block]), ("block", "fixture"), 1)


def test_every_body_a_store_can_hold_is_featurised():
    # a shelf test scene has the shelf, the target and up to 9 objects: more than 8
    kinds = ("floor", "table", "shelf", "target_object", *["object"] * (MAX_BODIES - 4))
    poses = np.stack([make_transform(euler_to_matrix((0.0, 0.0, 0.05 * i)), (0.01 * i, 0, 0))
                      for i in range(MAX_BODIES)])  # body i: x = 1 cm * i, yaw 0.05 i rad
    f = featurise(poses, kinds, GTStateConfig().max_objects)
    assert f.shape == (GTStateConfig().features,) == ((MAX_BODIES - 2) * 18,)
    slots = f.reshape(MAX_BODIES - 2, 3, 6)
    for slot, i in enumerate(range(2, MAX_BODIES)):  # floor and table are left out, in order
        v = np.array([0.01 * i, 0.0, 0.0, 0.0, 0.0, 0.05 * i])
        assert np.allclose(slots[slot], [v, np.cos(v), np.sin(v)], atol=1e-6), slot


def test_actions_round_trip_through_poses():
    theta = 0.7
    R_pick = euler_to_matrix((math.pi, 0.0, theta))  # top-down, yawed
    T_pick = make_transform(R_pick, (0.4, -0.2, 0.034))
    T_place = make_transform(euler_to_matrix((0.3, -0.2, 1.1)), (0.5, 0.2, 0.18))
    a = action_of(T_pick, T_place)
    assert a[3] == pytest.approx(theta, abs=1e-6)
    P, d, Q = poses_of(a)
    assert np.allclose(P, T_pick, atol=1e-6) and np.allclose(Q, T_place, atol=1e-6)
    assert np.allclose(d, T_place[:3, 2], atol=1e-6)


def _block_scenes(rng, n):
    """Features of ``n`` scenes of a block at a random place and yaw in a 26 x 20 cm patch
    and a fixture elsewhere, and the action of a cup on the block's centre at a fixed
    height (40 mm) with its yaw, then a place above the fixture."""
    xs, ys = [], []
    for _ in range(n):
        x, y, yaw = rng.uniform(0.38, 0.64), rng.uniform(-0.35, -0.15), rng.uniform(-1, 1)
        fx, fy, fyaw = rng.uniform(0.4, 0.6), rng.uniform(0.1, 0.3), rng.uniform(-1, 1)
        block = make_transform(euler_to_matrix((0.0, 0.0, yaw)), (x, y, 0.02))
        fixture = make_transform(euler_to_matrix((0.0, 0.0, fyaw)), (fx, fy, 0.0))
        T_place = make_transform(euler_to_matrix((math.pi, 0.0, fyaw)), (fx, fy, 0.1))
        xs.append(featurise(np.stack([fixture, block]), ("fixture", "block"),
                            GTStateConfig().max_objects))
        ys.append(action_of(make_transform(euler_to_matrix((math.pi, 0.0, yaw)),
                                           (x, y, 0.04)), T_place))
    return np.stack(xs), np.stack(ys)


def test_the_pick_generalises_to_unseen_scenes_and_a_constant_height_stays_constant():
    # positions vary by a few cm, the pick height not at all: unstandardised features left
    # the 100-demo block-insertion net 84 mm off on test picks, and a deviation of 1 m for
    # the constant height put the cup 28 mm above the block
    rng = np.random.default_rng(3)
    (x, y), (xt, yt) = _block_scenes(rng, 100), _block_scenes(rng, 20)
    with torch.random.fork_rng():
        torch.manual_seed(0)
        model = GTStateMLP()
    # 500 steps: 0.65 mm median across, 0.014 mm in height (1500: 0.28 / 0.014; 2026-12-23)
    fit_gt_state(model, x, y, GTStateTrainConfig(steps=500), np.random.default_rng(0))
    err = np.abs(model.act(torch.from_numpy(xt)).numpy() - yt)
    assert np.median(err[:, :2]) < 0.01  # metres, across the block
    assert err[:, 2].max() < 1e-4  # 0.1 mm


@pytest.fixture(scope="module")
def five_demos(tmp_path_factory):
    out = tmp_path_factory.mktemp("gt") / "block5"
    assert gen_main(block_args(out, n=5, shard=5)) == 0
    return out


@pytest.mark.parametrize("chain", [1, pytest.param(3, marks=pytest.mark.slow)])  # 3: 26 s
def test_both_variants_overfit_five_demos(five_demos, chain):
    cfg = GTStateConfig(steps=chain)
    store = open_store(five_demos, mode="r")
    x, y, _ = collect_pairs(store, sorted(committed_episodes(store)), cfg, progress=False)
    assert len(x) == 5
    with torch.random.fork_rng():
        torch.manual_seed(0)
        model = GTStateMLP(cfg)
    X = torch.from_numpy(x)
    fit_gt_state(model, x, y, GTStateTrainConfig(steps=1), np.random.default_rng(0))
    before = float(((model.act(X).numpy() - y) ** 2 / model.std.numpy() ** 2).mean())
    losses = fit_gt_state(model, x, y, GTStateTrainConfig(steps=3000, lr=1e-3),
                          np.random.default_rng(0))
    after = float(((model.act(X).numpy() - y) ** 2 / model.std.numpy() ** 2).mean())
    assert after <= 0.1 * before  # the chosen actions' error falls by at least 90%
    assert np.mean(losses[-20:]) < np.mean(losses[:20])


def test_train_and_evaluate_gt_state(five_demos, tmp_path, capsys):
    ckpt, rows_csv = tmp_path / "gt.pt", tmp_path / "rows.csv"
    assert bench_main(["train", "--method", "gt-state", "--data", str(five_demos),
                       "--steps", "20", "--out", str(ckpt), "--no-progress"]) == 0
    assert "gt-state: 5 successful attempts from 5 stored episodes" in capsys.readouterr().out
    model, meta = load_gt_state(ckpt)
    assert meta["training"]["n_demos"] == 5 and model.cfg.steps == 3
    losses = read_loss_log(loss_log_path(ckpt))  # every step's NLL, beside the checkpoint
    assert len(losses) == 20
    assert np.mean(losses) == pytest.approx(meta["metrics"]["first_loss"])  # first 20 steps
    assert bench_main(["evaluate", "--method", "gt-state", "--task", "block-insertion",
                       "--episodes", "1", "--checkpoint", str(ckpt), "--out", str(rows_csv),
                       "--no-progress"]) == 0
    row = next(csv.DictReader(rows_csv.open()))
    assert row["method"] == "gt-state" and row["n_demos"] == "5" and row["success"] in ("0", "1")


def test_the_loss_curve_goes_to_tensorboard_too(five_demos, tmp_path, capsys):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    ckpt, tb = tmp_path / "gt.pt", tmp_path / "tb"
    assert bench_main(["train", "--method", "gt-state", "--data", str(five_demos),
                       "--steps", "12", "--out", str(ckpt), "--tensorboard", str(tb),
                       "--no-progress"]) == 0
    events = EventAccumulator(str(tb / "gt"))
    events.Reload()
    scalars = events.Scalars("loss/train")
    assert [s.step for s in scalars] == list(range(12))
    assert np.allclose([s.value for s in scalars], read_loss_log(loss_log_path(ckpt)),
                       rtol=1e-6)  # the same curve as the CSV (float32 in the event file)
