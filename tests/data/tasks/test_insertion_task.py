"""Block insertion: pose ranges, oracle success rate, known failures, reproducibility."""

import numpy as np
import pytest

from p2p_data.assets.lblock import FixtureParams
from p2p_data.geometry import euler_to_matrix, make_transform, matrix_to_euler
from p2p_data.seeding import episode_seed
from p2p_data.sim.attempt import Attempt
from p2p_data.sim.world import SimEnv
from p2p_data.tasks import observe, run_attempt
from p2p_data.tasks.block_insertion import (
    BlockTaskConfig,
    build_block_scene,
    oracle_attempt,
    sample_fixture_pose,
)

PI = np.pi


def _scene(env, dist, i, split="test"):
    cfg = BlockTaskConfig(distribution=dist)
    return build_block_scene(env, cfg, episode_seed(0, "block-insertion", split, i))


@pytest.mark.parametrize("dist", ["id", "ood"])
def test_fixture_tilts_follow_the_paper_ranges(dist):
    rng = np.random.default_rng(0)
    for _ in range(80):
        T = sample_fixture_pose(rng, dist, FixtureParams(wall_height=0.02))
        rx, ry, rz = matrix_to_euler(T[:3, :3])
        for angle in (rx, ry):
            if dist == "id":
                assert abs(angle) <= PI / 5 + 1e-9
            else:
                assert PI / 5 - 1e-9 <= abs(angle) <= 2 * PI / 5 + 1e-9
        assert -PI <= rz <= PI
        assert 0.12 <= T[2, 3] <= 0.22


@pytest.mark.parametrize("dist", ["id", "ood"])
def test_oracle_succeeds_on_at_least_95_percent_of_40_seeds(dist):
    outcomes = []
    for i in range(40):
        with SimEnv() as env:
            scene = _scene(env, dist, i)
            outcomes.append(run_attempt(scene, oracle_attempt(scene)))
    rate = np.mean([o.reward for o in outcomes])
    assert rate >= 0.95, [o.reason for o in outcomes]
    ok = [o for o in outcomes if o.reward]
    assert all(o.details["pos_error"] <= 0.01 and o.details["rot_error_deg"] <= 10 for o in ok)
    assert all(o.details["ravens_success"] for o in ok)


@pytest.mark.parametrize("dist", ["id", "ood"])
def test_block_rotated_90_degrees_is_a_pose_mismatch(dist):
    with SimEnv() as env:
        scene = _scene(env, dist, 0)
        good = oracle_attempt(scene)
        # turn the place pose 90 degrees about the slot normal through the seated block
        T_goal = scene.T_world_seated
        spin = T_goal @ make_transform(euler_to_matrix((0, 0, PI / 2))) @ np.linalg.inv(T_goal)
        T_place = spin @ good.T_place
        out = run_attempt(scene, Attempt(good.T_pick, T_place[:3, 2], T_place))
    assert out.reason == "pose_mismatch" and out.reward == 0
    assert out.details["rot_error_deg"] > 10 or out.details["pos_error"] > 0.01
    assert not out.details["ravens_success"]


def test_missed_grasp_fails_with_grasp_failed():
    with SimEnv() as env:
        scene = _scene(env, "id", 1)
        good = oracle_attempt(scene)
        T_pick = good.T_pick.copy()
        T_pick[:3, 3] += [0.0, 0.0, 0.08]  # 8 cm above the block: the jaws close on air
        out = run_attempt(scene, Attempt(T_pick, good.a_insert, good.T_place))
    assert out.reason == "grasp_failed"


def test_same_seed_same_bytes_and_outcome():
    runs = []
    for _ in range(2):
        with SimEnv() as env:
            scene = _scene(env, "ood", 3, split="train")
            obs = observe(scene)
            out = run_attempt(scene, oracle_attempt(scene))
            runs.append((obs, out, env.pose(scene.block)))
    (a, oa, pa), (b, ob, pb) = runs
    for name in ("rgb", "depth", "seg", "T_world_cam"):
        assert getattr(a.captures, name).tobytes() == getattr(b.captures, name).tobytes()
    assert a.object_view.depth.tobytes() == b.object_view.depth.tobytes()
    assert a.object_view.mask.any()
    assert a.bodies == b.bodies and a.task_state == b.task_state
    assert oa == ob and pa.tobytes() == pb.tobytes()
    assert a.captures.rgb.shape == (24, 120, 160, 3)


def test_seeds_differ_between_episodes():
    with SimEnv() as env:
        s0 = _scene(env, "id", 0)
        T0 = s0.T_world_fixture
    with SimEnv() as env:
        T1 = _scene(env, "id", 1).T_world_fixture
    assert not np.allclose(T0, T1)


@pytest.mark.parametrize("setting,distribution,kind", [
    ("id", "id", "suction"), ("ood", "ood", "suction"),
    ("id-parallel-jaw", "id", "parallel-jaw"), ("ood-parallel-jaw", "ood", "parallel-jaw")])
def test_settings_choose_the_end_effector_and_the_demonstrator_uses_it(setting, distribution,
                                                                      kind):
    from p2p_data.generation.config import GenConfig
    from p2p_data.sim import END_EFFECTORS

    cfg = GenConfig(task="block-insertion", n=1, split="test", setting=setting).task_config()
    assert (cfg.distribution, cfg.end_effector) == (distribution, kind)
    with SimEnv() as env:
        scene = build_block_scene(env, cfg, episode_seed(0, "block-insertion", "test", 0))
        assert type(scene.gripper) is END_EFFECTORS[kind]
        attempt = oracle_attempt(scene)
        if kind == "suction":  # the cup on the top face, its axis straight down, camera up
            assert attempt.T_pick[2, 2] == pytest.approx(-1.0)
            assert attempt.T_place[:3, 0] @ [0, 0, 1] >= 0
        assert run_attempt(scene, attempt).reason == "success"


def test_an_unknown_setting_is_one_clear_error():
    from p2p_data.config import ConfigError
    from p2p_data.generation.config import GenConfig

    with pytest.raises(ConfigError, match="setting 'id-magnet' is not one of block-insertion"):
        GenConfig(task="block-insertion", setting="id-magnet")
