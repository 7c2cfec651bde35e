"""Direction refinement and ground truth's choice, on synthetic scenes with known answers."""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh

from p2p_data.camera import Intrinsics, look_at
from p2p_data.geometry import make_transform
from p2p_data.sim.gripper import insertion_rotation
from p2p_models.pick2place.candidates import Candidates, RefineConfig
from p2p_models.pick2place.ground_truth import GoalScorer
from p2p_models.pick2place.refinement import refine, top_views
from p2p_models.scene.views import (
    content_centre,
    hide_below,
    insertion_directions,
    view_pose,
)

INTR = Intrinsics.from_fov(80, 60, 60.0)
DOWN = np.diag([1.0, -1.0, -1.0])


class PlaneScene:
    """An infinite plane through ``point`` with unit ``normal``, rendered exactly."""

    def __init__(self, point, normal):
        self.point, self.normal = np.asarray(point, float), np.asarray(normal, float)

    def render_depth(self, intr, T_world_cam, height=None, width=None):
        u, v = np.meshgrid(np.arange(intr.width), np.arange(intr.height))
        rays = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones_like(u)],
                        axis=-1).astype(float)
        dirs = rays @ T_world_cam[:3, :3].T
        t = ((self.point - T_world_cam[:3, 3]) @ self.normal) / (dirs @ self.normal)
        return np.where(t > 0, t, 0.0).astype(np.float32)  # z-depth: the rays have z = 1


def squareness(depths, views):
    """A scorer from the rendered depth alone: minus the angle (degrees) between each view's
    axis and the normal of the plane fitted to its depth image."""
    u, v = np.meshgrid(np.arange(INTR.width), np.arange(INTR.height))
    out = []
    for D in depths:
        P = np.stack([(u - INTR.cx) / INTR.fx * D, (v - INTR.cy) / INTR.fy * D, D], -1)
        P = P[D > 0].reshape(-1, 3)
        normal = np.linalg.svd(P - P.mean(axis=0), full_matrices=False)[2][2]
        out.append(-np.degrees(np.arccos(min(1.0, abs(normal[2])))))
    return np.array(out)


def _candidates(scene, dirs, target=(0.5, 0.2, 0.15), distance=0.4):
    """Candidates with views only (no object: the scorers here need none)."""
    views = np.stack([view_pose(target, d, distance) for d in dirs])
    depths = np.stack([scene.render_depth(INTR, T) for T in views])
    return Candidates(None, None, [], None, scene, INTR, dirs, views, depths,
                      np.asarray(target, float), distance)


@pytest.mark.parametrize("tilt_deg, azimuth_deg", [(20.0, 30.0), (70.0, -100.0), (83.0, 10.0)])
def test_refinement_reaches_a_known_slot_tilt_within_a_degree(tilt_deg, azimuth_deg):
    t, a = np.radians(tilt_deg), np.radians(azimuth_deg)
    normal = np.array([np.sin(t) * np.cos(a), np.sin(t) * np.sin(a), np.cos(t)])
    scene = PlaneScene((0.5, 0.2, 0.15), normal)
    coarse = insertion_directions((0.0, 0.0, -1.0), 88.0, 128)
    c0 = _candidates(scene, coarse)
    coarse_err = min(np.degrees(np.arccos(np.clip(coarse @ -normal, -1, 1))))
    c, scores = refine(c0, squareness, RefineConfig())
    assert len(c.directions) == 128 + RefineConfig().extra_views
    best = top_views(c, scores, 1).directions[0]
    err = np.degrees(np.arccos(np.clip(best @ -normal, -1, 1)))
    assert err <= 1.0 < coarse_err + 1.0  # the coarse set alone is off by up to ~8 degrees
    assert scores.max() == pytest.approx(squareness(c.depths, c.views).max())


