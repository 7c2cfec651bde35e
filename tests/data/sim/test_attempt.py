"""Attempt and outcome records: validation and round trips."""

import numpy as np
import pytest

from p2p_data.config import ConfigError
from p2p_data.geometry import make_transform
from p2p_data.sim.attempt import Attempt, AttemptConfig, Outcome, path_positions


def test_attempt_round_trip_and_validation():
    a = Attempt(make_transform(translation=(0.1, 0, 0.3)), np.array([0, 1.0, 0]),
                make_transform(translation=(0, 0.2, 0.5)))
    b = Attempt.from_dict(a.to_dict())
    assert np.array_equal(a.T_place, b.T_place) and np.array_equal(a.a_insert, b.a_insert)
    with pytest.raises(ValueError, match="unit vector"):
        Attempt(a.T_pick, np.array([0, 2.0, 0]), a.T_place)
    with pytest.raises(ValueError, match="rigid"):
        Attempt(np.ones((4, 4)), a.a_insert, a.T_place)


def test_outcome_reward_matches_reason():
    assert Outcome(1, "success").reward == 1
    with pytest.raises(ValueError, match="does not match"):
        Outcome(1, "collision")
    with pytest.raises(ValueError, match="unknown outcome reason"):
        Outcome.fail("exploded")


def test_path_covers_approach_lift_and_insertion():
    cfg = AttemptConfig(approach=0.1, lift=0.1, backoff=0.15, step=0.01)
    a = Attempt(make_transform(translation=(0, 0, 0.3)), np.array([0, 1.0, 0]),
                make_transform(translation=(0, 0.2, 0.5)))
    p = path_positions(a, cfg)
    at_pick = p[np.isclose(p[:, 1], 0.0)]  # approach and lift happen above the pick
    assert at_pick[:, 2].min() == pytest.approx(0.2)  # approached 10 cm along G's +z
    assert at_pick[:, 2].max() == pytest.approx(0.4)  # lifted 10 cm
    insertion = p[np.isclose(p[:, 2], 0.5)]
    assert insertion[:, 1].min() == pytest.approx(0.05)  # pre-place 15 cm before y = 0.2
    assert insertion[:, 1].max() == pytest.approx(0.2)
    with pytest.raises(ConfigError, match="on_contact"):
        AttemptConfig(on_contact="ignore")


@pytest.mark.parametrize("gap, touching", [(0.0005, False), (0.0, False), (-0.0005, False),
                                           (-0.0015, True)])
def test_a_contact_is_a_penetration_deeper_than_the_tolerance(tmp_path, gap, touching):
    """Two convex mesh cubes (pybullet grows each by 1 mm): 0.5 mm apart, touching or 0.5 mm
    into each other is no collision at ``contact_tol`` 1 mm; 1.5 mm into each other is."""
    import trimesh

    from p2p_data.sim.attempt import first_contact
    from p2p_data.sim.world import SimEnv
    path = tmp_path / "cube.obj"
    trimesh.creation.box(extents=[0.05] * 3).export(path)
    with SimEnv() as env:
        a = env.add_mesh(str(path), [str(path)], make_transform(translation=(0, 0, 0.5)), 0.1)
        b = env.add_mesh(str(path), [str(path)], make_transform(translation=(0.05 + gap, 0,
                                                                                0.5)), 0.1)
        hit = first_contact(env, (a,), [b], AttemptConfig().contact_tol)
        assert (hit is not None) == touching
        if touching:
            assert hit[2] == pytest.approx(-gap, abs=1e-4)
