"""Scene representations: oracle and TSDF depth against the simulator on a box scene."""

import dataclasses

import numpy as np
import pytest

from p2p_data.camera import Intrinsics, depth_to_world_points, world_to_pixels
from p2p_data.geometry import make_transform
from p2p_data.sim.captures import CaptureConfig, capture
from p2p_data.sim.world import SimConfig, SimEnv
from p2p_models.scene.representation import OracleScene, TSDFScene, resized
from p2p_models.scene.views import composite_points, insertion_directions, view_pose

CENTRE = (0.0, 0.0, 0.05)
INTR = Intrinsics.from_fov(160, 120, 60.0)


@pytest.fixture(scope="module")
def box_scene():
    env = SimEnv(SimConfig(renderer="tiny"))
    env.add_plane(0.0)
    env.add_box((0.05, 0.04, 0.03), make_transform(translation=(0.0, 0.0, 0.03)))
    env.add_box((0.03, 0.03, 0.06), make_transform(translation=(0.12, 0.05, 0.06)))
    caps = capture(env, CENTRE, CaptureConfig())
    yield env, caps
    env.close()


def _held_out_views():
    dirs = insertion_directions((0.0, 0.0, -1.0), 50.0, 6, rng=np.random.default_rng(0))
    return [view_pose(CENTRE, d, 0.7) for d in dirs]


OBJECT_SHARE = 0.78
"""Least mean share (over the held-out views) of pixels on the boxes within 1 cm. Measured
0.851 (rays cast on the fused grid's zero-level mesh, :class:`TSDFScene`; 0.846-0.847 in 18
runs of open3d's own grid ray cast), and with capture poses shifted 1 cm along x 0.691, 1 cm
along y 0.577, 2 cm along x 0.590, 1 cm along z 0.564 (the negative control below; 0.545-0.698
with the grid ray cast): the floor alone cannot tell a misregistered TSDF, the boxes can."""


def _tsdf_scores(env, caps) -> tuple[list[float], list[float]]:
    """Per held-out view: the share of pixels within 1 cm of the truth, and the same share
    among pixels on the boxes (true surface above 5 mm); pixels the TSDF leaves empty count
    as wrong. Valid pixels: true surface point within 0.3 m of the scene centre."""
    scene = TSDFScene()
    scene.fit(caps)
    oracle = OracleScene(env.snapshot())
    every, boxes = [], []
    for T in _held_out_views():
        truth = oracle.render_depth(INTR, T)
        depth = scene.render_depth(INTR, T)
        points, uv = depth_to_world_points(truth, INTR, T)
        near = np.linalg.norm(points[:, :2] - np.asarray(CENTRE[:2]), axis=1) < 0.3
        u, v = uv[near].astype(int).T
        assert near.sum() > 3000  # a fair share of the image
        ok = np.abs(depth[v, u] - truth[v, u]) < 0.01
        every.append(float(ok.mean()))
        boxes.append(float(ok[points[near][:, 2] > 0.005].mean()))
    oracle.close()
    return every, boxes


def test_tsdf_render_is_within_a_centimetre_on_90_percent_of_pixels(box_scene):
    env, caps = box_scene
    every, boxes = _tsdf_scores(env, caps)
    # 97.8% on the worst view (95-96% in 18 runs of open3d's own grid ray cast, and once
    # 92.3%: that cast depended on the casts before it in the process)
    assert min(every) >= 0.90, every
    assert np.mean(boxes) >= OBJECT_SHARE, boxes


@pytest.mark.parametrize("shift", [(0.0, 0.01, 0.0), (0.02, 0.0, 0.0), (0.01, 0.0, 0.0),
                                   (0.0, 0.0, 0.01)])
def test_misregistered_captures_fail_the_tsdf_render_bound(box_scene, shift):
    """Negative control: the same check on captures whose poses are all shifted (a 1-2 cm
    calibration error) must fail; the all-pixel share alone passes a 1 cm y shift (0.93)."""
    env, caps = box_scene
    T = caps.T_world_cam.copy()
    T[:, :3, 3] += shift
    _, boxes = _tsdf_scores(env, dataclasses.replace(caps, T_world_cam=T))
    assert np.mean(boxes) < OBJECT_SHARE - 0.04, boxes


def test_oracle_renders_what_the_simulator_renders(box_scene):
    env, caps = box_scene
    oracle = OracleScene(env.snapshot())
    assert np.array_equal(oracle.render_depth(caps.intrinsics, caps.T_world_cam[3]),
                          caps.depth[3])
    small = oracle.render_depth(caps.intrinsics, caps.T_world_cam[3], 60, 80)
    assert small.shape == (60, 80)
    oracle.close()


