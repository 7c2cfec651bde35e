"""transforms.json: captures out and back in, poses and intrinsics to 1e-6, depth to 1 mm."""

import json

import numpy as np
import pytest

from p2p_data.camera import world_to_pixels
from p2p_data.errors import UserError
from p2p_data.geometry import make_transform
from p2p_data.interop.transforms_json import export_captures, import_captures
from p2p_data.sim.captures import CaptureConfig, capture
from p2p_data.sim.world import SimConfig, SimEnv


@pytest.fixture(scope="module")
def captures():
    with SimEnv(SimConfig(renderer="tiny")) as env:
        env.add_plane(0.0)
        env.add_box((0.04, 0.03, 0.02), make_transform(translation=(0.0, 0.0, 0.02)))
        return capture(env, (0.0, 0.0, 0.02), CaptureConfig(n_views=6, width=64, height=48))


def test_round_trip_keeps_poses_intrinsics_and_images(captures, tmp_path):
    path = export_captures(captures, tmp_path / "scene")
    back = import_captures(path.parent)
    assert np.abs(back.T_world_cam - captures.T_world_cam).max() < 1e-6
    a, b = back.intrinsics, captures.intrinsics
    assert (a.width, a.height) == (b.width, b.height)
    assert max(abs(a.fx - b.fx), abs(a.fy - b.fy), abs(a.cx - b.cx), abs(a.cy - b.cy)) < 1e-6
    assert np.array_equal(back.rgb, captures.rgb)
    assert np.abs(back.depth - captures.depth).max() <= 0.0005 + 1e-6  # millimetre PNGs


def test_poses_are_opengl_camera_to_world(captures, tmp_path):
    path = export_captures(captures, tmp_path / "scene")
    frame = json.loads(path.read_text())["frames"][0]
    T_gl = np.array(frame["transform_matrix"])
    # OpenGL cameras look along their -z: that is our OpenCV camera's +z
    assert np.allclose(-T_gl[:3, 2], captures.T_world_cam[0][:3, 2])
    assert np.allclose(T_gl[:3, 3], captures.T_world_cam[0][:3, 3])


def test_a_centred_camera_has_its_principal_point_at_half_the_image(tmp_path):
    cap = CaptureConfig(n_views=3, width=160, height=120)
    with SimEnv(SimConfig(renderer="tiny")) as env:
        env.add_plane(0.0)
        caps = capture(env, (0.0, 0.0, 0.0), cap)
    assert (caps.intrinsics.cx, caps.intrinsics.cy) == (79.5, 59.5)  # ours: integer centres
    meta = json.loads(export_captures(caps, tmp_path / "c").read_text())
    assert (meta["cx"], meta["cy"]) == (80.0, 60.0)


def test_nerfstudio_s_rays_through_pixel_centres_meet_our_projection(captures, tmp_path):
    """A known world point, projected by our camera model, lies on the ray that nerfstudio
    casts (from the exported file alone) through that pixel: direction
    ((i + 0.5 - cx) / fx, -(j + 0.5 - cy) / fy, -1) in the OpenGL camera frame."""
    meta = json.loads(export_captures(captures, tmp_path / "scene").read_text())
    frame = meta["frames"][2]
    T_gl = np.array(frame["transform_matrix"])
    point = np.array([0.013, -0.021, 0.03])
    uv, _ = world_to_pixels(point[None], captures.intrinsics, captures.T_world_cam[2])
    i, j = uv[0]  # pixel (index) coordinates: pixel (i, j)'s centre is (i, j) here, theirs + 0.5
    ray = np.array([(i + 0.5 - meta["cx"]) / meta["fl_x"], -(j + 0.5 - meta["cy"]) / meta["fl_y"],
                    -1.0])
    d = T_gl[:3, :3] @ ray
    to_point = point - T_gl[:3, 3]
    off_ray = np.linalg.norm(np.cross(d / np.linalg.norm(d), to_point))
    assert off_ray < 1e-9
    # half a pixel off (the old export) misses by ~half a pixel's footprint at that range
    ray_old = ray + np.array([0.5 / meta["fl_x"], -0.5 / meta["fl_y"], 0.0])
    d_old = T_gl[:3, :3] @ ray_old
    assert np.linalg.norm(np.cross(d_old / np.linalg.norm(d_old), to_point)) > 1e-4


def test_bad_files_are_clear_errors(tmp_path):
    (tmp_path / "transforms.json").write_text("{}")
    with pytest.raises(UserError, match=r"not a readable transforms\.json"):
        import_captures(tmp_path)


def test_export_command_writes_a_stores_episode(block_store, tmp_path, capsys):
    from p2p_data.cli.data import main as data_main
    from p2p_data.store.episodes import open_store, read_arrays

    assert data_main(["export", str(block_store), "--episode", "1", "--out",
                      str(tmp_path / "ep1")]) == 0
    back = import_captures(tmp_path / "ep1")
    stored = read_arrays(open_store(block_store, mode="r"), 1)
    assert np.abs(back.T_world_cam - stored["captures/T_world_cam"]).max() < 1e-6
    assert np.array_equal(back.rgb, stored["captures/rgb"])
    assert data_main(["export", str(block_store), "--episode", "9", "--out",
                      str(tmp_path / "x")]) == 2
    assert "out of range" in capsys.readouterr().err
