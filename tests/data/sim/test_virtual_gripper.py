"""A virtual gripper's contacts while placing are recorded, a real one's fail the attempt."""

import numpy as np
import pytest

from p2p_data.geometry import make_transform
from p2p_data.sim.attempt import Attempt, AttemptConfig, execute
from p2p_data.sim.gripper import PALM_HALF, Gripper, insertion_rotation
from p2p_data.sim.workspace import Workspace
from p2p_data.sim.world import SimConfig, SimEnv

HALF = 0.02  # the object: a 40 mm cube on the floor
DOWN = np.column_stack([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]])  # approach from above
T_PICK = make_transform(DOWN, (0.0, 0.0, HALF + 0.006))
A_INSERT = np.array([0.0, 1.0, 0.0])
T_PLACE = make_transform(insertion_rotation(A_INSERT), (0.0, 0.3, 0.2))


def _run(cfg: AttemptConfig, post: bool):
    """The attempt in a world with (``post``) a 10 mm post where the palm ends up at the
    place, 50 mm along the closing axis: inside the 120 mm palm, 30 mm clear of the cube's
    side and behind the fingers, so only the gripper can touch it."""
    with SimEnv(SimConfig(renderer="tiny")) as env:
        env.add_plane(0.0)
        cube = env.add_box((HALF,) * 3, make_transform(translation=(0, 0, HALF)), mass=0.1)
        gripper = Gripper(env)
        post_id = None
        if post:
            palm_centre = T_PLACE[:3, 3] - (PALM_HALF[2] + 0.045) * A_INSERT
            y_closing = T_PLACE[:3, 1]
            where = palm_centre + 0.05 * y_closing
            post_id = env.add_box((0.005,) * 3, make_transform(translation=where))
        ex = execute(env, gripper, cube, Attempt(T_PICK, A_INSERT, T_PLACE), cfg, Workspace())
    return ex, post_id


def _palm_reaches_the_post() -> bool:
    """The post lies inside the palm's box at the place pose (the test's premise)."""
    with SimEnv(SimConfig(renderer="tiny")) as env:
        g = Gripper(env)
        g.move(T_PLACE)
        lo, hi = env.client.getAABB(g.palm)
    where = T_PLACE[:3, 3] - (PALM_HALF[2] + 0.045) * A_INSERT + 0.05 * T_PLACE[:3, 1]
    return bool(np.all(np.array(lo) < where) and np.all(where < np.array(hi)))


def test_the_post_sits_in_the_palm_at_the_place():
    assert _palm_reaches_the_post()


def test_a_real_gripper_touching_the_post_is_a_collision():
    ex, post = _run(AttemptConfig(gripper_contact="fail"), post=True)
    assert ex.failure == "collision"
    assert f"hits body {post}" in ex.detail
    assert ex.gripper_contact == ""


def test_a_virtual_gripper_touching_the_post_only_records_it():
    ex, post = _run(AttemptConfig(gripper_contact="record"), post=True)
    assert ex.failure is None and ex.T_release is not None
    assert ex.gripper_contact.startswith(f"gripper touches body {post}")


@pytest.mark.parametrize("mode", ["fail", "record"])
def test_without_the_post_both_place_and_record_nothing(mode):
    ex, _ = _run(AttemptConfig(gripper_contact=mode), post=False)
    assert ex.failure is None and ex.gripper_contact == ""


def test_a_bad_gripper_contact_mode_is_refused():
    with pytest.raises(ValueError, match="gripper_contact must be"):
        AttemptConfig(gripper_contact="ignore")
