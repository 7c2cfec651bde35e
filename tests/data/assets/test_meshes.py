"""Mesh pipeline: repair or reject, centring, mass, convex parts cached by content."""

import time

import numpy as np
import pytest
import trimesh

from p2p_data.assets.lblock import block_mesh
from p2p_data.assets.meshes import (
    DecompositionConfig,
    MeshError,
    convex_parts,
    mesh_hash,
    prepare_mesh,
    write_object,
)
from p2p_data.sim.world import SimEnv


def test_prepare_centres_at_the_com_with_mass_from_density():
    box = trimesh.creation.box(extents=[0.1, 0.05, 0.02])
    box.apply_translation([1.0, 2.0, 3.0])
    p = prepare_mesh(box, "box", density=1000.0)
    np.testing.assert_allclose(p.mesh.center_mass, 0, atol=1e-12)
    assert p.mass == pytest.approx(1000 * 0.1 * 0.05 * 0.02)
    # solid box: Ixx = m (y^2 + z^2) / 12
    assert p.inertia[0, 0] == pytest.approx(p.mass * (0.05**2 + 0.02**2) / 12)


def test_scale_converts_to_metres_and_absurd_sizes_are_rejected():
    mm = trimesh.creation.box(extents=[60.0, 40.0, 20.0])
    assert prepare_mesh(mm, "mm-box", scale=0.001).mesh.extents.max() == pytest.approx(0.06)
    with pytest.raises(MeshError, match="wrong units"):
        prepare_mesh(mm, "mm-box")


def test_small_holes_are_repaired_and_open_meshes_rejected():
    box = trimesh.creation.box(extents=[0.05, 0.05, 0.05])
    holed = trimesh.Trimesh(box.vertices, box.faces[1:])  # one triangle missing
    assert not holed.is_watertight
    assert prepare_mesh(holed, "holed").mesh.is_watertight
    sheet = trimesh.creation.box(extents=[0.05, 0.05, 0.05])
    open_mesh = trimesh.Trimesh(sheet.vertices, sheet.faces[:6])  # three faces of a cube
    with pytest.raises(MeshError, match="open-mesh: not watertight"):
        prepare_mesh(open_mesh, "open-mesh")


def test_degenerate_meshes_give_clear_errors():
    flat = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2], [0, 1, 2]])
    with pytest.raises(MeshError, match="degenerate"):
        prepare_mesh(flat, "flat")
    nan = trimesh.creation.box()
    nan.vertices[0] = np.nan
    with pytest.raises(MeshError, match="NaN"):
        prepare_mesh(nan, "nan")


def test_convex_mesh_is_its_own_part(tmp_path):
    box = trimesh.creation.box(extents=[0.05, 0.04, 0.03])
    parts, cached = convex_parts(box, cache_dir=tmp_path)
    assert len(parts) == 1 and not cached


def test_decomposition_is_cached_by_content(tmp_path):
    mesh = prepare_mesh(block_mesh(), "ell").mesh
    cfg = DecompositionConfig(max_convex_hull=4)
    t0 = time.perf_counter()
    parts, cached = convex_parts(mesh, cfg, tmp_path)
    first = time.perf_counter() - t0
    assert not cached and len(parts) >= 2
    for part in parts:
        assert trimesh.load(part, force="mesh").is_convex
    t0 = time.perf_counter()
    again, cached = convex_parts(mesh, cfg, tmp_path)
    second = time.perf_counter() - t0
    assert cached and again == parts
    print(f"coacd on the L-block: {first:.2f} s decomposing, {1000 * second:.1f} ms from cache")
    # another mesh or other settings get their own entry
    assert mesh_hash(mesh, repr(cfg)) != mesh_hash(mesh, repr(DecompositionConfig()))


def test_written_urdf_loads_with_its_mass(tmp_path):
    p = prepare_mesh(trimesh.creation.box(extents=[0.06, 0.04, 0.02]), "my box", density=500)
    parts, _ = convex_parts(p.mesh, cache_dir=tmp_path / "cache")
    urdf = write_object(p, parts, tmp_path / "obj")
    assert (tmp_path / "obj" / "visual.obj").is_file()
    with SimEnv() as env:
        body = env.load_urdf(urdf)
        assert env.client.getDynamicsInfo(body, -1)[0] == pytest.approx(p.mass)
