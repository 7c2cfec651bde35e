"""Labels: the demo's goal as the policy's own (grasp, direction, pixel), and attempts."""

import numpy as np
import pytest

from p2p_data.camera import Intrinsics
from p2p_data.geometry import invert_transform, make_transform, random_rotation, rotation_angle_deg
from p2p_data.sim.gripper import insertion_rotation
from p2p_data.sim.world import SimEnv
from p2p_data.tasks.agent_input import from_scene
from p2p_data.tasks.block_insertion import BlockTaskConfig, build_block_scene
from p2p_models.object.conversion import place_from_pixel, view_rotation
from p2p_models.pick2place.candidates import CandidateConfig, make_candidates
from p2p_models.pick2place.labels import (
    CLEARANCE,
    attempt_label,
    demo_labels,
    direction_for,
    goal_pixel,
    orientation_error,
)

RNG = np.random.default_rng(5)


def _axis_angle(axis, deg):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    t = np.radians(deg)
    return np.eye(3) + np.sin(t) * K + (1 - np.cos(t)) * K @ K


@pytest.mark.parametrize("roll", [0.0, 30.0])
def test_direction_for_recovers_the_insertion_and_its_roll_error(roll):
    d = np.array([0.3, -0.2, -0.9])
    d /= np.linalg.norm(d)
    R_G_O, R_pick = random_rotation(RNG), random_rotation(RNG)
    R_place = insertion_rotation(d) @ _axis_angle((0, 0, 1), roll)  # rolled about its z = d
    got_d, err = direction_for(R_pick, R_pick @ R_G_O, R_place @ R_G_O)
    assert np.allclose(got_d, d, atol=1e-9)
    assert err == pytest.approx(roll, abs=1e-4)
    assert orientation_error(d, R_pick, R_pick @ R_G_O, R_place @ R_G_O) == pytest.approx(
        roll, abs=1e-4)


def test_goal_pixel_of_a_floor_seen_from_above():
    intr = Intrinsics.from_fov(41, 31, 60.0)  # principal point on pixel (20, 15)
    d = np.array([0.0, 0.0, -1.0])
    T_world_V = make_transform(view_rotation(d), (0.0, 0.0, 1.0))
    depth = np.ones((31, 41), np.float32)  # the floor z = 0, 1 m below the camera
    # straight below the camera: the centre pixel, whatever the height above the floor
    for z in (0.02, 0.3):
        (u, v), miss = goal_pixel(np.array([0.0, 0.0, z]), depth, intr, T_world_V)
        assert (u, v) == (20, 15) and miss < 1e-9
    # off the axis the pixel whose floor point lies straight below the centre, not the one
    # the camera's ray through the centre meets (that one is 30 % further out at z = 0.3)
    (u, v), miss = goal_pixel(np.array([0.2, 0.0, 0.3]), depth, intr, T_world_V)
    floor_x = (np.array([u, v]) - [intr.cx, intr.cy]) / intr.fx
    assert miss <= 0.5 / intr.fx + 1e-9 and abs(np.hypot(*floor_x) - 0.2) <= 0.5 / intr.fx
    assert goal_pixel(np.zeros(3), np.zeros_like(depth), intr, T_world_V) is None


@pytest.fixture(scope="module")
def block_episode():
    cfg = BlockTaskConfig()
    with SimEnv(cfg.sim) as env:
        scene = build_block_scene(env, cfg, 2001)  # a scene whose goal the grasps can reach
        inp = from_scene(scene, "block-insertion")
        cand = make_candidates(inp, CandidateConfig.for_task("block-insertion"),
                               np.random.default_rng(1))
        yield inp, cand


def test_demo_labels_place_the_object_at_the_goal(block_episode):
    inp, c = block_episode
    labels = demo_labels(c, inp.truth.T_world_object0, inp.truth.T_world_goal)
    assert labels, "this scene has grasps that reach the goal with the camera side up"
    T_O0 = c.T_world_C @ c.tsdf.T_cam_O
    T_goal_O = inp.truth.T_world_goal @ invert_transform(inp.truth.T_world_object0) @ T_O0
    for lab in labels:
        assert lab.rot_error_deg <= 10.0 and lab.miss <= 0.01 and lab.reward == 1.0
        u, v = lab.uv
        _, T_world_O = place_from_pixel(lab.uv, float(lab.depth[v, u]), c.intrinsics,
                                        lab.T_world_V, lab.T_pick, T_O0,
                                        c.tsdf.inside_points(), CLEARANCE)
        off = T_world_O[:3, 3] - T_goal_O[:3, 3]
        across = off - (off @ lab.d) * lab.d  # the pixel fixes it across the direction
        assert np.linalg.norm(across) == pytest.approx(lab.miss, abs=1e-9)
        err = rotation_angle_deg(T_world_O[:3, :3], T_goal_O[:3, :3])
        assert err == pytest.approx(lab.rot_error_deg, abs=1e-6)


def test_an_attempt_labels_the_pixel_it_was_made_from(block_episode):
    _, c = block_episode
    vi, g = 3, c.grasps[0]
    ys, xs = np.nonzero(c.depths[vi] > 0)
    uv = (int(xs[len(xs) // 2]), int(ys[len(ys) // 2]))
    T_O0 = c.T_world_C @ c.tsdf.T_cam_O
    T_place, _ = place_from_pixel(uv, float(c.depths[vi, uv[1], uv[0]]), c.intrinsics,
                                  c.views[vi], g.T_world_G, T_O0, c.tsdf.inside_points(),
                                  CLEARANCE)
    lab = attempt_label(c, g.T_world_G, c.directions[vi], T_place, 0.0)
    assert lab is not None and lab.uv == uv and lab.miss < 1e-6 and lab.reward == 0.0
    assert np.allclose(lab.T_world_V, c.views[vi])
