"""The affordance model: overfits a labelled placement, is shift-equivariant, and tells
orientations apart where only one fits."""

import numpy as np
import pytest
import torch

from p2p_models.object.tsdf import rotate_tsdf
from p2p_models.pick2place.affordance import (
    AffordanceConfig,
    AffordanceModel,
    pixel_loss,
    view_inputs,
)

H, W = 120, 160


def _fit(model, depth, tsdfs, labels, steps, lr=3e-3):
    """Train on (orientation index, pixel) labels of one view; returns the last loss. On one
    thread: these few-step fits are chaotic, and a different summation order (2 threads)
    can change where they end up."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        return _steps(model, depth, tsdfs, labels, steps, lr)
    finally:
        torch.set_num_threads(threads)


def _steps(model, depth, tsdfs, labels, steps, lr):
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    for _ in range(steps):
        logits = model.scores(depth, tsdfs)
        loss = sum(pixel_loss(logits, 0, o, uv) for o, uv in labels)
        opt.zero_grad()
        loss.backward()
        opt.step()
    return float(loss.detach())


def _argmax(scores):
    i = int(scores.argmax())
    return i % scores.shape[-1], i // scores.shape[-1]


@pytest.fixture(scope="module")
def overfitted():
    with torch.random.fork_rng():
        torch.manual_seed(0)
        model = AffordanceModel()
    depth = torch.full((1, H, W), 0.6)
    depth[0, 48:72, 68:104] = 0.55  # a raised block on a flat support
    tsdf = torch.ones(1, 32, 32, 32)
    tsdf[0, 12:20, 12:20, 12:20] = -1.0  # a cube
    _fit(model, depth, tsdf, [(0, (86, 60))], steps=250)
    return model, depth, tsdf


def test_overfits_one_scene_and_object_within_two_pixels(overfitted):
    model, depth, tsdf = overfitted
    with torch.no_grad():
        u, v = _argmax(model.scores(depth, tsdf)[0, 0])
    assert abs(u - 86) <= 2 and abs(v - 60) <= 2


def test_a_shifted_view_shifts_the_argmax_by_as_much(overfitted):
    model, depth, tsdf = overfitted
    with torch.no_grad():
        u, v = _argmax(model.scores(depth, tsdf)[0, 0])
        shifted = torch.roll(depth, shifts=(8, -12), dims=(1, 2))  # multiples of the stride
        u2, v2 = _argmax(model.scores(shifted, tsdf)[0, 0])
    assert (u2 - u, v2 - v) == (-12, 8)


def test_the_orientation_decides_where_a_bar_fits():
    """Two slots, one along x and one along y; a bar fits the first only when it lies along
    x and the second only when turned 90 degrees (``R_object`` about the view axis)."""
    with torch.random.fork_rng():
        torch.manual_seed(1)
        model = AffordanceModel(AffordanceConfig())
    depth = torch.full((1, H, W), 0.60)
    depth[0, 56:64, 20:64] = 0.64  # slot along x, left
    depth[0, 30:90, 116:124] = 0.64  # slot along y, right
    bar = torch.ones(32, 32, 32)
    bar[12:20, 14:18, 6:26] = -1.0  # (z, y, x): long along x
    quarter = torch.tensor([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    tsdfs = rotate_tsdf(bar, torch.stack([torch.eye(3), quarter]))
    labels = [(0, (42, 60)), (1, (120, 60))]
    _fit(model, depth, tsdfs, labels, steps=300)
    with torch.no_grad():
        s = model.scores(depth, tsdfs)
    (u0, _), (u1, _) = _argmax(s[0, 0]), _argmax(s[0, 1])
    assert u0 < 80 < u1  # along x: the left slot; turned: the right one
    # and each orientation scores its own slot above the other orientation's
    assert s[0, 0, 60, 42] > s[0, 1, 60, 42] and s[0, 1, 60, 120] > s[0, 0, 60, 120]
    # the model matches shapes, not places: swap the slots and the choices swap with them
    swapped = torch.full((1, H, W), 0.60)
    swapped[0, 30:90, 36:44] = 0.64  # slot along y, now left
    swapped[0, 56:64, 96:140] = 0.64  # slot along x, now right
    with torch.no_grad():
        s = model.scores(swapped, tsdfs)
    (u0, _), (u1, _) = _argmax(s[0, 0]), _argmax(s[0, 1])
    assert u1 < 80 < u0


def test_view_inputs_mark_valid_pixels_and_centre_depth():
    depth = torch.tensor([[[0.0, 1.0], [1.2, 1.1]]])
    x = view_inputs(depth, 0.1)
    assert torch.equal(x[0, 0], torch.tensor([[0.0, 1.0], [1.0, 1.0]]))
    assert x[0, 1, 1, 1] == pytest.approx(0.0) and x[0, 1, 0, 0] == 0.0


def test_scores_pair_every_view_with_every_orientation():
    with torch.random.fork_rng():
        torch.manual_seed(0)
        model = AffordanceModel().eval()
        views, tsdfs = torch.rand(3, 48, 64) + 0.5, torch.rand(5, 32, 32, 32)
    with torch.no_grad():
        out = model.scores(views, tsdfs)
        assert out.shape == (3, 5, 48, 64)
        for v, k in ((0, 0), (2, 1), (1, 4)):  # each map is that one pair scored alone
            alone = model.scores(views[v:v + 1], tsdfs[k:k + 1])[0, 0]
            assert torch.allclose(out[v, k], alone, atol=1e-5), (v, k)
        assert not torch.equal(out[0, 0], out[0, 1])  # each orientation its own map


def test_a_decoder_pushed_all_negative_still_learns():
    """The collapse seen in a 1-demo run: every hidden decoder channel negative everywhere.
    With a plain ReLU the map is then constant and no layer gets a gradient; the model must
    keep a gradient, so that training can walk back out."""
    with torch.random.fork_rng():
        torch.manual_seed(0)
        model = AffordanceModel()
    with torch.no_grad():
        model.decoder[0].bias.fill_(-1e3)
    depth = torch.full((1, H, W), 0.6)
    depth[0, 48:72, 68:104] = 0.55
    logits = model.scores(depth, torch.rand(1, 32, 32, 32))
    pixel_loss(logits, 0, 0, (86, 60)).backward()
    for name, p in (("view", model.view.net[0][0].weight), ("decoder", model.decoder[0].weight)):
        assert float(p.grad.abs().max()) > 0, f"no gradient reaches the {name} layer"


@pytest.mark.parametrize("tilt_deg", [0.0, 5.0, 30.0])
def test_view_normals_of_a_tilted_plane_are_its_normal(tilt_deg):
    """A plane 0.4 m away turned ``tilt_deg`` about the view's y axis: every pixel whose
    neighbours see it has the normal (sin t, 0) in x, y; the border, whose neighbours are
    off the image, has none."""
    from p2p_models.pick2place.affordance import view_normals

    f, h, w = 103.92, 120, 160
    t = np.radians(tilt_deg)
    n = np.array([np.sin(t), 0.0, -np.cos(t)])
    v, u = np.mgrid[0:h, 0:w]
    rays = np.stack([(u - (w - 1) / 2) / f, (v - (h - 1) / 2) / f, np.ones((h, w))], axis=-1)
    depth = torch.from_numpy(-0.4 * np.cos(t) / (rays @ n))[None]
    got = view_normals(depth, f)[0].numpy()
    inner = got[:, 2:-2, 2:-2]
    np.testing.assert_allclose(inner[0], np.sin(t), atol=1e-6)
    np.testing.assert_allclose(inner[1], 0.0, atol=1e-6)
    assert np.all(got[:, 0, :] == 0) and np.all(got[:, :, -1] == 0)


def test_normals_are_zero_next_to_pixels_that_see_nothing():
    from p2p_models.pick2place.affordance import view_normals

    depth = torch.full((1, 20, 20), 0.5)
    depth[0, :, 10:] = 0.0
    got = view_normals(depth, 100.0)[0]
    assert torch.all(got[:, 3:-3, 3:8] == 0)  # flat, facing: (0, 0)
    assert torch.all(got[:, :, 8:] == 0)  # within 2 px of nothing, or nothing


def _decoder_bias_only(model, bias):
    """Zero the decoder's last convolution but for its bias: the map is the bias pattern."""
    last = model.decoder[-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.copy_(torch.as_tensor(bias, dtype=torch.float32))


@pytest.mark.parametrize("cell", [0, 5, 10, 15])
def test_subpixel_decoder_puts_each_channel_on_its_own_pixel_of_the_cell(cell):
    model = AffordanceModel(AffordanceConfig(subpixel=True)).eval()
    bias = np.zeros(16)
    bias[cell] = 1.0
    _decoder_bias_only(model, bias)
    with torch.no_grad():
        s = model.scores(torch.full((1, H, W), 0.6), torch.ones(1, 32, 32, 32))[0, 0]
    ys, xs = np.nonzero(s.numpy() == 1.0)
    assert len(ys) == (H // 4) * (W // 4)  # one pixel in every cell
    assert set(ys % 4) == {cell // 4} and set(xs % 4) == {cell % 4}


def test_a_bilinear_maps_argmax_sits_within_half_a_pixel_of_a_grid_node():
    """Why ``subpixel`` exists: whatever the decoder's grid holds, the upsampled map peaks
    at a pixel next to a node (u mod 4 in {1, 2}), so placements are 4 px apart."""
    model = AffordanceModel(AffordanceConfig()).eval()
    gen = torch.Generator().manual_seed(0)
    for _ in range(20):
        corr = torch.randn(1, model.cfg.kernels, H // 4, W // 4, generator=gen)
        with torch.no_grad():
            full = model._decode(corr, (H, W))[0, 0]
        near = (np.arange(W) % 4 >= 1) & (np.arange(W) % 4 <= 2)
        near_v = (np.arange(H) % 4 >= 1) & (np.arange(H) % 4 <= 2)
        assert full[near_v][:, near].max() == full.max()  # the border pixels only tie


def test_subpixel_grid_maxima_are_the_maps_maxima_per_cell():
    with torch.random.fork_rng():
        torch.manual_seed(1)
        model = AffordanceModel(AffordanceConfig(subpixel=True)).eval()
    depth = torch.rand(2, H, W) * 0.1 + 0.5
    tsdfs = torch.rand(3, 32, 32, 32) * 2 - 1
    with torch.no_grad():
        full = model.scores(depth, tsdfs)
        grid = model.scores(depth, tsdfs, upsample=False)
    assert full.shape == (2, 3, H, W) and grid.shape == (2, 3, H // 4, W // 4)
    pooled = torch.nn.functional.max_pool2d(full.reshape(6, 1, H, W), 4).reshape(grid.shape)
    assert torch.equal(pooled, grid)


def test_subpixel_model_overfits_a_label_off_the_grid_nodes():
    """A label at u mod 4 = 0, v mod 4 = 3, where no bilinear map can peak, is learnt to
    the pixel."""
    with torch.random.fork_rng():
        torch.manual_seed(0)
        model = AffordanceModel(AffordanceConfig(subpixel=True, object_stride=2))
    depth = torch.full((1, H, W), 0.6)
    depth[0, 48:72, 68:104] = 0.55
    tsdf = torch.ones(1, 32, 32, 32)
    tsdf[0, 12:20, 12:20, 12:20] = -1.0
    _fit(model, depth, tsdf, [(0, (84, 63))], steps=250)
    with torch.no_grad():
        assert _argmax(model.scores(depth, tsdf)[0, 0]) == (84, 63)


def test_object_stride_two_gives_the_same_kernel_grid():
    for r in (32, 48):
        kernels = [AffordanceModel(AffordanceConfig(tsdf_resolution=r, object_stride=s)).object(
            torch.zeros(2, r, r, r)) for s in (1, 2)]
        assert kernels[0].shape == kernels[1].shape == (2, 4, 16, r // 4, r // 4)
    with pytest.raises(ValueError, match="object_stride must be 1 or 2"):
        AffordanceConfig(object_stride=3)
