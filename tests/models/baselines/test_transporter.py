"""TransporterNet-SE(3): correlation, turned crops, the action space, augmentation, training."""

import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from p2p_data.geometry import (
    euler_to_matrix,
    make_transform,
    rotation_angle_deg,
    rotation_angle_rad,
)
from p2p_models.baselines.heightmap import HeightmapConfig
from p2p_models.baselines.transporter import (
    TransporterConfig,
    TransporterSE3,
    correlate,
    rotation_grid,
)
from p2p_models.baselines.transporter_labels import (
    crop_at,
    label_of,
    poses_of,
    project_pick,
    se2_transform,
    top_down,
    warp_image,
)
from p2p_models.baselines.transporter_training import (
    ActionSample,
    TransporterTrainConfig,
    action_loss,
    augmented,
    fit_transporter,
    sample_label,
)

SMALL_MAP = HeightmapConfig(x_range=(0.0, 0.3), y_range=(0.0, 0.4), cell=0.005)


def test_fft_correlation_equals_direct_cross_correlation():
    g = torch.Generator().manual_seed(0)
    key, q = torch.randn(3, 20, 24, generator=g), torch.randn(5, 3, 8, 8, generator=g)
    out = correlate(key, q)
    assert out.shape == (5, 20, 24)
    direct = torch.zeros(5, 20, 24)
    kp = F.pad(key, (4, 4, 4, 4))
    for i in range(20):
        for j in range(24):  # out[r, p] = sum_o q[r, :, o + 4] key[:, p + o]
            direct[:, i, j] = (q * kp[:, i:i + 8, j:j + 8]).sum((1, 2, 3))
    assert torch.allclose(out, direct, atol=1e-4)


def test_regression_inputs_are_centred_channelwise_correlations_at_the_window():
    torch.manual_seed(0)
    m = TransporterSE3(TransporterConfig(crop=16, channels=4, window=2, features=2,
                                         head_channels=3))
    c = m.cfg
    key = torch.randn(c.out_channels, 30, 40)
    q = torch.randn(c.out_channels, c.crop_in, c.crop_in)
    seen = []
    for head in m.heads:
        head.register_forward_hook(lambda mod, inp, out: seen.append(inp[0].detach()))
    r, ij = torch.tensor([3, 5]), (12, 20)
    out = m.regress(key, q, r, ij, 2)
    assert out.shape == (3, 2, 5, 5)
    k_c = key[c.features:] - key[c.features:].mean((1, 2), keepdim=True)
    turned = m.turned(q[c.features:] - q[c.features:].mean((1, 2), keepdim=True), r)
    for h in range(3):
        for e in range(c.head_channels):
            ch = h * c.head_channels + e
            full = correlate(k_c[ch][None], turned[:, ch][:, None]) / c.crop
            want = full[:, ij[0] - 2:ij[0] + 3, ij[1] - 2:ij[1] + 3]
            assert torch.allclose(seen[h][..., e], want, atol=1e-5)


def test_a_quarter_turn_maps_offsets_as_stated():
    g = rotation_grid(24, 16, 4)  # r = 1 is +90 degrees
    x = torch.randn(1, 1, 24, 24)
    out = F.grid_sample(x, g[1:2], mode="bilinear", align_corners=False)[0, 0]
    for oi in range(-8, 8):
        for oj in range(-8, 8):  # out[o] = in[Rz(-90) o] = in[(oj, -oi)]
            assert out[8 + oi, 8 + oj] == pytest.approx(float(x[0, 0, 12 + oj, 12 - oi]),
                                                        abs=1e-5)


def _l_height(cfg: HeightmapConfig, T_world_l: np.ndarray) -> np.ndarray:
    """A 4 cm tall L (arms 80 x 30 mm along its x and y) drawn into an empty map."""
    rows, cols = cfg.shape
    ii, jj = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    xy = cfg.centre_of(np.stack([ii.ravel(), jj.ravel()], 1))
    local = (xy - T_world_l[:2, 3]) @ T_world_l[:2, :2]
    x, y = local[:, 0], local[:, 1]
    inside = ((x >= 0) & (x <= 0.08) & (y >= 0) & (y <= 0.03)) | \
             ((x >= 0) & (x <= 0.03) & (y >= 0) & (y <= 0.08))
    return (0.04 * inside).reshape(rows, cols).astype(np.float32)


