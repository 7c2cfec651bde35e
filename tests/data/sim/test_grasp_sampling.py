"""Antipodal grasps on analytic shapes."""

import numpy as np
import trimesh

from p2p_data.sim.grasp_sampling import antipodal_grasps


def test_box_grasps_close_across_parallel_faces():
    box = trimesh.creation.box(extents=(0.05, 0.04, 0.2))  # 200 mm tall: only x or y fit
    grasps = antipodal_grasps(box, np.random.default_rng(0), 400, approach_cone_deg=90)
    assert len(grasps) > 50
    for T in grasps:
        y = T[:3, 1]
        assert max(abs(y[0]), abs(y[1])) > 0.89  # friction cone around a face normal
        assert abs(y[2]) < 0.45
        np.testing.assert_allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-9)


def test_approach_within_cone_of_down_and_tcp_behind_contacts():
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.03)
    grasps = antipodal_grasps(sphere, np.random.default_rng(1), 300, approach_cone_deg=45,
                              tip_offset=0.006)
    assert grasps
    for T in grasps:
        assert T[:3, 2] @ [0, 0, -1.0] >= np.cos(np.radians(45)) - 1e-9
        # the contacts' midpoint is 6 mm ahead of the TCP; on a sphere a chord within the
        # friction cone (half angle atan 0.5) has its midpoint within r sin(atan 0.5) of the
        # centre (plus 1 mm for the icosphere's facets)
        ahead = T[:3, 3] + 0.006 * T[:3, 2]
        assert np.linalg.norm(ahead) <= 0.03 * np.sin(np.arctan(0.5)) + 1e-3


def test_too_wide_object_has_no_grasp():
    box = trimesh.creation.box(extents=(0.12, 0.12, 0.12))
    assert antipodal_grasps(box, np.random.default_rng(0), 200) == []


def test_same_generator_same_grasps():
    box = trimesh.creation.box(extents=(0.05, 0.04, 0.1))
    a = antipodal_grasps(box, np.random.default_rng(5), 100)
    b = antipodal_grasps(box, np.random.default_rng(5), 100)
    assert np.array_equal(np.array(a), np.array(b))
