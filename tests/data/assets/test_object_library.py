"""Object library: prepared once, cached on disk, loaded with hull collisions."""

import numpy as np

from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.geometry import make_transform
from p2p_data.sim.world import SimEnv


def test_objects_are_memoised_and_cached_on_disk(tmp_path):
    lib = ObjectLibrary(cache_dir=tmp_path)
    a = lib.get("ycb-like", "mug-001")
    assert lib.get("ycb-like", "mug-001") is a
    assert a.urdf.is_file() and (a.urdf.parent / "DONE").is_file()
    stamp = a.urdf.stat().st_mtime_ns
    b = ObjectLibrary(cache_dir=tmp_path).get("ycb-like", "mug-001")
    assert b.urdf == a.urdf and b.urdf.stat().st_mtime_ns == stamp  # reused, not rewritten
    np.testing.assert_allclose(a.mesh.center_mass, 0.0, atol=1e-9)  # body frame = COM


def test_hull_body_matches_the_mesh_bounds(tmp_path):
    lib = ObjectLibrary(cache_dir=tmp_path)
    obj = lib.get("synthetic", "synthetic-000001")
    with SimEnv() as env:
        body = lib.add(env, obj, make_transform(translation=(0, 0, 1.0)))
        lo, hi = (np.array(v) for v in env.client.getAABB(body))
    expected_lo = obj.mesh.bounds[0] + [0, 0, 1.0]
    expected_hi = obj.mesh.bounds[1] + [0, 0, 1.0]
    # pybullet pads AABBs by its collision margin (a few mm)
    np.testing.assert_allclose(lo, expected_lo, atol=6e-3)
    np.testing.assert_allclose(hi, expected_hi, atol=6e-3)


def test_a_union_shape_of_the_shelf_training_pool_is_made_watertight(tmp_path):
    """synthetic-000010, an object of the shelf's training pool (episode 18 of the cpu
    profile's store): with manifold3d 4.0 its union keeps open edges and the mesh pipeline
    refuses it, so generating that store failed; manifold3d < 4 (pyproject) makes it whole."""
    obj = ObjectLibrary(cache_dir=tmp_path).get("synthetic", "synthetic-000010")
    assert obj.mesh.is_watertight and obj.mesh.volume > 0


def test_libraries_of_the_same_settings_share_prepared_objects(tmp_path):
    a = ObjectLibrary(cache_dir=tmp_path / "one").get("ycb-like", "mug-002")
    assert ObjectLibrary(cache_dir=tmp_path / "one").get("ycb-like", "mug-002") is a
    other = ObjectLibrary(cache_dir=tmp_path / "two").get("ycb-like", "mug-002")
    assert other is not a and other.urdf.parent.parent.parent.parent == tmp_path / "two"
