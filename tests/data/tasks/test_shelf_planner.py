"""The shelf's ground-truth planner: hand-built scenes with one free slot and with none,
stable placed rotations, solvable generation, and the paper's criterion beside the strict one."""

from dataclasses import replace

import numpy as np
import pytest

from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.geometry import make_transform, transform_points
from p2p_data.seeding import episode_seed
from p2p_data.sim.attempt import Attempt, AttemptConfig
from p2p_data.sim.gripper import insertion_rotation
from p2p_data.sim.state import record
from p2p_data.sim.world import SimEnv
from p2p_data.tasks import get_task, run_attempt
from p2p_data.tasks.shelf_planner import (
    MAX_DROP,
    PlannerConfig,
    choose_among,
    demonstrate,
    has_placement,
    judge,
    level_axis,
    placed_rotation,
    plan,
    planner_directions,
    support_margin,
)
from p2p_data.tasks.shelf_scene import ShelfTaskConfig, build_shelf_scene

EMPTY = ShelfTaskConfig(n_objects_train=(0, 0))
SEED = episode_seed(0, "shelf", "train", 3)
SLOT = 0.2
"""Width (m) of the one free slot of the hand-built scene."""
SMALL = PlannerConfig(max_pairs=60)
"""A tenth of the default search: it finds the free slot, and nothing where there is none."""


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    return ObjectLibrary(cache_dir=tmp_path_factory.mktemp("cache"))


def _with_blocks(scene, blocks):
    """The scene with static boxes ``(lo, hi)`` (world, m) added as clutter."""
    env = scene.env
    env.client.restoreState(scene.saved)
    ids, recs = [], []
    for lo, hi in blocks:
        half = (np.asarray(hi) - lo) / 2
        b = env.add_box(half, make_transform(translation=(np.asarray(hi) + lo) / 2))
        ids.append(b)
        recs.append(record(env, b, "object", "block", np.array([-half, half])))
    return replace(scene, clutter=[*scene.clutter, *ids], records=[*scene.records, *recs],
                   saved=env.client.saveState(), snapshot=env.snapshot())


def _region_box(scene):
    c, h = scene.region.T_world_box[:3, 3], scene.region.half_extents
    return c - h, c + h


def _one_slot_scene(env, library):
    """An empty shelf filled with two blocks up to 1 mm under the roof, but for a slot
    ``SLOT`` wide in the middle of the level; and the slot's centre x (m)."""
    scene = build_shelf_scene(env, EMPTY, SEED, library)
    lo, hi = _region_box(scene)
    mid = (lo[0] + hi[0]) / 2
    top = hi[2] - 0.001
    return _with_blocks(scene, [((lo[0], lo[1], lo[2]), (mid - SLOT / 2, hi[1], top)),
                                ((mid + SLOT / 2, lo[1], lo[2]), (hi[0], hi[1], top))]), mid


@pytest.fixture(scope="module")
def one_slot(library):
    env = SimEnv()
    yield _one_slot_scene(env, library)
    env.close()


def test_the_planner_places_only_in_the_free_slot_and_it_succeeds(one_slot):
    scene, mid = one_slot
    assert plan(scene, np.random.default_rng(1), SMALL), "the small search misses the slot"
    planned = plan(scene, np.random.default_rng(0))
    assert planned, "no placement in a 20 cm slot of an empty shelf"
    hull = scene.target_object.mesh.convex_hull.vertices
    for p in planned:
        T_obj = p.attempt.T_place @ np.linalg.inv(p.attempt.T_pick) @ scene.T_world_target0
        x = transform_points(T_obj, hull)[:, 0]
        assert mid - SLOT / 2 < x.min() and x.max() < mid + SLOT / 2
    attempt, outcomes = demonstrate(scene)
    assert attempt is not None and outcomes[-1].reward == 1, [o.reason for o in outcomes]


def test_the_planner_finds_nothing_in_a_full_shelf(library):
    with SimEnv() as env:
        scene = build_shelf_scene(env, EMPTY, SEED, library)
        lo, hi = _region_box(scene)
        full = _with_blocks(scene, [(lo, (hi[0], hi[1], hi[2] - 0.001))])
        assert plan(full, np.random.default_rng(1), SMALL) == []
        assert not has_placement(full, SMALL)
        assert demonstrate(full, SMALL) == (None, [])


