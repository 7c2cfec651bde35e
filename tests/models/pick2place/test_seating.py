"""The side-margin check of a seated placement, on a scene of a level floor and boxes whose
depth renders are exact (ray-box slabs), so the answer is known."""

from types import SimpleNamespace

import numpy as np
import pytest

from p2p_data.camera import Intrinsics
from p2p_data.geometry import make_transform
from p2p_models.pick2place.candidates import Candidates
from p2p_models.pick2place.seating import side_clear, side_offsets

HALF = 0.03
"""Half edge (m) of the cube placed."""
D = np.array([0.0, np.cos(np.radians(20)), -np.sin(np.radians(20))])
"""Into the shelf (+y) and 20 degrees down, as the shelf's directions."""


class FloorAndBoxes:
    """The plane z = 0 and axis-aligned boxes ``(lo, hi)``, rendered exactly (z-depth)."""

    def __init__(self, boxes=()):
        self.boxes = [(np.asarray(lo, float), np.asarray(hi, float)) for lo, hi in boxes]

    def render_depth(self, intr, T_world_cam, height=None, width=None):
        u, v = np.meshgrid(np.arange(intr.width), np.arange(intr.height))
        rays = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones_like(u)],
                        -1).astype(float) @ T_world_cam[:3, :3].T  # z-depth: rays have z = 1
        o = T_world_cam[:3, 3]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(rays[..., 2] < 0, -o[2] / rays[..., 2], np.inf)
            for lo, hi in self.boxes:
                a, b = (lo - o) / rays, (hi - o) / rays
                near = np.nanmax(np.minimum(a, b), -1)
                far = np.nanmin(np.maximum(a, b), -1)
                t = np.where((near <= far) & (near > 0), np.minimum(t, near), t)
        return np.where(np.isfinite(t), t, 0.0).astype(np.float32)


def _cube_points(n=7):
    ax = np.linspace(-HALF, HALF, n)
    return np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1).reshape(-1, 3)


def _check(boxes, margin=0.008):
    """side_clear for the cube resting 5 mm over the floor at the origin, inserted along
    ``D``, in a scene of the floor and ``boxes``."""
    pts = _cube_points()
    c = Candidates(None, SimpleNamespace(inside_points=lambda: pts), [], None,
                   FloorAndBoxes(boxes), Intrinsics.from_fov(8, 8, 60.0), D[None],
                   np.eye(4)[None], np.zeros((1, 8, 8), np.float32), np.zeros(3), 0.4,
                   side_margin=margin)
    p = SimpleNamespace(T_world_O=make_transform(translation=(0.0, 0.0, HALF + 0.005)),
                        a_insert=D)
    return side_clear(p, c)


def test_side_offsets_are_level_to_the_sides_and_ahead_and_up_across_the_direction():
    off = side_offsets(D, 0.01)
    assert off.shape == (4, 3)
    np.testing.assert_allclose(np.linalg.norm(off, axis=1), 0.01)
    np.testing.assert_allclose(off[[0, 1, 3]] @ D, 0.0, atol=1e-12)  # across d
    np.testing.assert_allclose(off[:3, 2], 0.0, atol=1e-12)  # level
    np.testing.assert_allclose(off[2], (0.0, 0.01, 0.0), atol=1e-12)  # ahead: +y
    assert off[3, 2] > 0.009  # up
    assert side_offsets(np.array([0.0, 0.0, -1.0]), 0.01).shape == (4, 3)


def test_a_level_floor_alone_leaves_the_margin():
    assert _check([])


@pytest.mark.parametrize("gap, clear", [(0.004, False), (0.02, True)])
def test_a_box_beside_the_path_within_the_margin_is_not_clear(gap, clear):
    # a box to the cube's +x side, from behind the start of its path to past its end
    box = ((HALF + gap, -0.3, 0.0), (HALF + gap + 0.05, 0.3, 0.1))
    assert _check([box]) is clear
    assert _check([box], margin=0.0)  # no margin asked: always


@pytest.mark.parametrize("gap, clear", [(0.01, False), (0.04, True)])
def test_a_box_ahead_that_stops_the_object_before_the_floor_is_not_clear(gap, clear):
    # along +y, ``gap`` past the cube's front: at 10 mm it stops the slide (10.6 mm along
    # D) before the floor does (5 mm down: 14.6 mm along D); at 40 mm the floor stops it
    assert _check([((-0.1, HALF + gap, 0.0), (0.1, HALF + gap + 0.05, 0.1))]) is clear
