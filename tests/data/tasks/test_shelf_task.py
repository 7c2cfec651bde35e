"""Shelf placing: world frame, scene contents, hand-made failures, explorer replay, bytes."""

import numpy as np
import pytest

from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.geometry import make_transform
from p2p_data.seeding import episode_seed
from p2p_data.sim.attempt import Attempt, Execution, place_pose_for
from p2p_data.sim.gripper import insertion_rotation
from p2p_data.sim.world import SimEnv
from p2p_data.tasks import get_task, observe, run_attempt
from p2p_data.tasks.agent_input import from_scene
from p2p_data.tasks.explorer import ExplorerConfig, explore, feasible_grasps
from p2p_data.tasks.shelf_planner import demonstrate
from p2p_data.tasks.shelf_scene import (
    ShelfTaskConfig,
    build_shelf_scene,
    evaluate_shelf,
    hull_points,
)

TRAIN_SEED = episode_seed(0, "shelf", "train", 1)
TEST_SEED = episode_seed(0, "shelf", "test", 2)


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    return ObjectLibrary(cache_dir=tmp_path_factory.mktemp("cache"))


@pytest.fixture(scope="module")
def scene(library):
    env = SimEnv()
    yield build_shelf_scene(env, ShelfTaskConfig(), TRAIN_SEED, library)
    env.close()


@pytest.fixture(scope="module")
def grasp(scene):
    grasps = feasible_grasps(scene, np.random.default_rng(0), ExplorerConfig())
    assert grasps, "the train scene's object has no collision-free grasp"
    return grasps[0]


def _attempt_to(scene, grasp, position, a_insert=(0.0, 1.0, 0.0)):
    """An attempt that puts the object's origin at ``position``, inserting along a_insert."""
    a = np.asarray(a_insert, float) / np.linalg.norm(a_insert)
    T_G_obj = np.linalg.inv(grasp) @ scene.T_world_target0
    T_obj = make_transform(insertion_rotation(a) @ T_G_obj[:3, :3], position)
    return Attempt(grasp, a, place_pose_for(T_obj, grasp, scene.T_world_target0))


def test_world_frame_and_limited_ball(scene):
    shelf = next(r for r in scene.records if r.kind == "shelf")
    assert shelf.position == pytest.approx((0.0, scene.shelf.depth / 2, 0.0))
    region = scene.region
    lo = region.T_world_box[:3, 3] - region.half_extents
    assert lo[1] == pytest.approx(0.0)  # the open front is the plane y = 0, facing -y
    assert 0.45 <= scene.board_top <= 0.55
    ball = ShelfTaskConfig(limited_workspace=True).workspace
    corners = region.corners()
    inside = ball.contains(corners)
    assert inside.any() and not inside.all()  # the ball covers only part of the shelf
    assert ball.contains(scene.T_world_target0[:3, 3][None])[0]  # and the table


def test_the_agents_support_box_is_the_simulated_table(scene):
    """The task's known support (what the agent's grasps keep out of) is the table body
    the scene simulates: the same box, its top at ``support_z``."""
    spec = get_task("shelf")
    table = next(r for r in scene.records if r.kind == "table")
    box = spec.support_box
    assert np.allclose(box.T_world_box[:3, 3], np.add(table.position, table.centre))
    assert np.allclose(box.half_extents, table.half_extents)
    assert np.allclose(box.T_world_box[:3, :3], np.eye(3))
    assert np.allclose(table.quat_xyzw, (0, 0, 0, 1))
    assert box.T_world_box[2, 3] + box.half_extents[2] == pytest.approx(spec.support_z)
    assert get_task("block-insertion").support_box is None
    assert from_scene(scene, "shelf").support_box is box


def test_train_scene_contents(scene):
    kinds = [r.kind for r in scene.records]
    assert kinds.count("target_object") == 1 and kinds.count("shelf") == 1
    clutter = [r for r in scene.records if r.kind == "object"]
    assert 5 <= len(clutter) <= 7
    assert all(r.name.startswith("synthetic/") for r in clutter)
    assert all(scene.region.contains(np.array([r.position]))[0] for r in clutter)
    target = next(r for r in scene.records if r.kind == "target_object")
    assert target.name not in {r.name for r in clutter}
    assert target.position[2] > 0.30  # resting on the table top


def test_test_scene_uses_ycb_like_and_up_to_nine(library):
    with SimEnv() as env:
        s = build_shelf_scene(env, ShelfTaskConfig(), TEST_SEED, library)
        clutter = [r for r in s.records if r.kind == "object"]
    assert 5 <= len(clutter) <= 9
    assert all(r.name.startswith("ycb-like/") for r in clutter)


