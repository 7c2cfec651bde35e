"""The affordance training loop: demonstrations rank their label first; attempts score one
pixel, and with ``attempt_map`` their untried pixels as weighted negatives; the same
Generator gives the same run."""

import numpy as np
import pytest
import torch

from p2p_models.pick2place.affordance import AffordanceConfig, AffordanceModel
from p2p_models.pick2place.training import (
    AffordanceTrainConfig,
    MapSample,
    sample_loss,
    train_affordance,
)

CFG = AffordanceConfig(view_channels=8, object_channels=8, kernels=2, tsdf_resolution=16)


def _scene(pit_uv, h=32, w=40):
    """A floor 0.6 m away with a 6 x 6 px pit 5 cm deep whose corner is at ``pit_uv``."""
    d = np.full((h, w), 0.6, np.float32)
    u, v = pit_uv
    d[v:v + 6, u:u + 6] = 0.65
    return torch.from_numpy(d)


def _volume(seed):
    g = torch.Generator().manual_seed(seed)
    return torch.rand(16, 16, 16, generator=g) * 2 - 1


def _demo(pit_uv, vol_seed, neg_seeds=(7, 8)):
    depth = _scene(pit_uv)
    negs = torch.stack([_volume(s) for s in neg_seeds])
    return MapSample(depth, _volume(vol_seed), (pit_uv[0] + 3, pit_uv[1] + 3), 1.0, True,
                     negs, torch.stack([_scene((2, 2))]))


def _model():
    with torch.random.fork_rng():
        torch.manual_seed(0)
        return AffordanceModel(CFG)


def test_demonstrations_are_ranked_first_over_their_negatives():
    buffer = [_demo((8, 10), 1), _demo((25, 18), 1)]
    model = _model()
    losses = train_affordance(model, buffer, AffordanceTrainConfig(steps=150, batch=2,
                                                                   lr=3e-3,
                                                                   roll_augment=False),
                              np.random.default_rng(0))
    assert np.mean(losses[-10:]) < 0.3 * np.mean(losses[:10])
    with torch.no_grad():
        for s in buffer:
            maps = model.scores(s.depth[None], torch.cat([s.volume[None], s.neg_volumes]))[0]
            y, x = divmod(int(maps[0].argmax()), maps.shape[-1])
            assert abs(x - s.uv[0]) <= 2 and abs(y - s.uv[1]) <= 2
            assert maps[0].max() > maps[1:].max()  # wrong orientations rank below


def test_an_attempt_is_the_cross_entropy_of_its_pixel_alone():
    model = _model()
    s = MapSample(_scene((8, 10)), _volume(1), (11, 13), 0.0, False, torch.zeros(0, 16, 16, 16),
                  torch.zeros(0, 32, 40))
    logit = model.scores(s.depth[None], s.volume[None])[0, 0, 13, 11]
    expected = torch.nn.functional.softplus(logit)  # BCE with target 0
    assert sample_loss(model, s).item() == pytest.approx(expected.item(), rel=1e-5)


def _attempt(pit_uv, reward, uv=None):
    u, v = pit_uv
    return MapSample(_scene(pit_uv), _volume(1), uv or (u + 3, v + 3), reward, False,
                     torch.zeros(0, 16, 16, 16), torch.zeros(0, 32, 40))


def test_an_attempts_untried_pixels_count_as_negatives_with_their_weight():
    model, s = _model(), _attempt((8, 10), 1.0)
    m = model.scores(s.depth[None], s.volume[None])[0, 0]
    chosen = torch.nn.functional.softplus(-m[13, 11])  # BCE with target 1
    others = torch.nn.functional.softplus(m).sum() - torch.nn.functional.softplus(m[13, 11])
    expected = chosen + 0.25 * others / (m.numel() - 1)
    assert sample_loss(model, s, attempt_map=0.25).item() == pytest.approx(expected.item(),
                                                                            rel=1e-5)
    assert sample_loss(model, s).item() == pytest.approx(chosen.item(), rel=1e-5)


def test_with_the_untried_pixels_as_negatives_a_success_ranks_first_in_its_map():
    buffer = [_attempt((8, 10), 1.0), _attempt((25, 18), 1.0)]
    model = _model()
    train_affordance(model, buffer, AffordanceTrainConfig(steps=150, batch=2, lr=3e-3,
                                                          attempt_map=0.5),
                     np.random.default_rng(0))
    with torch.no_grad():
        for s in buffer:
            m = model.scores(s.depth[None], s.volume[None])[0, 0]
            y, x = divmod(int(m.argmax()), m.shape[-1])
            assert abs(x - s.uv[0]) <= 2 and abs(y - s.uv[1]) <= 2


def test_a_negative_attempt_map_weight_is_a_config_error():
    with pytest.raises(ValueError, match="attempt_map must be >= 0"):
        AffordanceTrainConfig(attempt_map=-0.1)


