"""What the agent sees is the same from a live scene and from the store that recorded it."""

import numpy as np

from p2p_data.generation.config import GenConfig
from p2p_data.seeding import episode_seed
from p2p_data.sim.world import SimEnv
from p2p_data.store.episodes import open_store
from p2p_data.store.schema import DEPTH_STEP_M
from p2p_data.tasks import build_scene
from p2p_data.tasks.agent_input import from_scene, from_store
from p2p_data.tasks.block_insertion import BLOCK_VIEW_TARGET


def test_store_and_live_scene_give_the_same_agent_input(block_store):
    # block_store: helpers.block_args (4 episodes, 3 views of 32 x 24, base seed 0)
    cfg = GenConfig(task="block-insertion", n=4, views=3, width=32, height=24)
    store = open_store(block_store, mode="r")
    stored = from_store(store, 1)
    seed = episode_seed(0, "block-insertion", "train", 1)
    task_cfg = cfg.task_config()
    with SimEnv(task_cfg.sim) as env:
        live = from_scene(build_scene(env, task_cfg, seed), "block-insertion")
        demo_live = live.truth.demonstration()  # a live scene's, while its world is open
    assert stored.seed == live.seed == seed
    assert np.array_equal(stored.captures.rgb, live.captures.rgb)
    assert np.abs(stored.captures.depth - live.captures.depth).max() <= DEPTH_STEP_M / 2 + 1e-7
    assert np.allclose(stored.captures.T_world_cam, live.captures.T_world_cam)
    assert stored.captures.intrinsics == live.captures.intrinsics
    assert np.array_equal(stored.object_mask, live.object_mask)
    assert np.abs(stored.object_depth - live.object_depth).max() <= DEPTH_STEP_M / 2 + 1e-7
    assert stored.object_camera.intrinsics == live.object_camera.intrinsics
    assert np.allclose(stored.truth.T_world_object0, live.truth.T_world_object0, atol=1e-6)
    assert np.allclose(stored.truth.T_world_goal, live.truth.T_world_goal, atol=1e-9)
    assert np.allclose(stored.truth.mesh_world.vertices, live.truth.mesh_world.vertices,
                       atol=1e-6)
    assert np.allclose(stored.truth.body_poses, live.truth.body_poses, atol=1e-6)
    assert stored.truth.body_kinds == live.truth.body_kinds == ("table", "block", "fixture")
    assert stored.support_z == live.support_z == 0.0
    assert np.allclose(stored.view_target, BLOCK_VIEW_TARGET)
    assert np.allclose(live.view_target, BLOCK_VIEW_TARGET)
    assert stored.end_effector == live.end_effector == "suction"  # block insertion's default
    # the finer captures for seating: live only, 4 times the resolution, the same poses
    assert stored.seat_captures is None
    fine = live.seat_captures
    assert fine.depth.shape == (3, 96, 128)
    assert np.allclose(fine.T_world_cam, live.captures.T_world_cam)
    assert fine.intrinsics.fy == 4 * live.captures.intrinsics.fy
    # the same surface: a coarse pixel's depth is that of the middle of the 4 x 4 fine
    # pixels under it (the mean of their central 2 x 2), to 1 mm in the median
    middle = fine.depth.reshape(3, 24, 4, 32, 4)[:, :, 1:3, :, 1:3]
    seen = (live.captures.depth > 0) & (middle.min(axis=(2, 4)) > 0)
    assert seen.mean() > 0.5
    assert np.median(np.abs(middle.mean(axis=(2, 4)) - live.captures.depth)[seen]) < 1e-3
    # the ground truth's demonstration: stored with the episode, made live from the scene
    demo_stored = stored.truth.demonstration()
    assert np.allclose(demo_stored.T_pick, demo_live.T_pick, atol=1e-6)
    assert np.allclose(demo_stored.T_place, demo_live.T_place, atol=1e-6)
