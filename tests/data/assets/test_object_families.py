"""Synthetic and YCB-like families: watertight, graspable, and at rest in pybullet."""

import numpy as np
import pytest
import trimesh

from p2p_data.assets.meshes import prepare_mesh, write_object
from p2p_data.assets.object_sets import load_object, object_names
from p2p_data.assets.shapes import GRASP_WIDTH, superquadric, synthetic_shape
from p2p_data.assets.ycb_like import CATEGORIES, MAX_EXTENT, ycb_like
from p2p_data.sim.world import SimEnv


def _rests_on_a_plane(mesh: trimesh.Trimesh, name: str, tmp_path) -> None:
    prepared = prepare_mesh(mesh, name)
    hull = tmp_path / f"{name}-hull.obj"
    hull.write_text(trimesh.exchange.obj.export_obj(prepared.mesh.convex_hull))
    urdf = write_object(prepared, [hull], tmp_path / name)
    drop = -prepared.mesh.bounds[0, 2] + 0.02
    with SimEnv() as env:
        env.add_plane()
        body = env.load_urdf(urdf, np.array([[1, 0, 0, 0.0], [0, 1, 0, 0], [0, 0, 1, drop],
                                             [0, 0, 0, 1]]))
        assert env.settle(max_steps=4800) is not None, f"{name} never came to rest"
        T = env.pose(body)
    assert np.linalg.norm(T[:2, 3]) < 0.1, f"{name} slid or exploded away"
    assert 0.0 < T[2, 3] < drop


@pytest.mark.parametrize("seed", range(8))
def test_synthetic_shapes_are_valid_and_rest(seed, tmp_path):
    mesh = synthetic_shape(np.random.default_rng(seed))
    assert mesh.is_watertight and mesh.volume > 0 and mesh.body_count == 1
    assert np.sort(mesh.bounding_box_oriented.primitive.extents)[0] <= GRASP_WIDTH
    _rests_on_a_plane(mesh, f"synthetic-{seed}", tmp_path)


@pytest.mark.parametrize("category", list(CATEGORIES))
def test_ycb_like_categories_are_valid_and_rest(category, tmp_path):
    for seed in range(3):
        mesh = ycb_like(category, np.random.default_rng(seed))
        assert mesh.is_watertight and mesh.volume > 0
        extents = np.sort(mesh.bounding_box_oriented.primitive.extents)
        assert extents[0] <= GRASP_WIDTH and extents[-1] <= MAX_EXTENT
    _rests_on_a_plane(mesh, category, tmp_path)


def test_many_synthetic_seeds_stay_valid():
    rng = np.random.default_rng(123)
    for _ in range(40):
        mesh = synthetic_shape(rng)
        assert mesh.is_watertight and mesh.volume > 0


def test_superquadric_known_shapes():
    cube_like = superquadric(0.02, 0.03, 0.04, 0.1, 0.1)
    assert cube_like.volume == pytest.approx(8 * 0.02 * 0.03 * 0.04, rel=0.05)
    ellipsoid = superquadric(0.02, 0.03, 0.04, 1.0, 1.0)
    assert ellipsoid.volume == pytest.approx(4 / 3 * np.pi * 0.02 * 0.03 * 0.04, rel=0.01)


def test_procedural_items_are_the_same_mesh_every_time():
    name = object_names("ycb-like", "test", n=3)[2]
    a, _ = load_object("ycb-like", name)
    b, _ = load_object("ycb-like", name)
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