def test_the_same_generator_gives_the_same_run():
    runs = []
    for _ in range(2):
        runs.append(train_affordance(_model(), [_demo((8, 10), 1)],
                                     AffordanceTrainConfig(steps=3, batch=2),
                                     np.random.default_rng(4)))
    assert runs[0] == runs[1]


def test_an_empty_buffer_is_a_clear_error():
    with pytest.raises(ValueError, match="no training samples"):
        train_affordance(_model(), [], AffordanceTrainConfig(steps=1), np.random.default_rng(0))


def _pooled(pit_uv, vol_seed):
    """A demo whose pool holds three views (pits elsewhere) and three volumes; the pairs
    (0, 0) and (2, *) are not negatives, nor volume 0 in the demo's own view."""
    from p2p_models.pick2place.training import NegativePool

    s = _demo(pit_uv, vol_seed)
    views = torch.stack([_scene(uv) for uv in ((2, 2), (30, 20), (15, 3))])
    vols = torch.stack([_volume(k) for k in (11, 12, 13)])
    pair_ok = torch.tensor([[False, True, True], [True, True, True], [False, False, False]])
    pool = NegativePool(views, vols, pair_ok, torch.tensor([False, True, True]))
    return MapSample(s.depth, s.volume, s.uv, 1.0, True, s.neg_volumes, s.neg_depths, pool)


def test_mining_adds_the_pool_s_highest_scoring_wrong_pairs_only():
    from p2p_models.pick2place.training import mine_negatives

    model, samples = _model(), [_pooled((8, 10), 1)]
    mine_negatives(model, samples, k_pairs=2, k_volumes=1)
    s = samples[0]
    assert (len(s.neg_depths), len(s.neg_volumes)) == (1, 2)  # the drawn ones stay
    assert (len(s.mined_depths), len(s.mined_volumes)) == (2 + 1, 2 + 1)
    with torch.no_grad():
        best = torch.stack([torch.stack([model.scores(s.pool.depths[j:j + 1],
                                                      s.pool.volumes[k:k + 1],
                                                      upsample=False).max()
                                         for k in range(3)]) for j in range(3)])
        own = model.scores(s.depth[None], s.pool.volumes, upsample=False)[0]
        own = own.flatten(1).max(1).values
    best[~s.pool.pair_ok] = -torch.inf
    order = torch.argsort(best.flatten(), descending=True)[:2].tolist()
    for m, flat in enumerate(order):
        j, k = divmod(flat, 3)
        assert torch.equal(s.mined_depths[m], s.pool.depths[j])
        assert torch.equal(s.mined_volumes[m], s.pool.volumes[k])
    assert torch.equal(s.mined_depths[2], s.depth)  # the best wrong volume in its own view
    assert torch.equal(s.mined_volumes[2], s.pool.volumes[1 + int(own[1:].argmax())])
    mine_negatives(model, samples, k_pairs=2, k_volumes=1)  # again: replaced, not piled up
    assert len(samples[0].mined_depths) == 3


def test_pair_scores_are_the_diagonal_of_all_pairs():
    model = _model()
    depths = torch.stack([_scene((8, 10)), _scene((20, 5))])
    vols = torch.stack([_volume(1), _volume(2)])
    with torch.no_grad():
        every = model.scores(depths, vols)
        pairs = model.pair_scores(depths, vols)
    assert torch.allclose(pairs[0], every[0, 0], atol=1e-5)
    assert torch.allclose(pairs[1], every[1, 1], atol=1e-5)


