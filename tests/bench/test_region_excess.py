"""scripts/region_excess.py: how far points reach past each face of a region's box."""

import importlib.util
from pathlib import Path

import numpy as np

from p2p_data.geometry import OrientedBox

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "region_excess.py"


def _module():
    spec = importlib.util.spec_from_file_location("region_excess", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_face_excess_is_the_reach_past_each_face_in_the_box_frame():
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]  # the box's +y is world -x
    T[:3, 3] = [1.0, 2.0, 0.5]
    box = OrientedBox(T, np.array([0.3, 0.2, 0.1]))
    # in the box frame: one point 6 mm past the -y face, one 40 mm inside the +x face
    local = np.array([[0.0, -0.206, 0.0], [0.26, 0.0, 0.05]])
    world = local @ T[:3, :3].T + T[:3, 3]
    got = _module().face_excess(box, world)  # -x -y -z +x +y +z, mm
    assert np.allclose(got, [-300.0, 6.0, -100.0, -40.0, -200.0, -50.0], atol=0.05)
