"""Procedural shelves: parameters, target region, watertight mesh, pybullet body."""

import numpy as np
import pytest

from p2p_data.assets.shelf import (
    ShelfParams,
    add_shelf,
    sample_shelf,
    shelf_boxes,
    shelf_mesh,
    target_region,
)
from p2p_data.errors import ConfigError
from p2p_data.geometry import make_transform
from p2p_data.sim.world import SimEnv


def test_sampled_shelves_are_within_documented_ranges():
    rng = np.random.default_rng(0)
    for _ in range(50):
        p = sample_shelf(rng)
        assert 0.60 <= p.width <= 0.90 and 0.28 <= p.depth <= 0.40
        assert len(p.level_tops) in (2, 3)
        assert 0.45 <= p.level_tops[-1] <= 0.55
        assert 0.25 <= p.roof_bottom - p.level_tops[-1] <= 0.35


def test_target_region_is_the_higher_levels_free_volume():
    p = ShelfParams(width=0.8, depth=0.3, board=0.02, level_tops=(0.02, 0.5), roof_bottom=0.8)
    T = make_transform(translation=(0.0, 0.2, 0.0))
    region = target_region(p, T)
    np.testing.assert_allclose(region.half_extents, [0.38, 0.14, 0.15])
    np.testing.assert_allclose(region.T_world_box[:3, 3], [0.0, 0.2 - 0.01, 0.65])
    # free of every board, and bounded by them: a point just inside is inside no part
    inside = region.corners() * 0.999 + region.T_world_box[:3, 3] * 0.001
    for half, T_box in shelf_boxes(p):
        local = np.abs(inside - (T @ T_box)[:3, 3])
        assert not np.any(np.all(local < np.asarray(half) - 1e-6, axis=1))


def test_shelf_mesh_is_watertight_with_the_boxes_volume():
    p = ShelfParams(width=0.7, depth=0.3, board=0.02, level_tops=(0.02, 0.3, 0.5),
                    roof_bottom=0.8, dividers=(1, 0))
    mesh = shelf_mesh(p)
    assert mesh.is_watertight and mesh.body_count == 1
    # two sides, back, roof, three boards, one divider; boxes were cut so they do not overlap
    expected = sum(np.prod(2 * np.asarray(h)) for h, _ in shelf_boxes(p))
    assert mesh.volume == pytest.approx(expected, rel=1e-6)


def test_shelf_body_holds_an_object_on_the_higher_level():
    p = ShelfParams()
    with SimEnv() as env:
        env.add_plane()
        shelf = add_shelf(env, p)
        box = env.add_box([0.03, 0.03, 0.03], make_transform(translation=(0, 0, 0.6)), mass=0.2)
        assert env.settle() is not None
        assert env.pose(box)[2, 3] == pytest.approx(p.level_tops[-1] + 0.03, abs=2e-3)
        assert target_region(p).contains(env.pose(box)[:3, 3])
        assert env.pose(shelf)[2, 3] == 0.0


def test_bad_shelves_name_the_problem():
    with pytest.raises(ConfigError, match="at least two levels"):
        ShelfParams(level_tops=(0.5,), dividers=())
    with pytest.raises(ConfigError, match="dividers"):
        ShelfParams(dividers=(1, 1))
