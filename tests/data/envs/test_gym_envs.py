"""The Gymnasium environments: the API checker, seeding, and an attempt's known outcome."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import p2p_data.envs  # noqa: F401  (registers the ids)
from p2p_data.envs import ENV_IDS
from p2p_data.seeding import episode_seed
from p2p_data.tasks.block_insertion import oracle_attempt

SMALL = {"views": 3, "width": 32, "height": 24}


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_gymnasium_s_checker_passes(env_id):
    env = gymnasium.make(env_id, **SMALL)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_a_seeded_reset_is_that_episode_s_scene():
    env = gymnasium.make("pick2place/BlockInsertion-v0", distribution="ood", split="test",
                         **SMALL)
    obs, info = env.reset(seed=3)
    assert info["episode_seed"] == episode_seed(0, "block-insertion", "test", 3)
    assert info["task_state"]["distribution"] == "ood"
    again, _ = env.reset(seed=3)
    other, _ = env.reset(seed=4)
    assert all(np.array_equal(obs[k], again[k]) for k in obs)
    assert not np.array_equal(obs["captures/T_world_cam"], other["captures/T_world_cam"]) or \
        not np.array_equal(obs["captures/depth"], other["captures/depth"])
    assert obs["captures/rgb"].shape == (3, 24, 32, 3) and obs in env.observation_space
    env.close()


def test_the_demonstrator_s_attempt_succeeds_and_ends_the_episode():
    env = gymnasium.make("pick2place/BlockInsertion-v0", **SMALL)
    env.reset(seed=0)
    a = oracle_attempt(env.unwrapped._scene)
    action = {"T_pick": a.T_pick, "a_insert": 2.0 * a.a_insert, "T_place": a.T_place}
    _, reward, terminated, truncated, info = env.step(action)
    assert (reward, terminated, truncated, info["reason"]) == (1.0, True, False, "success")
    assert info["details"]["pos_error"] < 0.01  # the outcome's measurements come along
    env.close()


def test_an_action_that_is_no_pose_is_an_invalid_attempt():
    env = gymnasium.make("pick2place/Shelf-v0", limited_workspace=True, **SMALL)
    _, info = env.reset(seed=1)
    assert info["task_state"]["limited_workspace"] is True
    bad = {"T_pick": np.ones((4, 4)), "a_insert": np.zeros(3), "T_place": np.eye(4)}
    _, reward, terminated, _, info = env.step(bad)
    assert (reward, terminated, info["reason"]) == (0.0, True, "invalid_action")
    env.close()


def test_stepping_before_reset_is_refused():
    env = gymnasium.make("pick2place/BlockInsertion-v0", **SMALL)
    with pytest.raises(RuntimeError, match="reset"):
        env.unwrapped.step(env.action_space.sample())
