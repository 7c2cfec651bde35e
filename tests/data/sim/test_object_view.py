"""The wrist object view, fixed and framed: known sizes in pixels."""

import math

import numpy as np
import pytest

from p2p_data.camera import Intrinsics
from p2p_data.errors import ConfigError
from p2p_data.geometry import make_transform
from p2p_data.sim.object_view import ObjectViewConfig, framed_distance, mask_fill, object_view
from p2p_data.sim.world import SimConfig, SimEnv


def test_mask_fill_is_the_larger_share_of_the_bounding_box():
    mask = np.zeros((120, 160), bool)
    assert mask_fill(mask) == 0.0
    mask[10:40, 20:60] = True  # 30 of 120 rows, 40 of 160 columns
    assert mask_fill(mask) == pytest.approx(0.25)
    mask[10:40, 20:120] = True  # now 100 of 160 columns
    assert mask_fill(mask) == pytest.approx(100 / 160)


def test_framed_distance_scales_inversely_with_size_and_is_clipped():
    mask = np.zeros((120, 160), bool)
    mask[0:30, 0:10] = True  # spans 0.25 of the height from 0.4 m
    assert framed_distance(mask, 0.4, 0.5, 0.1, 1.0) == pytest.approx(0.2)
    assert framed_distance(mask, 0.4, 0.125, 0.1, 1.0) == pytest.approx(0.8)
    assert framed_distance(mask, 0.4, 0.5, 0.3, 1.0) == pytest.approx(0.3)  # nearest allowed
    assert framed_distance(np.zeros_like(mask), 0.4, 0.5, 0.1, 1.0) == 0.4  # nothing seen


def _cube_views(half: float, cfgs):
    with SimEnv(SimConfig(renderer="tiny")) as env:
        env.add_plane(0.0)
        body = env.add_box((half,) * 3, make_transform(translation=(0.0, 0.0, half)))
        return [object_view(env, body, np.array([0.0, 0.0, half]), c) for c in cfgs]


@pytest.mark.parametrize("half", [0.03, 0.1])
def test_a_framed_view_fills_its_share_at_the_distance_size_implies(half):
    fixed_cfg, framed_cfg = ObjectViewConfig(), ObjectViewConfig(fill=0.7)
    fixed, framed = _cube_views(half, [fixed_cfg, framed_cfg])
    assert np.allclose(fixed.camera.T_world_cam[:3, 3],
                       _eye(fixed_cfg, half, fixed_cfg.distance))  # unframed: at distance
    d = np.linalg.norm(framed.camera.T_world_cam[:3, 3] - [0.0, 0.0, half])
    first = fixed_cfg.distance * mask_fill(fixed.mask) / 0.7  # the first move alone
    assert abs(d - first) < 0.1 * first  # the second move corrects for perspective
    # the camera looks along the same line, from nearer for the 6 cm cube, farther for 20 cm
    assert np.allclose(framed.camera.T_world_cam[:3, 3], _eye(fixed_cfg, half, d))
    assert (d < fixed_cfg.distance) == (half == 0.03)
    # the framed box spans 70% of the image, several times the small cube's unframed share
    assert mask_fill(framed.mask) == pytest.approx(0.7, abs=0.03)
    if half == 0.03:
        assert framed.mask.sum() > 4 * fixed.mask.sum()


def _eye(cfg: ObjectViewConfig, half: float, d: float) -> np.ndarray:
    el, az = math.radians(cfg.elevation_deg), math.radians(cfg.azimuth_deg)
    return np.array([0.0, 0.0, half]) + d * np.array(
        [math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


def test_framing_settings_are_validated():
    with pytest.raises(ConfigError, match="fill must be in"):
        ObjectViewConfig(fill=1.5)
    with pytest.raises(ConfigError, match="min_distance <= distance <= max_distance"):
        ObjectViewConfig(distance=0.6)
    assert Intrinsics.from_fov(160, 120, ObjectViewConfig().fov_y_deg).width == 160
