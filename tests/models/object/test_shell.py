"""Shells: the oracle on analytic shapes, the data, the UNet and its checkpoints."""

import numpy as np
import pytest
import torch
import trimesh

from p2p_data.camera import Intrinsics, look_at
from p2p_data.errors import UserError
from p2p_models.object.shell import OracleShell, Shell, reconstruct, render_shell
from p2p_models.object.shell_data import (
    ShellDataConfig,
    crop,
    crop_window,
    make_samples,
    sample_rotation,
    stable_rotations,
    uncrop,
)
from p2p_models.object.shell_net import (
    LearnedShell,
    ShellNetConfig,
    ShellTrainConfig,
    ShellUNet,
    load_checkpoint,
    save_checkpoint,
    train_shell,
)
from p2p_models.object.tsdf import shell_tsdf

INTR = Intrinsics.from_fov(160, 120, 55.0)


def test_oracle_exit_depth_of_a_box_seen_face_on():
    box = trimesh.creation.box((0.06, 0.06, 0.04))  # top face at z = 0.02, bottom at -0.02
    cam = look_at((0.0, 0.0, 0.40), (0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0))
    shell = render_shell(box, INTR, cam)
    centre = shell.mask[55:65, 75:85]
    assert centre.all()
    assert np.allclose(shell.entry[55:65, 75:85], 0.38, atol=1e-5)
    assert np.allclose(shell.exit[55:65, 75:85], 0.42, atol=1e-5)
    # the same through the predictor interface, from the entry depth and the mask
    again = reconstruct(OracleShell(box, cam), shell.entry, shell.mask, INTR, cam)
    assert np.allclose(again.exit, shell.exit, atol=1e-6)
    assert (again.exit[~shell.mask] == 0).all()


def test_oracle_exit_of_a_sphere_matches_its_far_side():
    r, dist = 0.04, 0.35
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=r)
    cam = look_at((0.0, -dist, 0.0), (0.0, 0.0, 0.0))
    shell = render_shell(sphere, INTR, cam)
    front, back = shell.points()
    # every exit point lies on the sphere (within the mesh's facet error)
    centre = np.array([0.0, 0.0, dist])
    assert np.abs(np.linalg.norm(back - centre, axis=1) - r).max() < 1e-3
    assert np.abs(np.linalg.norm(front - centre, axis=1) - r).max() < 1e-3


def test_a_shell_is_cut_at_the_support_it_lies_on():
    """A box resting on z = 0 seen obliquely: its true shell keeps every exit under a cut
    2 mm below the plane; a shell whose back reaches 5 cm too deep is cut where each ray
    crosses the plane (exit points at the plane's height, none below), and a pixel whose
    entry is already below keeps its entry as exit."""
    from p2p_models.object.shell import clip_below
    box = trimesh.creation.box((0.06, 0.06, 0.04))
    box.apply_translation((0.0, 0.0, 0.02))  # resting on z = 0
    cam = look_at((0.0, -0.3, 0.25), (0.0, 0.0, 0.02))
    shell = render_shell(box, INTR, cam)
    same = clip_below(shell, -0.002)
    assert np.array_equal(same.exit, shell.exit) and same.entry is shell.entry
    deep = Shell(shell.entry, np.where(shell.mask, shell.exit + 0.05, 0.0).astype(np.float32),
                 shell.mask, INTR, cam)
    assert deep.points("world")[1][:, 2].min() < -0.03
    cut = clip_below(deep, 0.0)
    back = cut.points("world")[1]
    assert back[:, 2].min() > -1e-5
    # the cut is the ray's crossing of the plane: the true back (the box's bottom face)
    # lies on it where the ray leaves through the bottom, so there the cut restores it
    assert np.median(np.abs(cut.exit - shell.exit)[shell.mask]) < 1e-4
    assert (cut.exit[~shell.mask] == 0).all()
    assert (cut.exit >= cut.entry).all()
    high = clip_below(shell, 0.05)  # a plane over the whole box: exit = entry everywhere
    assert np.array_equal(high.exit[shell.mask], shell.entry[shell.mask])


def test_crop_and_uncrop_invert_within_the_image():
    img = np.arange(120 * 160, dtype=np.float32).reshape(120, 160)
    mask = np.zeros((120, 160), bool)
    mask[2:20, 140:159] = True  # near a corner: the window sticks out of the image
    tl = crop_window(mask, 32)
    window = crop(img, tl, 32)
    back = uncrop(window, tl, img.shape)
    assert np.array_equal(back[mask], img[mask])


@pytest.fixture(scope="module")
def tiny_samples():
    return make_samples(ShellDataConfig(objects=3, views=2, crop=64))


def test_samples_are_exact_shells(tiny_samples):
    s = tiny_samples
    assert s.entry.shape == (6, 64, 64) and len(s.names) == 6
    assert (s.exit[s.mask] >= s.entry[s.mask]).all() and (s.entry[~s.mask] == 0).all()
    again = make_samples(ShellDataConfig(objects=3, views=2, crop=64))
    assert again.entry.tobytes() == s.entry.tobytes()  # same seed, same bytes