def test_the_label_of_a_turned_object_is_where_raw_correlation_peaks():
    """Conventions agree: the label of a pick and place that turn an L by +30 degrees is the
    cell and angle where its turned crop matches the L in its new pose."""
    cfg = SMALL_MAP
    T_l0 = make_transform(translation=(0.06, 0.08, 0.0))
    T_pick = make_transform(top_down(0.3), (0.075, 0.10, 0.034))
    R = euler_to_matrix((0.0, 0.0, math.radians(30)))
    p = T_pick[:3, 3]
    M = make_transform(R, p - R @ p + (0.09, 0.16, 0.0))  # turn about the pick, then shift
    T_place = M @ T_pick
    before, after = _l_height(cfg, T_l0), _l_height(cfg, M @ T_l0)
    lab = label_of(T_pick, T_place, before, cfg, 18, 36)
    assert lab.place_bin == 3 and lab.pick_ij == tuple(cfg.cell_of(T_pick[:3, 3])[0])
    crop = torch.from_numpy(crop_at(before[None], lab.pick_ij, 48))
    turned = F.grid_sample(crop[None].expand(36, -1, -1, -1), rotation_grid(48, 32, 36),
                           align_corners=False)
    scores = correlate(torch.from_numpy(after[None]), turned)
    r, i, j = np.unravel_index(int(scores.argmax()), tuple(scores.shape))
    assert (r, i, j) == (lab.place_bin, *lab.place_ij)


def test_labels_and_poses_round_trip_within_the_grid():
    cfg = HeightmapConfig()
    height = np.full(cfg.shape, 0.04, np.float32)
    tilt = euler_to_matrix((0.2, -0.1, 0.4))  # a pick that is not top-down
    T_pick = make_transform(tilt @ top_down(2.0), (0.41, -0.22, 0.034))
    T_place = make_transform(euler_to_matrix((0.3, -0.25, 1.2)), (0.55, 0.21, 0.19))
    P, Q = project_pick(T_pick, T_place)
    assert np.allclose(P[:3, 2], [0, 0, -1]) and np.allclose(P[:3, 3], T_pick[:3, 3])
    assert np.allclose(Q @ np.linalg.inv(P), T_place @ np.linalg.inv(T_pick))  # same motion
    lab = label_of(T_pick, T_place, height, cfg, 18, 36)
    assert lab.pick_depth == pytest.approx(0.04 - 0.034)
    P2, Q2 = poses_of(lab.pick_ij, lab.pick_bin, lab.place_ij, lab.place_bin, lab.z, lab.roll,
                      lab.pitch, height, cfg, 18, 36, lab.pick_depth)
    half = cfg.cell / 2 + 1e-9
    assert np.abs(P2[:3, 3] - P[:3, 3]).max() <= half and abs(Q2[2, 3] - Q[2, 3]) < 1e-9
    assert np.abs(Q2[:2, 3] - Q[:2, 3]).max() <= half
    assert rotation_angle_rad(P2[:3, :3], P[:3, :3]) <= np.radians(5.0) + 1e-6  # half a pick bin
    R_m2, R_m = Q2[:3, :3] @ P2[:3, :3].T, Q[:3, :3] @ P[:3, :3].T
    assert rotation_angle_rad(R_m2, R_m) <= np.radians(5.0) + 1e-6  # half a place bin
    assert label_of(T_pick, make_transform(translation=(2.0, 0, 0)), height, cfg, 18, 36) \
        is None


def test_augmentation_moves_the_image_and_the_action_together():
    cfg = SMALL_MAP
    T_l = make_transform(euler_to_matrix((0, 0, 0.5)), (0.08, 0.12, 0.0))
    h = _l_height(cfg, T_l)
    image = np.concatenate([np.zeros((3, *cfg.shape), np.float32), h[None], h[None], h[None]])
    T_pick = make_transform(top_down(0.5), (*(T_l[:2, 3] + T_l[:2, :2] @ [0.015, 0.015]),
                                            0.034))
    T_place = make_transform(euler_to_matrix((0.1, 0.2, 0.3)), (0.2, 0.3, 0.1)) @ T_pick
    s = ActionSample(image, T_pick, T_place)
    rng = np.random.default_rng(3)
    moved = augmented(s, cfg, TransporterTrainConfig(max_shift=0.02), rng)
    T = moved.T_pick @ np.linalg.inv(T_pick)
    assert np.allclose(T[:3, 2], [0, 0, 1]) and abs(T[2, 3]) < 1e-12  # planar
    assert np.allclose(moved.T_place, T @ T_place)
    ij = cfg.cell_of(moved.T_pick[:3, 3])[0]
    assert moved.image[3, ij[0], ij[1]] == pytest.approx(0.04)  # still on the L
    expect = warp_image(image, cfg, T)
    assert np.array_equal(moved.image, expect)
    assert np.isclose(h.sum(), moved.image[3].sum(), rtol=0.05)  # nothing fell off