def test_a_pixel_of_an_insertion_view_is_a_placement_position(box_scene):
    env, _ = box_scene
    oracle = OracleScene(env.snapshot())
    top = np.array([0.01, -0.01, 0.06])  # a point on the first box's top face
    for d in insertion_directions((0.0, 0.0, -1.0), 40.0, 16):
        T = view_pose(top, d, 0.5)
        assert np.allclose(T[:3, 2], d)
        uv, z = world_to_pixels(top[None], INTR, T)
        assert np.allclose(uv[0], [INTR.cx, INTR.cy]) and z[0] == pytest.approx(0.5)
        depth = oracle.render_depth(INTR, T)
        u, v = np.rint(uv[0]).astype(int)  # the pixel nearest the view's axis
        ray = np.array([(u - INTR.cx) / INTR.fx, (v - INTR.cy) / INTR.fy, 1.0])
        hit = T[:3, :3] @ (depth[v, u] * ray) + T[:3, 3]
        assert hit[2] == pytest.approx(0.06, abs=5e-4)  # on the box's top face
        assert np.linalg.norm(hit - top) < 0.006  # within a pixel's footprint of the axis
        back, _ = world_to_pixels(hit[None], INTR, T)
        assert np.allclose(back[0], [u, v], atol=1e-3)
    oracle.close()


def test_directions_stay_in_their_cone():
    axis = np.array([0.0, 1.0, 0.0])
    for rng in (None, np.random.default_rng(1)):
        d = insertion_directions(axis, 40.0, 16, rng=rng, max_z=0.0)
        assert d.shape == (16, 3) and np.allclose(np.linalg.norm(d, axis=1), 1.0)
        assert (d[:, 2] <= 1e-12).all()
        assert (d @ axis >= np.cos(np.radians(40.0)) - 1e-9).all()
    assert np.allclose(insertion_directions(axis, 40.0, 16)[0], axis)


def test_resized_intrinsics_cover_the_same_view():
    half = resized(INTR, 60, 80)
    assert (half.width, half.height) == (80, 60)
    assert half.fx == pytest.approx(INTR.fx / 2) and half.cx == pytest.approx(39.5)


def test_composited_points_stand_in_front_of_the_scene_and_nowhere_else():
    """A 2 cm cube of points 1 mm apart, 0.5 m in front of a camera looking at a wall 0.6 m
    away: the pixels it covers read its front face's depth, the others the wall's; a cube
    behind the wall changes nothing; an empty pixel behind the cube takes it."""
    intr = Intrinsics.from_fov(160, 120, 60.0)
    T = np.eye(4)
    wall = np.full((120, 160), 0.6, np.float32)
    g = np.arange(-0.01, 0.0101, 0.001)
    cube = np.stack(np.meshgrid(g, g, g + 0.51, indexing="ij"), -1).reshape(-1, 3)
    out = composite_points(wall, intr, T, cube)
    u0 = intr.cx + intr.fx * np.array([-0.01, 0.01]) / 0.5
    v0 = intr.cy + intr.fy * np.array([-0.01, 0.01]) / 0.5
    inner = (slice(int(np.ceil(v0[0])), int(v0[1])), slice(int(np.ceil(u0[0])), int(u0[1])))
    assert np.allclose(out[inner], 0.5, atol=1e-6)
    changed = out != wall
    assert changed.sum() <= (v0[1] - v0[0] + 2) * (u0[1] - u0[0] + 2)  # at most 1 px wider
    assert np.allclose(out[~changed], 0.6)
    assert np.array_equal(composite_points(wall, intr, T, cube + np.array([0.0, 0.0, 0.2])), wall)
    assert np.allclose(composite_points(np.zeros_like(wall), intr, T, cube)[inner], 0.5)


def test_a_tsdf_render_does_not_depend_on_what_was_rendered_before(box_scene):
    """open3d's own ray cast came out partial whenever a cast needed more range-map
    fragments than any before it in the process (46,272 of 576,000 pixels of 30 views
    differed between a first and a second pass; :class:`TSDFScene`)."""
    _, caps = box_scene
    views = [view_pose(CENTRE, T[:3, 2], dist) for dist in (0.3, 1.5)
             for T in _held_out_views()]
    scene, again = TSDFScene(), TSDFScene()
    scene.fit(caps)
    again.fit(caps)
    big = [scene.render_depth(INTR, T, 480, 640) for T in views]  # more than ever before
    first = [scene.render_depth(INTR, T) for T in views]
    assert all(np.array_equal(a, scene.render_depth(INTR, T, 480, 640))
               for a, T in zip(big, views, strict=True))
    backwards = [again.render_depth(INTR, T) for T in views[::-1]][::-1]
    assert all(np.array_equal(a, b) for a, b in zip(first, backwards, strict=True))
    assert min(int((d > 0).sum()) for d in first) > 0.4 * INTR.width * INTR.height


def test_a_parallel_render_measures_the_distance_to_a_box_top(box_scene):
    """Parallel rays straight down from 0.3 m over the first box's top (z = 0.06) hit it
    at 0.24 m; rays beside the box reach the floor at 0.3 m; the grid is laid out as
    documented (column j at x = (j + 0.5) * size / pixels - size / 2)."""
    _, caps = box_scene
    scene = TSDFScene()
    scene.fit(caps)
    down = np.diag([1.0, -1.0, -1.0])  # x along world x, y along -y, z down
    depth = scene.render_parallel(make_transform(down, (0.0, 0.0, 0.3)), 0.2, 100)
    assert depth.shape == (100, 100)
    assert np.median(depth[45:55, 45:55]) == pytest.approx(0.24, abs=0.003)
    # column 80 is x = 0.062: beside the 0.1 m-wide box (x <= 0.05), over the floor
    assert np.median(depth[45:55, 78:82]) == pytest.approx(0.3, abs=0.004)
    assert np.median(depth[45:55, 18:22]) == pytest.approx(0.3, abs=0.004)
