"""Heightmaps fused from captures: known boxes have their heights where they stand."""


import dataclasses

import numpy as np
import pytest

from p2p_data.geometry import euler_to_matrix, make_transform
from p2p_data.sim.captures import CaptureConfig, capture
from p2p_data.sim.world import SimConfig, SimEnv
from p2p_models.baselines.heightmap import HeightmapConfig, fuse

BOXES = [((0.03, 0.04, 0.05), (0.40, -0.20, 0.05), 0.0),  # top at 0.10 m
         ((0.05, 0.02, 0.02), (0.60, 0.20, 0.02), 0.6)]  # top at 0.04 m, yawed


@pytest.fixture(scope="module")
def box_map():
    cfg = HeightmapConfig()
    with SimEnv(SimConfig(renderer="tiny")) as env:
        env.add_box((0.5, 0.6, 0.025), make_transform(translation=(0.5, 0.0, -0.025)))
        for half, centre, yaw in BOXES:
            env.add_box(half, make_transform(euler_to_matrix((0.0, 0.0, yaw)), centre),
                        rgba=(0.9, 0.1, 0.1, 1.0))
        caps = capture(env, (0.5, 0.0, 0.08), CaptureConfig())
    return fuse(caps, cfg), cfg, caps


def _inside(cfg: HeightmapConfig, half, centre, yaw, margin: float) -> np.ndarray:
    rows, cols = cfg.shape
    ii, jj = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    xy = cfg.centre_of(np.stack([ii.ravel(), jj.ravel()], 1)) - np.array(centre[:2])
    c, s = np.cos(yaw), np.sin(yaw)
    local = xy @ np.array([[c, -s], [s, c]])  # world offsets into the box frame
    ok = (np.abs(local[:, 0]) <= half[0] - margin) & (np.abs(local[:, 1]) <= half[1] - margin)
    return ok.reshape(rows, cols)


def test_cells_and_centres_follow_the_grid_convention():
    cfg = HeightmapConfig()
    assert cfg.shape == (160, 320)
    assert np.allclose(cfg.centre_of((0, 0)), [0.25 + 0.0015625, -0.5 + 0.0015625])
    assert cfg.cell_of((0.2534, -0.4964)).tolist() == [[1, 1]]
    ij = np.array([[3, 7], [159, 319]])
    assert (cfg.cell_of(cfg.centre_of(ij)) == ij).all()


def _worst_box_error(hmap, cfg) -> float:
    """The largest height error (m) over the cells inside the boxes (a cell's margin)."""
    worst = 0.0
    for half, centre, yaw in BOXES:
        inner = _inside(cfg, half, centre, yaw, cfg.cell)
        assert inner.sum() > 100
        worst = max(worst, float(np.abs(hmap.height[inner] - (centre[2] + half[2])).max()))
    return worst


def test_known_boxes_have_their_heights_within_one_cell(box_map):
    hmap, cfg, _ = box_map
    assert _worst_box_error(hmap, cfg) <= cfg.cell
    anywhere = np.zeros(cfg.shape, bool)
    for half, centre, yaw in BOXES:
        inner = _inside(cfg, half, centre, yaw, cfg.cell)
        assert np.allclose(hmap.colour[inner].mean(0), [0.9, 0.1, 0.1], atol=0.15)
        anywhere |= _inside(cfg, half, centre, yaw, -3 * cfg.cell)
    table = ~anywhere
    assert np.abs(hmap.height[table]).max() <= cfg.cell  # the table top, z = 0
    assert hmap.observed.mean() > 0.8


@pytest.mark.parametrize("shift", [(0.01, 0.0, 0.0), (0.0, 0.01, 0.0), (0.0, 0.0, 0.01)])
def test_misregistered_captures_fail_the_box_heights(box_map, shift):
    """Negative control: every capture pose off by 1 cm puts the boxes' edges or tops off by
    more than a cell (3.125 mm)."""
    _, cfg, caps = box_map
    T = caps.T_world_cam.copy()
    T[:, :3, 3] += shift
    assert _worst_box_error(fuse(dataclasses.replace(caps, T_world_cam=T), cfg), cfg) > cfg.cell


def test_network_image_stacks_colour_and_height(box_map):
    hmap, _, _ = box_map
    img = hmap.image()
    assert img.shape == (6, 160, 320) and img.dtype == np.float32
    assert np.array_equal(img[3], hmap.height) and np.array_equal(img[5], hmap.height)
    assert np.array_equal(img[:3].transpose(1, 2, 0), hmap.colour)


def test_bad_bounds_are_refused():
    with pytest.raises(ValueError, match="x_range"):
        HeightmapConfig(x_range=(0.5, 0.2))
    with pytest.raises(ValueError, match="cell"):
        HeightmapConfig(cell=0.0)


def test_the_shelf_map_holds_the_side_table_and_the_shelf():
    from p2p_data.assets.object_library import ObjectLibrary
    from p2p_data.tasks import build_scene, observe
    from p2p_data.tasks.shelf_scene import TABLE_CENTRE, TABLE_HALF, TABLE_TOP, ShelfTaskConfig

    cfg = HeightmapConfig.for_task("shelf")
    assert cfg.shape == (192, 200)
    task = ShelfTaskConfig()
    with SimEnv(task.sim) as env:
        scene = build_scene(env, task, 1, ObjectLibrary("hull"))
        hmap = fuse(observe(scene).captures, cfg)
    corners = np.array(TABLE_CENTRE) + np.array([[-1, -1], [1, 1]]) * np.array(TABLE_HALF[:2])
    lo, hi = cfg.cell_of(corners)
    table = hmap.height[lo[0] + 2:hi[0] - 1, lo[1] + 2:hi[1] - 1]
    assert np.median(table) == pytest.approx(TABLE_TOP, abs=cfg.cell)  # the object stands on it
    front = cfg.cell_of([[0.0, 0.05]])[0]
    assert hmap.height[front[0], front[1]] > 0.7  # the shelf's roof, above its higher level
