"""The L-block and its fixture: Ravens' sizes, a sliding fit, no fit when rotated."""

import numpy as np
import pytest

from p2p_data.assets.lblock import (
    FixtureParams,
    add_block,
    add_fixture,
    block_com,
    block_mesh,
    fixture_mesh,
    seated_block_pose,
)
from p2p_data.geometry import euler_to_matrix, invert_transform, make_transform, rotation_angle_rad
from p2p_data.sim.world import SimEnv

TILTED = make_transform(euler_to_matrix([0.4, -0.3, 1.0]), [0.5, 0.1, 0.2])


def test_block_has_ravens_dimensions():
    mesh = block_mesh()
    assert mesh.is_watertight
    # two 0.08 x 0.03 x 0.04 boxes sharing a 0.03 x 0.03 x 0.04 corner
    assert mesh.volume == pytest.approx(2 * 0.08 * 0.03 * 0.04 - 0.03 * 0.03 * 0.04)
    np.testing.assert_allclose(mesh.bounds, [[-0.015, -0.015, -0.02], [0.065, 0.065, 0.02]],
                               atol=1e-9)
    np.testing.assert_allclose(block_com(), mesh.center_mass)
    assert fixture_mesh(FixtureParams()).is_watertight


def _min_distance(env, block, fixture, T):
    env.set_pose(block, T)
    env.client.performCollisionDetection()
    points = env.client.getClosestPoints(block, fixture, 0.05)
    return min(p[8] for p in points) if points else 0.05


@pytest.mark.parametrize("T_world_fixture", [np.eye(4), TILTED])
def test_block_slides_in_along_the_slot_axis_but_not_when_turned(T_world_fixture):
    params = FixtureParams()
    with SimEnv() as env:
        fixture = add_fixture(env, params, T_world_fixture)
        block = add_block(env)
        seated = T_world_fixture @ seated_block_pose()
        path = [seated @ make_transform(translation=(0, 0, dz))
                for dz in np.linspace(0.08, 0.0005, 40)]
        gaps = [_min_distance(env, block, fixture, T) for T in path]
        assert min(gaps) > 0, "the block touches the fixture on its way in"
        # at the bottom, the floor is 0.5 mm away and the walls about the clearance
        assert gaps[-1] == pytest.approx(0.0005, abs=2e-4)
        turned = seated @ make_transform(euler_to_matrix([0, 0, np.pi / 2]), (0, 0, 0.0005))
        assert _min_distance(env, block, fixture, turned) < -0.005


def test_block_rests_in_a_tilted_fixture_within_its_clearance():
    with SimEnv() as env:
        add_fixture(env, FixtureParams(), TILTED)
        block = add_block(env)
        seated = TILTED @ seated_block_pose()
        env.set_pose(block, seated @ make_transform(translation=(0, 0, 0.002)))
        env.step(480)
        offset = invert_transform(seated) @ env.pose(block)
        # it may slide inside the slot by the clearance along both arms (3 mm each)
        assert np.linalg.norm(offset[:3, 3]) < 0.003 * np.sqrt(2) + 0.001
        assert rotation_angle_rad(np.eye(3), offset[:3, :3]) < np.radians(3)