def test_placed_rotations_stand_and_put_the_closing_axis_along_the_grippers():
    # a 40 x 60 x 100 mm box resting on its 40 x 60 face, closed across its 60 mm side
    box = np.array([[sx * 0.02, sy * 0.03, sz * 0.05] for sx in (-1, 1) for sy in (-1, 1)
                    for sz in (-1, 1)])
    assert support_margin(box, 0.003) == pytest.approx(0.02)
    y_obj = np.array([0.0, 1.0, 0.0])
    tilted = level_axis(np.eye(3), np.array([0.0, np.cos(0.1), np.sin(0.1)]), 10.0)
    assert tilted is not None  # 5.7 degrees off horizontal: levelled
    assert level_axis(np.eye(3), np.array([0.0, 0.6, 0.8]), 10.0) is None
    for a in planner_directions():
        R = placed_rotation(np.eye(3), y_obj, a)
        np.testing.assert_allclose(R @ y_obj, insertion_rotation(a)[:, 1], atol=1e-9)
        assert support_margin(box @ R.T, 0.003) == pytest.approx(0.02)  # still on its face


def test_directions_go_into_the_shelf_and_never_up():
    d = planner_directions(40.0)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    assert np.all(d[:, 2] <= 1e-12)
    assert np.all(np.degrees(np.arccos(d[:, 1])) <= 40.0 + 1e-9)
    assert len(d) == 19


def test_a_draw_without_a_placement_is_never_generated(library):
    # test episode 16's first draw that fits has no placement in the limited ball
    seed = episode_seed(0, "shelf", "test", 16)
    task = get_task("shelf")
    with SimEnv() as env:
        unchecked = build_shelf_scene(env, ShelfTaskConfig(), seed, library)
        assert not has_placement(unchecked)
    with SimEnv() as env:
        scene = task.build_scene(env, ShelfTaskConfig(), seed, library)
        assert scene.unsolvable >= 1 and scene.task_state()["unsolvable_redraws"] >= 1
        assert has_placement(scene)


def test_a_placement_into_a_block_fails_both_criteria(one_slot):
    scene, _ = one_slot
    good = plan(scene, np.random.default_rng(0))[0].attempt
    shift = make_transform(translation=(SLOT, 0.0, 0.0))  # into the right-hand block
    out = run_attempt(scene, Attempt(good.T_pick, good.a_insert, shift @ good.T_place))
    assert out.reason == "collision" and out.reward == 0
    assert out.details["strict_success"] is False


def test_ground_truth_passes_the_good_attempt_among_bad_ones_and_chooses_it(one_slot):
    scene, _ = one_slot
    good = plan(scene, np.random.default_rng(0))[0].attempt
    into_block = Attempt(good.T_pick, good.a_insert,
                         make_transform(translation=(SLOT, 0.0, 0.0)) @ good.T_place)
    dropped = Attempt(good.T_pick, good.a_insert,
                      make_transform(translation=(0.0, 0.0, MAX_DROP + 0.01)) @ good.T_place)
    judged = judge(scene, [into_block, dropped, good])
    assert [i for i, _ in judged] == [2]
    assert choose_among(scene, [into_block, good, dropped])[0] == 1
    assert choose_among(scene, [into_block, dropped]) == (None, [])


def test_a_gripper_only_contact_fails_only_the_strict_criterion(library):
    with SimEnv() as env:
        scene, _ = _one_slot_scene(env, library)
        good = next(p.attempt for p in plan(scene, np.random.default_rng(0))
                    if run_attempt(scene, p.attempt).details["strict_success"])
        # a 10 mm post inside the palm at the place (50 mm along the closing axis, 20 mm
        # behind the finger roots): the object never reaches it, the palm does
        T = good.T_place
        post = T[:3, 3] - 0.055 * T[:3, 2] + 0.05 * T[:3, 1]
        posted = _with_blocks(scene, [(post - 0.005, post + 0.005)])
        out = run_attempt(posted, good)
        assert out.reward == 1 and out.reason == "success"
        assert out.details["strict_success"] is False
        assert out.details["gripper_contact"].startswith("gripper touches body")
        real = replace(posted.config, attempt=AttemptConfig(gripper_contact="fail"))
        assert run_attempt(replace(posted, config=real), good).reason == "collision"


def test_the_planner_config_refuses_bad_budgets():
    with pytest.raises(ValueError, match="budgets"):
        PlannerConfig(keep=0)


def test_stable_rests_are_trimeshs_and_remembered_by_the_hull():
    import trimesh

    from p2p_data.tasks import shelf_planner

    box = trimesh.creation.box((0.1, 0.06, 0.03))
    poses, prob = trimesh.poses.compute_stable_poses(box.convex_hull, center_mass=np.zeros(3))
    want = [T[:3, :3] for T, q in zip(poses, prob, strict=True) if q >= 0.1]
    first = shelf_planner.rest_rotations(box, 0.1)
    first[0][0, 0] = 9.0  # a caller's change does not reach the memory
    again = shelf_planner.rest_rotations(box.copy(), 0.1)  # another mesh, the same hull
    assert len(again) == len(want)
    assert all(np.array_equal(a, w) for a, w in zip(again, want, strict=True))
