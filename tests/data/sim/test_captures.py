"""Capture viewpoints and multi-view rendering."""

import math

import numpy as np
import pytest

from p2p_data.camera import world_to_pixels
from p2p_data.errors import ConfigError
from p2p_data.geometry import make_transform
from p2p_data.sim.captures import CaptureConfig, capture, viewpoints
from p2p_data.sim.world import SimConfig, SimEnv

CENTRE = np.array([0.1, -0.2, 0.3])


def test_default_is_24_views_on_three_rings_looking_at_the_centre():
    cfg = CaptureConfig()
    poses = viewpoints(CENTRE, cfg)
    assert poses.shape == (24, 4, 4)
    offsets = poses[:, :3, 3] - CENTRE
    np.testing.assert_allclose(np.linalg.norm(offsets, axis=1), cfg.radius, atol=1e-9)
    elevations = np.degrees(np.arcsin(offsets[:, 2] / cfg.radius))
    np.testing.assert_allclose(np.sort(np.unique(elevations.round(6))), cfg.elevations_deg)
    for T in poses:
        uv, _ = world_to_pixels(CENTRE[None], cfg.intrinsics, T)
        np.testing.assert_allclose(uv[0], [cfg.intrinsics.cx, cfg.intrinsics.cy], atol=1e-9)
        assert T[2, 1] < 0  # image down points away from world +Z
    # azimuths of one ring are evenly spaced over the full circle
    ring = offsets[np.isclose(elevations, 25.0)]
    az = np.sort(np.degrees(np.arctan2(ring[:, 1], ring[:, 0])) % 360)
    np.testing.assert_allclose(np.diff(az), 45.0, atol=1e-9)


def test_partial_azimuth_range_spans_its_ends():
    cfg = CaptureConfig(n_views=5, elevations_deg=(30.0,), azimuth_range_deg=(-150.0, -30.0))
    off = viewpoints((0, 0, 0), cfg)[:, :3, 3]
    az = np.degrees(np.arctan2(off[:, 1], off[:, 0]))
    np.testing.assert_allclose(az, [-150, -120, -90, -60, -30], atol=1e-9)


@pytest.mark.parametrize("kwargs,match", [
    ({"n_views": 10}, "multiple"),
    ({"width": 4}, "image size"),
    ({"radius": 0.01}, "near < radius"),
    ({"azimuth_range_deg": (10.0, 0.0)}, "azimuth"),
    ({"elevations_deg": (95.0, 45.0, 20.0)}, "elevations"),
])
def test_bad_capture_configs_name_the_problem(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        CaptureConfig(**kwargs)


def test_capture_stacks_views_with_shared_intrinsics():
    cfg = CaptureConfig(n_views=6, width=40, height=30, elevations_deg=(30.0, 60.0))
    with SimEnv(SimConfig(renderer="tiny")) as env:
        env.add_plane()
        body = env.add_sphere(0.05, make_transform(translation=(0, 0, 0.05)))
        cap = capture(env, (0, 0, 0.05), cfg)
    assert cap.rgb.shape == (6, 30, 40, 3) and cap.depth.shape == (6, 30, 40)
    assert cap.T_world_cam.shape == (6, 4, 4) and cap.renderer == "tiny"
    # a sphere at the centre is seen in the middle of every view, at the z-depth where the ray
    # through pixel (u, v) = (20, 15) meets it (solved analytically)
    intr = cfg.intrinsics
    ray_cam = np.array([(20 - intr.cx) / intr.fx, (15 - intr.cy) / intr.fy, 1.0])
    for i in range(6):
        T = cap.T_world_cam[i]
        d, o = T[:3, :3] @ ray_cam, T[:3, 3] - np.array([0, 0, 0.05])
        a, b, c = d @ d, 2 * d @ o, o @ o - 0.05**2
        z = (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a)  # ray_cam has unit z: t is z-depth
        assert cap.seg[i, 15, 20] == body
        assert cap.depth[i, 15, 20] == pytest.approx(z, abs=2e-4)
    assert math.isclose(cap.camera(2).near, cfg.near)
