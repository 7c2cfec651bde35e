"""Object TSDF from shells: zero level on analytic shapes, and rotation by grid_sample."""

import numpy as np
import pytest
import torch
import trimesh

from p2p_data.camera import Intrinsics, look_at
from p2p_data.geometry import invert_transform, make_transform, random_rotation
from p2p_models.object.shell import render_shell
from p2p_models.object.tsdf import TSDFConfig, rotate_tsdf, shell_tsdf, voxel_centres

INTR = Intrinsics.from_fov(160, 120, 55.0)
CAM = look_at((0.0, -0.15, 0.35), (0.0, 0.0, 0.0))


def _true_sdf(mesh, points):
    """Signed distance (m, negative inside) of points to a watertight mesh (open3d)."""
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(np.asarray(mesh.vertices, np.float32)),
                        o3d.core.Tensor(np.asarray(mesh.faces, np.uint32)))
    return scene.compute_signed_distance(o3d.core.Tensor(points.astype(np.float32))).numpy()


def _in_camera_world_points(tsdf, cam=CAM):
    pts_O = voxel_centres(tsdf.config).reshape(-1, 3)
    T_world_O = cam @ tsdf.T_cam_O
    return pts_O @ T_world_O[:3, :3].T + T_world_O[:3, 3]


def _surface_voxel_error(mesh, tsdf, cam=CAM) -> float:
    """The largest true distance (m) of a voxel the TSDF puts on the surface, the volume
    placed by camera pose ``cam``."""
    sdf = _true_sdf(mesh, _in_camera_world_points(tsdf, cam))
    near = np.abs(tsdf.values.reshape(-1)) < 0.5 / tsdf.config.truncation_voxels
    assert near.sum() > 50
    return float(np.abs(sdf[near]).max())


@pytest.mark.parametrize("mesh", [
    trimesh.creation.box((0.08, 0.05, 0.12)),
    trimesh.creation.cylinder(radius=0.03, height=0.1, sections=64),
], ids=["box", "cylinder"])
def test_oracle_shell_tsdf_zero_level_is_within_a_voxel(mesh):
    mesh = mesh.copy().apply_transform(make_transform(random_rotation(np.random.default_rng(3))))
    shell = render_shell(mesh, INTR, CAM)
    tsdf = shell_tsdf(shell, TSDFConfig())
    sdf = _true_sdf(mesh, _in_camera_world_points(tsdf))
    values = tsdf.values.reshape(-1)
    wrong_side = np.sign(values) != np.sign(sdf)
    assert np.abs(sdf[wrong_side]).max(initial=0.0) <= tsdf.config.voxel_size
    # voxels the TSDF puts on the surface are near the true surface
    near = np.abs(values) < 0.5 / tsdf.config.truncation_voxels
    assert near.sum() > 50
    assert np.abs(sdf[near]).max() <= tsdf.config.voxel_size
    # far from the surface the truncated values agree with the true distances
    far = np.abs(sdf) > tsdf.config.truncation + tsdf.config.voxel_size
    assert np.all(np.sign(values[far]) == np.sign(sdf[far]))


@pytest.mark.parametrize("shift", [(0.01, 0.0, 0.0), (0.0, 0.0, 0.01)])
def test_a_misplaced_camera_fails_the_zero_level_bound(shift):
    """Negative control: the same box's TSDF placed by a camera pose 1 cm off has surface
    voxels more than a voxel (8 mm) from the true surface."""
    mesh = trimesh.creation.box((0.08, 0.05, 0.12)).apply_transform(
        make_transform(random_rotation(np.random.default_rng(3))))
    tsdf = shell_tsdf(render_shell(mesh, INTR, CAM), TSDFConfig())
    assert _surface_voxel_error(mesh, tsdf) <= tsdf.config.voxel_size
    wrong = CAM.copy()
    wrong[:3, 3] += shift
    assert _surface_voxel_error(mesh, tsdf, wrong) > tsdf.config.voxel_size