def test_ground_truth_picks_the_known_good_grasp_and_pixel():
    floor = PlaneScene((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    d = np.array([0.0, 0.0, -1.0])
    T_O0 = make_transform(translation=(0.3, 0.0, 0.02))  # the object's volume at the grasp

    def rz(deg):
        r = np.radians(deg)
        return np.array([[np.cos(r), -np.sin(r), 0], [np.sin(r), np.cos(r), 0], [0, 0, 1.0]])

    grasps = [SimpleNamespace(T_world_G=make_transform(rz(r) @ DOWN, (0.3, 0.0, 0.04)))
              for r in (0.0, 40.0, 90.0)]
    # the goal: the object as grasp 1 places it, 5 cm and 2 cm off the view's axis
    R_goal = insertion_rotation(d) @ grasps[1].T_world_G[:3, :3].T @ T_O0[:3, :3]
    T_goal = make_transform(R_goal, (0.05, 0.02, 0.02))
    views = _candidates(floor, np.array([d, [0.0, 0.17, -0.985]]), (0.0, 0.0, 0.0))
    c = replace(views, shell=SimpleNamespace(T_world_cam=np.eye(4)),
                tsdf=SimpleNamespace(T_cam_O=T_O0), grasps=grasps)
    goal = GoalScorer(c, T_O0, T_goal)  # the object frame taken as the volume's
    best = goal.ranked(c)[0]
    assert best.view == 0 and best.grasp == 1
    # the pixel whose floor point lies below the goal: (0.05, 0.02) seen from 0.4 m up
    T_world_V = c.views[0]
    p = np.linalg.inv(T_world_V) @ np.array([0.05, 0.02, 0.0, 1.0])
    expect = (INTR.fx * p[0] / p[2] + INTR.cx, INTR.fy * p[1] / p[2] + INTR.cy)
    assert np.abs(np.array(best.uv) - expect).max() <= 0.5 + 1e-9
    assert best.error < 0.5 / INTR.fx * 0.4 * np.sqrt(2) / 0.003 + 1e-6  # only the pixel grid


def test_hide_below_blanks_exactly_the_pixels_whose_scene_point_is_too_low():
    scene = PlaneScene((0.5, 0.2, 0.15), np.array([0.0, np.sin(1.2), np.cos(1.2)]))
    T = view_pose((0.5, 0.2, 0.15), np.array([0.3, -0.8, -0.5]), 0.4)
    depth = scene.render_depth(INTR, T)
    u, v = np.meshgrid(np.arange(INTR.width), np.arange(INTR.height))
    rays = np.stack([(u - INTR.cx) / INTR.fx, (v - INTR.cy) / INTR.fy, np.ones_like(u)], -1)
    z = (depth[..., None] * rays) @ T[2, :3] + T[2, 3]  # each pixel's point's world height
    low = (depth > 0) & (z < 0.15)
    assert 0 < low.sum() < (depth > 0).sum()
    out = hide_below(depth, INTR, T, 0.15)
    np.testing.assert_array_equal(out == 0, (depth == 0) | low)
    np.testing.assert_array_equal(out[~low], depth[~low])


def test_views_of_candidates_with_a_floor_never_show_what_lies_below_it():
    table = PlaneScene((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    c = _candidates(table, insertion_directions((0.0, 0.0, -1.0), 60.0, 8))
    assert (c.depths > 0).all(axis=(1, 2)).all()  # without a floor: the table everywhere
    floored = replace(c, floor_z=0.005)
    floored = replace(floored, depths=np.stack([floored.view_depth(T) for T in c.views]))
    refined, _ = refine(floored, lambda D, T: -np.arange(len(D)), RefineConfig(rounds=2))
    assert len(refined.depths) == 8 + RefineConfig(rounds=2).extra_views
    assert not refined.depths.any()  # the coarse views and the refinement's new ones
    assert not floored.render(np.array([0.0, 0.0, -1.0]))[1].any()


def _box_captures(boxes, eyes, intr):
    """Exact depth (N, H, W) of axis-aligned ``boxes`` ((centre, half extents) each) seen
    from ``eyes``, each camera looking at the origin (OpenCV frame, world +Z up): the
    slab method, the nearest box entry along each pixel's ray."""
    u, v = np.meshgrid(np.arange(intr.width), np.arange(intr.height))
    rays = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones_like(u)],
                    -1).reshape(-1, 3).astype(float)  # z = 1: t is the z-depth
    depths, poses = [], []
    for eye in eyes:
        T = look_at(eye, (0.0, 0.0, 0.0))
        dirs = rays @ T[:3, :3].T
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / dirs
        best = np.full(len(rays), np.inf)
        for c, h in boxes:
            t1 = (np.asarray(c) - np.asarray(h) - T[:3, 3]) * inv
            t2 = (np.asarray(c) + np.asarray(h) - T[:3, 3]) * inv
            near, far = np.minimum(t1, t2).max(axis=1), np.maximum(t1, t2).min(axis=1)
            best = np.where((near <= far) & (near > 0) & (near < best), near, best)
        depths.append(np.where(np.isfinite(best), best, 0.0).reshape(intr.height, intr.width))
        poses.append(T)
    return np.stack(depths), np.stack(poses)


def test_content_centre_is_the_floating_fixture_not_the_table_or_the_object():
    intr = Intrinsics.from_fov(64, 48, 60.0)
    fixture = ((0.12, -0.08, 0.17), (0.05, 0.04, 0.02))
    block = ((-0.15, 0.1, 0.02), (0.02, 0.02, 0.02))  # the object, on the table
    table = ((0.0, 0.0, -0.01), (0.6, 0.6, 0.01))
    eyes = [(0.6 * np.cos(a), 0.6 * np.sin(a), 0.5) for a in np.linspace(0, 2 * np.pi, 6,
                                                                          endpoint=False)]
    depths, poses = _box_captures([fixture, block, table], eyes, intr)
    obj = trimesh.creation.box((0.04, 0.04, 0.04)).vertices + block[0]
    c = content_centre(depths, intr, poses, 0.005, obj, stride=1)
    assert np.abs(c - fixture[0]).max() < 0.02  # the fixture's centre, within its size
    assert np.abs(c[2] - 0.17) < 0.021 and c[2] > 0.005
    # with the object not excluded, its points pull the median towards it
    far = content_centre(depths, intr, poses, 0.005, np.array([[5.0, 5.0, 5.0]]), stride=1)
    assert np.linalg.norm(far - fixture[0]) > np.linalg.norm(c - fixture[0])
    only_table, poses_t = _box_captures([table], eyes[:2], intr)
    assert content_centre(only_table, intr, poses_t, 0.005, obj) is None