def test_a_resting_box_lies_on_a_face_most_often_its_largest():
    box = trimesh.creation.box((0.10, 0.06, 0.02))
    rots, probs = stable_rotations(box)
    assert np.isclose(probs.sum(), 1.0) and len(rots) >= 3
    heights = [np.ptp((box.vertices @ R.T)[:, 2]) for R in rots]
    assert np.isclose(heights[int(np.argmax(probs))], 0.02)  # flat on its 10 x 6 face
    rng, widths = np.random.default_rng(0), []
    for _ in range(30):
        v = box.vertices @ sample_rotation(rng, (rots, probs)).T
        assert np.min(np.abs(np.ptp(v[:, 2]) - np.array([0.10, 0.06, 0.02]))) < 1e-9
        widths.append(np.ptp(v[:, 0]))
    assert np.ptp(widths) > 0.02  # turned about the vertical by a random yaw


def test_resting_is_the_default_and_differs_from_uniform_samples(tiny_samples):
    assert ShellDataConfig().orientation == "resting"
    uniform = make_samples(ShellDataConfig(objects=3, views=2, crop=64, orientation="uniform"))
    assert uniform.entry.shape == tiny_samples.entry.shape
    assert uniform.entry.tobytes() != tiny_samples.entry.tobytes()
    with pytest.raises(UserError, match="orientation must be one of uniform, resting"):
        ShellDataConfig(orientation="upright")


def test_unet_shapes_and_non_negative_thickness():
    net = ShellUNet(ShellNetConfig(width=4, levels=2))
    out = net(torch.randn(2, 2, 64, 64))
    assert out.shape == (2, 1, 64, 64) and (out >= 0).all()


def test_training_overfits_and_the_checkpoint_round_trips(tiny_samples, tmp_path):
    cfg = ShellTrainConfig(steps=80, batch=6, lr=5e-3, net=ShellNetConfig(width=8, levels=2),
                           data=ShellDataConfig(objects=3, views=2, crop=64))
    net, losses = train_shell(tiny_samples, cfg, progress=False)
    assert np.mean(losses[-10:]) < 0.5 * np.mean(losses[:10])
    path = tmp_path / "shell.pt"
    save_checkpoint(path, net, cfg, losses, tiny_samples, 1.0)
    back, back_cfg, ckpt = load_checkpoint(path)
    assert back_cfg == cfg and ckpt["train_objects"] == sorted(set(tiny_samples.names))
    x = torch.randn(1, 2, 64, 64)
    with torch.no_grad():
        assert torch.equal(net(x), back(x))
    learned = LearnedShell.from_checkpoint(path)
    e, m = tiny_samples.entry[0], tiny_samples.mask[0]
    exit_ = learned.predict_exit(e, m, tiny_samples.intrinsics(0))
    assert (exit_[m] >= e[m]).all() and (exit_[~m] == 0).all()
    # the learned shell feeds the same TSDF code as the oracle's
    shell = Shell(e, exit_, m, tiny_samples.intrinsics(0), np.eye(4))
    tsdf = shell_tsdf(shell)
    assert tsdf.values.shape == (32, 32, 32) and (tsdf.values < 0).sum() > 0


def test_a_checkpoint_from_before_the_orientation_option_reads_as_uniform(tiny_samples,
                                                                           tmp_path):
    cfg = ShellTrainConfig(steps=2, batch=2, net=ShellNetConfig(width=4, levels=2),
                           data=ShellDataConfig(objects=3, views=2, crop=64))
    net, losses = train_shell(tiny_samples, cfg, progress=False)
    path = tmp_path / "old.pt"
    save_checkpoint(path, net, cfg, losses, tiny_samples, 1.0)
    ckpt = torch.load(path, weights_only=False)
    del ckpt["config"]["data"]["orientation"]
    torch.save(ckpt, path)
    assert load_checkpoint(path)[1].data.orientation == "uniform"


def test_bad_checkpoints_are_clear_errors(tmp_path):
    with pytest.raises(UserError, match="train-shell"):
        load_checkpoint(tmp_path / "missing.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(UserError, match="not a readable checkpoint"):
        load_checkpoint(tmp_path / "junk.pt")


def test_framed_samples_fill_their_range_and_a_unet_checks_its_framing():
    from p2p_data.sim.object_view import mask_fill
    from p2p_models.object.shell_data import FRAMED_CROP, for_framing, view_intrinsics
    from p2p_models.object.shell_net import ShellTrainConfig, check_framing

    base = ShellDataConfig(objects=4, views=2)
    assert for_framing(base, None) == base
    cfg = for_framing(base, 0.7)
    assert cfg.fill == pytest.approx((0.6, 0.8)) and cfg.crop == FRAMED_CROP == 128
    framed, fixed = make_samples(cfg), make_samples(base)
    size = (view_intrinsics().height, view_intrinsics().width)
    fills = [mask_fill(uncrop(m, tl, size)) for m, tl in zip(framed.mask, framed.top_left,
                                                                    strict=True)]
    # about the drawn 60-80%; the smallest shapes (4-5 cm) stop at the nearest distance, 0.08 m
    assert 0.6 <= np.median(fills) <= 0.8 and 0.35 < min(fills) and max(fills) < 0.85
    assert framed.mask.sum() > 3 * fixed.mask.sum()  # the small synthetic shapes come closer
    framed_unet = ShellTrainConfig(data=cfg)
    check_framing(framed_unet, 0.7, "a.pt")
    check_framing(ShellTrainConfig(), None, "b.pt")
    with pytest.raises(UserError, match=r"trained on unframed views.*--fill 0\.7"):
        check_framing(ShellTrainConfig(), 0.7, "b.pt")
    with pytest.raises(UserError, match=r"framed to 0\.60-0\.80, but this task's object "
                                        r"view is unframed"):
        check_framing(framed_unet, None, "a.pt")