def test_rotated_tsdf_matches_the_rotated_object():
    mesh = trimesh.creation.box((0.09, 0.04, 0.06))
    cfg = TSDFConfig()
    shell = render_shell(mesh, INTR, CAM)
    tsdf = shell_tsdf(shell, cfg)
    R = random_rotation(np.random.default_rng(7))
    out = rotate_tsdf(torch.from_numpy(tsdf.values), torch.from_numpy(R).float())[0].numpy()
    # the object turned by R about the volume centre, in the volume's (camera) axes
    T_world_O = CAM @ tsdf.T_cam_O
    turned = mesh.copy().apply_transform(invert_transform(T_world_O))
    turned.apply_transform(make_transform(R))
    sdf = _true_sdf(turned, voxel_centres(cfg).reshape(-1, 3))
    values = out.reshape(-1)
    wrong_side = np.sign(values) != np.sign(sdf)
    assert wrong_side.mean() < 0.01
    assert np.abs(sdf[wrong_side]).max(initial=0.0) <= cfg.voxel_size  # within a voxel


def test_rotation_batches_and_identity():
    vol = torch.rand(16, 16, 16) * 2 - 1
    eye = torch.eye(3).expand(3, 3, 3)
    out = rotate_tsdf(vol, eye)
    assert out.shape == (3, 16, 16, 16)
    assert torch.allclose(out[1], vol, atol=1e-5)
    # a quarter turn about z maps the +x neighbour of the centre to +y
    vol = torch.ones(9, 9, 9)
    vol[4, 4, 6] = -1.0  # (z, y, x): a point at +x
    Rz = torch.tensor([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    out = rotate_tsdf(vol, Rz)[0]
    assert out[4, 6, 4] == pytest.approx(-1.0, abs=1e-5)  # now at +y
    assert out[0, 0, 0] == pytest.approx(1.0)  # outside stays outside


@pytest.fixture(scope="module")
def shelf_objects():
    """(key, mesh) of every item of the shelf's train and test pools."""
    from p2p_data.assets.object_library import ObjectLibrary
    from p2p_data.tasks.shelf_scene import ShelfTaskConfig, object_pool

    cfg, lib, out = ShelfTaskConfig(), ObjectLibrary("hull"), []
    for split in ("train", "test"):
        set_name, names, _ = object_pool(cfg, split, lib)
        out += [(f"{set_name}/{n}", lib.get(set_name, n).mesh) for n in names]
    return out


def test_the_shelf_volume_holds_every_train_and_test_object_at_any_rotation(shelf_objects):
    from p2p_data.tasks import get_task

    res, voxel = get_task("shelf").object_volume
    cfg = TSDFConfig(resolution=res, voxel_size=voxel)
    span = res * voxel - 2 * cfg.truncation
    sides, radii = {}, {}
    for key, mesh in shelf_objects:
        sides[key] = float(np.ptp(mesh.vertices, axis=0).max())
        centre = mesh.bounds.mean(axis=0)  # the volume centres on the bounding box
        radii[key] = float(np.linalg.norm(mesh.vertices - centre, axis=1).max())
    assert len(sides) == 128
    assert max(sides.values()) < span  # every object fits, as it lies in any axis frame
    assert max(radii.values()) < res * voxel / 2  # and in the inscribed ball: any rotation
    assert max(sides.values()) > 32 * 0.008 - 2 * 3 * 0.008  # the old 32 x 8 mm did not


def test_the_largest_shelf_object_gets_a_tsdf_the_old_volume_refused(shelf_objects):
    from p2p_data.tasks import get_task
    from p2p_models.object.tsdf import ObjectTooLarge

    key, mesh = max(shelf_objects, key=lambda km: np.ptp(km[1].vertices, axis=0).max())
    side = int(np.argmax(np.ptp(mesh.vertices, axis=0)))
    eye = np.zeros(3)
    eye[(side + 1) % 3] = 0.5  # looking across the longest side
    cam = look_at(eye, (0.0, 0.0, 0.0), up=np.eye(3)[side])
    shell = render_shell(mesh, INTR, cam)
    res, voxel = get_task("shelf").object_volume
    tsdf = shell_tsdf(shell, TSDFConfig(resolution=res, voxel_size=voxel))
    assert (tsdf.values < 0).sum() > 100, key
    with pytest.raises(ObjectTooLarge, match=r"raise TSDFConfig\.resolution"):
        shell_tsdf(shell, TSDFConfig())
