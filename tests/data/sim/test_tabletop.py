"""The primitives scene: settles on the table, reproducible from its seed."""

import numpy as np
import pytest

from p2p_data.seeding import episode_rng, episode_seed
from p2p_data.sim.primitives import TABLE_HALF_SIZE, TabletopConfig, bounding_radius, build_scene
from p2p_data.sim.world import SimConfig, SimEnv


def _build(index: int):
    with SimEnv(SimConfig(renderer="tiny")) as env:
        states, settled = build_scene(env, episode_rng(episode_seed(0, "primitives", "train",
                                                                    index)), TabletopConfig())
    return states, settled


def test_scenes_settle_on_the_table_over_many_seeds():
    for i in range(12):
        states, settled = _build(i)
        assert settled, f"seed index {i} did not settle"
        assert 3 <= len(states) <= 6
        for s in states:
            assert np.all(np.abs(s.position[:2]) < TABLE_HALF_SIZE)
            # resting on the table: centre no higher than its bounding radius, above the floor
            assert 0.0 < s.position[2] <= bounding_radius(s.kind, s.size) + 1e-3


def test_same_seed_same_scene():
    a, _ = _build(3)
    b, _ = _build(3)
    assert a == b


def test_bounding_radius_known_values():
    assert bounding_radius("box", (0.03, 0.04, 0.0)) == pytest.approx(0.05)
    assert bounding_radius("cylinder", (0.03, 0.08)) == pytest.approx(0.05)
    assert bounding_radius("sphere", (0.02,)) == pytest.approx(0.02)