def test_pair_errors_match_orientation_error_for_every_pair():
    from types import SimpleNamespace

    from p2p_data.geometry import random_rotation
    from p2p_models.pick2place.labels import orientation_error
    from p2p_models.pick2place.training import pair_errors

    rng = np.random.default_rng(3)
    dirs = rng.normal(size=(4, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    grasps = []
    for R in random_rotation(rng, 3):
        T = np.eye(4)
        T[:3, :3] = R
        grasps.append(SimpleNamespace(T_world_G=T))
    R0, Rg = random_rotation(rng), random_rotation(rng)
    got = pair_errors(SimpleNamespace(directions=dirs, grasps=grasps), R0, Rg)
    want = [[orientation_error(d, g.T_world_G[:3, :3], R0, Rg) for g in grasps] for d in dirs]
    np.testing.assert_allclose(got, want, atol=1e-6)


def test_fitting_stops_on_the_held_out_plateau_and_keeps_the_best_weights():
    from p2p_models.pick2place.training import fit_affordance, heldout_loss
    from p2p_models.plateau import PlateauConfig

    train, held = [_pooled((8, 10), 1), _pooled((25, 18), 1)], [_pooled((14, 6), 1)]
    model = _model()
    losses, watch = fit_affordance(
        model, train, held, AffordanceTrainConfig(batch=2, roll_augment=False, mine_every=20),
        PlateauConfig(max_steps=400, eval_every=20, patience=3, smooth=1),
        np.random.default_rng(0))
    steps = [s for s, _ in watch.curve]
    assert steps[0] == 0 and steps[-1] == len(losses) and len(losses) <= 400
    best = min(watch.curve, key=lambda t: t[1])
    assert watch.best_step == best[0]
    # the restored weights are the best evaluation's: their held-out loss is its loss
    assert heldout_loss(model, held) == pytest.approx(best[1], rel=1e-4)
    if len(losses) < 400:
        assert watch.summary(len(losses))["stopped"] == "plateau"


def test_roll_augmentation_turns_image_and_volume_the_same_way():
    """A view turned about its axis is the same scene: the depth image and the object's
    volume (in the view's axes: x along u, y along v) must turn alike."""
    from p2p_models.object.tsdf import rotate_tsdf
    from p2p_models.pick2place.training import _rz, roll_images, rolled_sample

    r, c = 16, 7.5
    vol = torch.ones(r, r, r)
    vol[7, 7, 12] = -1.0  # a blob 4.5 voxels along +x (index order z, y, x)
    turned = rotate_tsdf(vol, torch.from_numpy(_rz(90.0)).float()[None])[0]
    _, y, x = np.unravel_index(int(turned.argmin()), turned.shape)
    assert (round(x - c), round(y - c)) == (0, 4)  # +x went to +y
    img = torch.zeros(1, 15, 15)
    img[0, 7, 12] = 1.0  # 5 px along +u
    v, u = np.unravel_index(int(roll_images(img, 90.0)[0].argmax()), (15, 15))
    assert (u - 7, v - 7) == (0, 5)  # +u went to +v
    s = _demo((8, 10), 1)
    turned_s = rolled_sample(s, 90.0)
    h, w = s.depth.shape
    du, dv = s.uv[0] - (w - 1) / 2, s.uv[1] - (h - 1) / 2
    assert turned_s.uv == (int(np.rint((w - 1) / 2 - dv)), int(np.rint((h - 1) / 2 + du)))


def test_a_mining_pass_mines_at_most_its_share_of_the_samples(monkeypatch):
    from p2p_models.pick2place import training

    def mark(model, samples):
        samples[:] = [s + "*" for s in samples]

    monkeypatch.setattr(training, "mine_negatives", mark)
    samples = [f"s{i}" for i in range(10)]
    hook = training.mining(None, samples, every=100, at_most=3, rng=np.random.default_rng(0))
    assert not hook(50) and samples == [f"s{i}" for i in range(10)]  # no pass due
    assert not hook(100)
    assert sum(s.endswith("*") for s in samples) == 3  # three mined, written back in place
    assert sorted(s.rstrip("*") for s in samples) == sorted(f"s{i}" for i in range(10))
    every = training.mining(None, samples, every=100, at_most=10, rng=np.random.default_rng(1))
    every(200)
    assert all(s.endswith("*") for s in samples)  # no more than at_most: all of them
    with pytest.raises(ValueError, match="needs an rng"):
        training.mining(None, samples, every=100, at_most=3)



def test_an_occupied_view_fills_the_goal_s_hole_and_leaves_the_rest():
    """A 40 mm box seated in a 20 mm deep pit 0.4 m away: each view with the goal taken
    has no pixel of the pit deeper than the rim (sunk by at most half its height, the box
    reaches the rim at least) and none in front of the box's seated top; the floor
    around is unchanged; n = 0 gives none."""
    from types import SimpleNamespace

    from p2p_data.camera import Intrinsics
    from p2p_models.pick2place.training import occupied_views

    intr = Intrinsics.from_fov(160, 120, 60.0)
    depth = np.full((120, 160), 0.4, np.float32)
    half = 0.02 / 0.4 * intr.fx  # px half width of a 4 cm pit
    pit = (slice(int(intr.cy - half) + 1, int(intr.cy + half)),
           slice(int(intr.cx - half) + 1, int(intr.cx + half)))
    depth[pit] = 0.42
    g = np.arange(-0.02, 0.02001, 0.001)  # the pit's width: the box fills it
    z = np.arange(-0.019, 0.0191, 0.002)
    inside = np.stack(np.meshgrid(g, g, z, indexing="ij"), -1).reshape(-1, 3)
    c = SimpleNamespace(tsdf=SimpleNamespace(inside_points=lambda: inside), intrinsics=intr)
    lab = SimpleNamespace(T_world_V=np.eye(4), depth=depth)
    T_goal = np.eye(4)
    T_goal[2, 3] = 0.40  # the box spans 0.381-0.419 m: seated on the pit's floor
    views = occupied_views(c, lab, T_goal, 5, np.random.default_rng(0))
    assert views.shape == (5, 120, 160)
    for v in views:
        assert v[pit].max() <= 0.4 + 1e-6 and v[pit].min() >= 0.381 - 1e-6
        far = np.ones_like(depth, bool)
        far[pit[0].start - 3:pit[0].stop + 3, pit[1].start - 3:pit[1].stop + 3] = False
        assert np.array_equal(v[far], depth[far])
    assert occupied_views(c, lab, T_goal, 0, np.random.default_rng(0)).shape == (0, 120, 160)
