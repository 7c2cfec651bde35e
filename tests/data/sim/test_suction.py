"""The suction cup: it lifts what it seals on, and nothing over an edge or a hole."""

import numpy as np
import pytest

from p2p_data.assets.lblock import BLOCK_HEIGHT, add_block
from p2p_data.errors import UserError
from p2p_data.geometry import make_transform, rotation_angle_deg
from p2p_data.sim import END_EFFECTORS, make_end_effector
from p2p_data.sim.attempt import AttemptConfig, pick_and_lift
from p2p_data.sim.suction import CUP_RADIUS, Suction
from p2p_data.sim.world import SimEnv
from p2p_data.tasks.block_insertion import SUCTION_POINT

DOWN = np.diag([1.0, -1.0, -1.0])  # G's z straight down, camera side +x
CFG = AttemptConfig()


def _cup_above(x: float, y: float, z: float, roll_deg: float = 0.0) -> np.ndarray:
    c, s = np.cos(np.radians(roll_deg)), np.sin(np.radians(roll_deg))
    yaw = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return make_transform(yaw @ DOWN, (x, y, z))


def _lift(env: SimEnv, body: int, T_pick: np.ndarray) -> tuple[str | None, str, float]:
    """Pick ``body`` at ``T_pick``: (failure, detail, how high it ends, m)."""
    cup = make_end_effector("suction", env)
    z0 = env.pose(body)[2, 3]
    ex = pick_and_lift(env, cup, body, T_pick, CFG)
    return ex.failure, ex.detail, env.pose(body)[2, 3] - z0


@pytest.fixture
def env():
    with SimEnv() as e:
        e.add_plane(0.0)
        yield e


def test_the_registry_names_both_end_effectors(env):
    assert set(END_EFFECTORS) == {"parallel-jaw", "suction"}
    with pytest.raises(UserError, match="unknown end effector 'magnet'; one of"):
        make_end_effector("magnet", env)


def test_a_cup_on_a_face_lifts_the_block(env):
    block = add_block(env, make_transform(translation=(0.5, 0.0, BLOCK_HEIGHT / 2)))
    env.settle()
    failure, detail, _ = _lift(env, block, _cup_above(0.5 + SUCTION_POINT[0],
                                                      SUCTION_POINT[1], BLOCK_HEIGHT, 30.0))
    assert failure is None, detail
    # held while lifted (pick_and_lift lets go afterwards): the lift checked for slip, and
    # the approach stopped on the top face, not at T_pick
    assert detail == "lifted"


def test_the_cup_holds_the_block_rigidly_while_lifted(env):
    block = add_block(env, make_transform(translation=(0.5, 0.0, BLOCK_HEIGHT / 2)))
    env.settle()
    cup = Suction(env)
    T_pick = _cup_above(0.5 + SUCTION_POINT[0], SUCTION_POINT[1], BLOCK_HEIGHT + 0.004)
    from p2p_data.sim.attempt import _pick, _Run

    run = _Run(env, cup, block, CFG)
    assert _pick(run, T_pick) is None
    T_G_obj = np.linalg.inv(cup.T_world_G) @ env.pose(block)
    assert env.pose(block)[2, 3] == pytest.approx(BLOCK_HEIGHT / 2 + CFG.lift, abs=0.003)
    assert rotation_angle_deg(T_G_obj[:3, :3], DOWN.T) < 1.0
    # the guarded approach ended with the lip on the top face, 4 mm short of T_pick
    assert cup.T_world_G[2, 3] - CFG.lift == pytest.approx(BLOCK_HEIGHT, abs=0.001)
    env.client.removeConstraint(run.constraint)


@pytest.mark.parametrize("shape", ["box", "cylinder"])
def test_a_cup_on_other_shapes_lifts_them(env, shape):
    if shape == "box":
        body = env.add_box((0.03, 0.04, 0.025), make_transform(translation=(0.4, 0.1, 0.025)),
                           mass=0.2)
        top = 0.05
    else:
        body = env.add_cylinder(0.02, 0.06, make_transform(translation=(0.4, 0.1, 0.03)),
                                mass=0.2)
        top = 0.06
    env.settle()
    failure, detail, _ = _lift(env, body, _cup_above(0.4, 0.1, top))
    assert failure is None, detail


def test_a_cup_over_an_edge_does_not_seal(env):
    block = add_block(env, make_transform(translation=(0.5, 0.0, BLOCK_HEIGHT / 2)))
    env.settle()
    # the L's far end is at x = 0.065: a cup centred there hangs half over the edge
    failure, detail, rise = _lift(env, block, _cup_above(0.5 + 0.065, 0.0, BLOCK_HEIGHT))
    assert failure == "grasp_failed" and "does not seal" in detail
    assert abs(rise) < 1e-3


def test_a_cup_over_a_hole_does_not_seal(env):
    hole = 0.012  # a square hole narrower than the 20 mm cup
    frame = []
    for sx, sy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        half = (0.01, hole / 2 + 0.02, 0.02) if sx else (hole / 2, 0.01, 0.02)
        centre = (sx * (hole / 2 + 0.01), sy * (hole / 2 + 0.01), 0.0)
        frame.append((half, make_transform(translation=centre)))
    body = env.add_boxes(frame, make_transform(translation=(0.4, 0.0, 0.02)), mass=0.2)
    env.settle()
    failure, detail, _ = _lift(env, body, _cup_above(0.4, 0.0, 0.04))
    assert failure == "grasp_failed" and "does not seal" in detail


def test_a_cup_that_reaches_nothing_fails(env):
    block = add_block(env, make_transform(translation=(0.5, 0.0, BLOCK_HEIGHT / 2)))
    env.settle()
    failure, detail, _ = _lift(env, block, _cup_above(0.5, 0.0, BLOCK_HEIGHT + 0.05))
    assert failure == "grasp_failed" and "touches nothing" in detail
    assert CUP_RADIUS == 0.01