def test_se2_transform_turns_about_the_map_centre():
    T = se2_transform(SMALL_MAP, math.pi / 2, np.zeros(2))
    assert np.allclose(T @ [0.15, 0.2, 0.0, 1.0], [0.15, 0.2, 0.0, 1.0])
    assert np.allclose(T @ [0.25, 0.2, 0.0, 1.0], [0.15, 0.3, 0.0, 1.0])


def _tiny_model() -> TransporterSE3:
    torch.manual_seed(0)
    return TransporterSE3(TransporterConfig(crop=16, channels=4, window=2))


def _one_sample() -> tuple[ActionSample, np.ndarray]:
    """An L and, 0.15-0.2 m away, its target: the L turned by (0.2, -0.1, 60 deg), half as
    tall; the action that moves the one onto the other, 0.12 m up; and the map's height."""
    cfg = SMALL_MAP
    T_l = make_transform(translation=(0.06, 0.08, 0.0))
    T_pick = make_transform(top_down(0.0), (0.075, 0.10, 0.034))
    T_place = make_transform(euler_to_matrix((0.2, -0.1, math.radians(60)))) @ T_pick
    T_place[:3, 3] = (0.21, 0.27, 0.12)
    M = T_place @ np.linalg.inv(T_pick)
    M[:3, :3] = euler_to_matrix((0.0, 0.0, math.radians(60)))
    M[2, 3] = 0.0
    h = _l_height(cfg, T_l) + 0.5 * _l_height(cfg, M @ T_l)
    image = np.concatenate([np.zeros((3, *cfg.shape), np.float32), h[None], h[None], h[None]])
    return ActionSample(image, T_pick, T_place), h


def test_one_sample_is_learned_and_acted_on():
    from p2p_models.baselines.heightmap import Heightmap
    from p2p_models.baselines.transporter_policy import act

    cfg = SMALL_MAP
    s, h = _one_sample()
    T_pick, T_place, image = s.T_pick, s.T_place, s.image
    colour = np.zeros((*cfg.shape, 3), np.float32)
    model = _tiny_model()
    lab = sample_label(s, model, cfg)
    loss, parts = action_loss(model, image, lab, cfg)
    assert set(parts) == {"pick", "place", "regress"} and torch.isfinite(loss)
    losses = fit_transporter(model, [s], cfg, TransporterTrainConfig(steps=300, lr=3e-3,
                                                                     augment=False),
                             np.random.default_rng(0))
    assert np.mean(losses[-10:]) <= 0.1 * np.mean(losses[:10])
    P, d, Q = act(model, Heightmap(h, colour, np.ones(cfg.shape, bool), cfg))
    assert np.abs(P[:2, 3] - T_pick[:2, 3]).max() <= cfg.cell
    assert np.abs(Q[:2, 3] - T_place[:2, 3]).max() <= cfg.cell
    assert abs(Q[2, 3] - T_place[2, 3]) < 0.01 and np.allclose(d, Q[:3, 2])
    assert rotation_angle_deg(Q[:3, :3] @ P[:3, :3].T, T_place[:3, :3] @ T_pick[:3, :3].T) < 8.0


def test_actions_outside_the_map_are_refused():
    s = ActionSample(np.zeros((6, *SMALL_MAP.shape), np.float32),
                     make_transform(top_down(0.0), (0.1, 0.1, 0.03)),
                     make_transform(top_down(0.0), (0.9, 0.1, 0.03)))
    with pytest.raises(ValueError, match="outside the heightmap"):
        fit_transporter(_tiny_model(), [s], SMALL_MAP, TransporterTrainConfig(steps=1),
                        np.random.default_rng(0))