def test_clutter_wider_than_the_shelf_in_one_rotation_is_turned_to_fit(library):
    # test episode 6 draws a YCB-like object whose first rotation that fits the shelf's
    # height is wider than its depth; that used to end in ValueError (high - low < 0)
    with SimEnv() as env:
        s = build_shelf_scene(env, ShelfTaskConfig(), episode_seed(0, "shelf", "test", 6),
                              library)
        clutter = [r for r in s.records if r.kind == "object"]
    assert 5 <= len(clutter) <= 9
    assert all(s.region.contains(np.array([r.position]))[0] for r in clutter)


def test_placement_into_an_occupied_spot_collides(scene, grasp):
    other = next(r for r in scene.records if r.kind == "object")
    out = run_attempt(scene, _attempt_to(scene, grasp, other.position))
    assert out.reason == "collision" and out.reward == 0


def test_placement_beside_the_shelf_is_outside_target(scene, grasp):
    x = scene.shelf.width / 2 + 0.3
    out = run_attempt(scene, _attempt_to(scene, grasp, (x, 0.1, scene.board_top + 0.1)))
    assert out.reason == "outside_target"


def test_placement_outside_the_ball_is_unreachable(library, grasp):
    with SimEnv() as env:
        s = build_shelf_scene(env, ShelfTaskConfig(limited_workspace=True), TRAIN_SEED, library)
        back_left = s.region.T_world_box[:3, 3] - s.region.half_extents * [0.8, -0.8, 0.5]
        out = run_attempt(s, _attempt_to(s, grasp, back_left))
    assert out.reason == "unreachable"


def test_explorer_attempts_are_scored_and_a_success_replays_in_a_rebuilt_scene(scene, library):
    results = explore(scene, np.random.default_rng(1), 12)
    assert len(results) == 12
    assert {o.reason for _, o in results} <= {"success", "collision", "unstable",
                                              "outside_target", "displaced_others",
                                              "grasp_failed"}
    # random attempts succeed a few times in a hundred; the planner's success stands in
    attempt, _ = demonstrate(scene)
    outcome = run_attempt(scene, attempt)
    assert outcome.reward == 1, outcome
    again = run_attempt(scene, attempt)  # same env, from the saved state
    assert again == outcome
    with SimEnv() as env:  # a new world built from the seed alone
        rebuilt = build_shelf_scene(env, ShelfTaskConfig(), TRAIN_SEED, library)
        replay = run_attempt(rebuilt, attempt)
    assert replay.reward == 1 and replay == outcome


def test_same_seed_same_bytes(scene, library, grasp):
    a = observe(scene)
    attempt = _attempt_to(scene, grasp, (scene.shelf.width / 2 + 0.3, 0.1, 0.7))
    out_a = run_attempt(scene, attempt)
    with SimEnv() as env:
        again = build_shelf_scene(env, ShelfTaskConfig(), TRAIN_SEED, library)
        b = observe(again)
        out_b = run_attempt(again, attempt)
    for name in ("rgb", "depth", "seg", "T_world_cam"):
        assert getattr(a.captures, name).tobytes() == getattr(b.captures, name).tobytes()
    assert a.object_view.depth.tobytes() == b.object_view.depth.tobytes()
    assert a.object_view.mask.sum() > 50  # the wrist view sees the object
    assert a.bodies == b.bodies and a.task_state == b.task_state
    assert out_a == out_b


def _in_region(scene):
    """The object to place, as it lay, moved so that its hull's box centre is the region's."""
    T = scene.T_world_target0.copy()
    hull = hull_points(scene.target_object, T)
    T[:3, 3] += scene.region.T_world_box[:3, 3] - (hull.min(axis=0) + hull.max(axis=0)) / 2
    assert scene.region.contains(hull_points(scene.target_object, T), 0.0).all()
    return T


@pytest.mark.parametrize("settled, shift, says", [
    (False, 0.0, ["not at rest within 960 steps"]),
    (True, 0.04, ["moved over 0.03 m"]),
    (True, 0.0, [])])
def test_an_unstable_outcome_says_which_condition_failed(scene, settled, shift, says):
    env, T = scene.env, _in_region(scene)
    env.client.restoreState(scene.saved)
    T_final = T.copy()
    T_final[2, 3] += shift  # straight up, the object still inside the region
    env.set_pose(scene.target, T_final)
    out = evaluate_shelf(scene, Execution(None, T_release=T, settled=settled), env)
    env.client.restoreState(scene.saved)
    if not says:
        assert out.reason != "unstable"
        return
    assert out.reason == "unstable"
    assert out.details["detail"].startswith(", ".join(says) + " (moved ")
