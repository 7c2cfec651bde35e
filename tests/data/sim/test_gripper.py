"""The virtual gripper: frame conventions, jaw closing, workspace."""

import numpy as np
import pytest

from p2p_data.geometry import make_transform
from p2p_data.sim.gripper import FINGER_HALF, MAX_OPENING, Gripper, insertion_rotation
from p2p_data.sim.workspace import PAPER_BALL_CENTRE, Workspace
from p2p_data.sim.world import SimConfig, SimEnv


@pytest.mark.parametrize("a", [(0, 1, 0), (0.3, 0.9, -0.3), (1, 0, 0.2), (0, 0, -1), (0, 0, 1)])
def test_insertion_rotation_palm_along_insert_camera_up(a):
    R = insertion_rotation(a)
    a = np.asarray(a, float) / np.linalg.norm(a)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(R), 1.0)
    np.testing.assert_allclose(R[:, 2], a, atol=1e-12)
    if abs(a[2]) < 0.999:
        # camera side (x) is the world up made orthogonal to a: as up as it can be
        up = np.array([0, 0, 1.0]) - a[2] * a
        np.testing.assert_allclose(R[:, 0], up / np.linalg.norm(up), atol=1e-12)
    else:
        np.testing.assert_allclose(R[:, 0], [1, 0, 0], atol=1e-12)


def test_insertion_rotation_rejects_zero():
    with pytest.raises(ValueError, match="non-zero"):
        insertion_rotation((0, 0, 0))


def test_close_on_box_stops_at_its_width():
    with SimEnv(SimConfig(renderer="tiny")) as env:
        box = env.add_box((0.02, 0.03, 0.05), make_transform(translation=(0, 0.004, 0.05)))
        g = Gripper(env)
        # closing axis y along the box's 60 mm side, box centre 4 mm off the TCP
        R = np.column_stack([[1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
        g.move(make_transform(R, (0, 0, 0.05)), MAX_OPENING)
        opening = g.close_on(box)
        assert opening == pytest.approx(0.060, abs=1e-3)
        # each finger stops on its own face: the +y finger 4 mm further out
        y_plus = env.pose(g.fingers[0])[1, 3] - FINGER_HALF[1]
        assert y_plus == pytest.approx(0.004 + 0.03, abs=1e-3)
        g.move(make_transform(R, (0.2, 0, 0.05)), MAX_OPENING)  # nothing between the jaws
        assert g.close_on(box) is None


def test_workspace_ball():
    ws = Workspace(limited=True)
    c = np.array(PAPER_BALL_CENTRE)
    inside = ws.contains(c + np.array([[0, 0, 0], [0.49, 0, 0], [0, 0.51, 0]]))
    assert inside.tolist() == [True, True, False]
    assert Workspace().contains(np.array([[9.0, 9, 9]])).all()


def test_the_frames_cross_product_is_numpys_bit_for_bit():
    from p2p_data.sim.gripper import _cross

    rng = np.random.default_rng(5)
    for a, b in rng.normal(size=(2000, 2, 3)):
        assert np.array_equal(_cross(a, b), np.cross(a, b))


def test_parking_leaves_the_jaws_fully_open_out_of_the_scene():
    from p2p_data.sim.end_effector import PARK
    from p2p_data.sim.gripper import PALM_Z

    with SimEnv() as env:
        g = Gripper(env)
        g.move(np.eye(4), 0.02)
        g.park()
        assert np.array_equal(g.T_world_G, PARK) and g.opening == pytest.approx(MAX_OPENING)
        palm = PARK @ make_transform(translation=(0.0, 0.0, PALM_Z))
        assert np.allclose(env.pose(g.palm)[:3, 3], palm[:3, 3], atol=1e-6)
