"""Suction picks: the seal test on known surfaces, 72 distinct rolls, picks on the L-block."""

import numpy as np
import pytest

from p2p_data.assets.lblock import block_boxes
from p2p_data.geometry import invert_transform, rotation_angle_deg
from p2p_data.sim.attempt import pick_and_lift
from p2p_data.sim.gripper import insertion_rotation
from p2p_data.sim.suction import CUP_RADIUS
from p2p_data.sim.world import SimEnv
from p2p_data.tasks.agent_input import from_scene
from p2p_data.tasks.block_insertion import BlockTaskConfig, build_block_scene
from p2p_models.object.shell import OracleShell, reconstruct
from p2p_models.object.suction_grasps import (
    SuctionGraspConfig,
    roll_frames,
    sample_suction_grasps,
    seals,
)

CFG = SuctionGraspConfig()
UP = np.array([0.0, 0.0, 1.0])


def _grid(half: float, step: float = 0.002, hole: float = 0.0) -> np.ndarray:
    """Points of a flat square (z = 0) of half side ``half`` m, with a square hole."""
    x = np.arange(-half, half + 1e-9, step)
    xx, yy = np.meshgrid(x, x)
    pts = np.column_stack([xx.ravel(), yy.ravel(), np.zeros(xx.size)])
    keep = (np.abs(pts[:, 0]) > hole / 2) | (np.abs(pts[:, 1]) > hole / 2)
    return pts[keep]


def test_a_cup_seals_on_a_flat_face_and_not_over_an_edge_or_a_hole():
    plate = _grid(0.03)
    assert seals(plate, np.zeros(3), UP, CFG)
    # the lip plus margin must stay on the plate: 30 - 14 = 16 mm from the centre is the limit
    assert seals(plate, np.array([0.015, 0.0, 0.0]), UP, CFG)
    assert not seals(plate, np.array([0.02, 0.0, 0.0]), UP, CFG)
    assert not seals(_grid(0.03, hole=0.01), np.zeros(3), UP, CFG)
    bent = plate.copy()
    bent[bent[:, 0] > 0.005, 2] += 0.003  # a 3 mm step under the lip
    assert not seals(bent, np.zeros(3), UP, CFG)


def test_72_rolls_give_72_distinct_object_rotations_about_the_suction_axis():
    n = np.array([0.1, -0.2, 0.97])
    n /= np.linalg.norm(n)
    frames = roll_frames(n, 72)
    assert all(np.allclose(R[:, 2], -n) and np.isclose(np.linalg.det(R), 1.0) for R in frames)
    # placing along a_insert with the camera side up, the object turns about a_insert by the
    # roll: 72 rotations 5 degrees apart
    a_insert, R_world_O0 = np.array([0.0, 0.6, -0.8]), np.eye(3)
    placed = [insertion_rotation(a_insert) @ R.T @ R_world_O0 for R in frames]
    for k in range(72):
        rel = placed[k] @ placed[0].T
        assert np.allclose(rel @ a_insert, a_insert, atol=1e-9)  # a turn about a_insert
        assert rotation_angle_deg(rel, np.eye(3)) == pytest.approx(min(5 * k, 360 - 5 * k),
                                                                   abs=1e-6)


@pytest.fixture(scope="module")
def block_picks():
    cfg = BlockTaskConfig()
    with SimEnv(cfg.sim) as env:
        scene = build_block_scene(env, cfg, 2001)
        inp = from_scene(scene, "block-insertion")
        cam = inp.object_camera
        shell = reconstruct(OracleShell(inp.truth.mesh_world, cam.T_world_cam),
                            inp.object_depth, inp.object_mask, cam.intrinsics, cam.T_world_cam)
        picks = sample_suction_grasps(shell, 0.0, np.random.default_rng(0), CFG)
        env.client.restoreState(scene.saved)
        lifted = pick_and_lift(env, scene.gripper, scene.block, picks[0].T_world_G,
                               cfg.attempt)
        yield inp, picks, lifted


def test_suction_picks_sit_on_the_block_s_top_face_clear_of_its_edges(block_picks):
    inp, picks, lifted = block_picks
    assert len(picks) == 72
    p_block = invert_transform(inp.truth.T_world_object0) @ np.r_[picks[0].contacts[0], 1.0]
    assert p_block[2] == pytest.approx(0.02, abs=1e-3)  # the top face, 20 mm above the origin
    # the whole lip (10 mm) lies on one of the L's two boxes
    lip = p_block[:2] + CUP_RADIUS * np.array([[np.cos(t), np.sin(t)] for t in
                                               np.linspace(0, 2 * np.pi, 24)])
    on = np.zeros(len(lip), bool)
    for half, T in block_boxes():
        rel = lip - T[:2, 3]
        on |= (np.abs(rel) <= np.array(half[:2])).all(axis=1)
    assert on.all()
    assert len({round(rotation_angle_deg(g.T_world_G[:3, :3], picks[0].T_world_G[:3, :3]))
                for g in picks}) == 37  # 0, 5, ..., 180 degrees from the first
    assert lifted.failure is None, lifted.detail
