"""Seat search: the deepest slide over rolls and offsets on synthetic slots, known answers."""

from types import SimpleNamespace

import numpy as np
import pytest

from p2p_data.camera import Intrinsics, depth_to_world_points
from p2p_data.geometry import euler_to_matrix, make_transform
from p2p_data.sim.captures import CaptureSet
from p2p_models.pick2place.candidates import swept_down, within
from p2p_models.pick2place.policy import Placement
from p2p_models.pick2place.seat_search import (
    SeatSearchConfig,
    leading_points,
    pick_seat,
    seat_search,
    slide_stops,
)
from p2p_models.scene.views import view_rotation

PIXEL, PIXELS = 0.00025, 800  # a 0.2 m patch
RIM, FLOOR = 0.30, 0.32  # the fixture's top and the slot's floor, along the rays (m)


def slot_patch(half: tuple[float, float], centre=(0.0, 0.0), angle_deg: float = 0.0
               ) -> np.ndarray:
    """(P, P) depth of a flat top at RIM with a rectangular slot to FLOOR: half sizes
    ``half`` (m), centred at ``centre`` (patch x, y), turned by ``angle_deg`` about z."""
    ax = (np.arange(PIXELS) + 0.5) * PIXEL - PIXELS * PIXEL / 2
    x, y = np.meshgrid(ax, ax, indexing="xy")
    a = np.radians(angle_deg)
    u = np.cos(a) * (x - centre[0]) + np.sin(a) * (y - centre[1])
    v = -np.sin(a) * (x - centre[0]) + np.cos(a) * (y - centre[1])
    inside = (np.abs(u) < half[0]) & (np.abs(v) < half[1])
    return np.where(inside, FLOOR, RIM).astype(np.float32)


def block_points(half: tuple[float, float], step: float = 0.0005) -> np.ndarray:
    """(N, 3) a flat block's bottom face (z = 0) of half sizes ``half`` (m)."""
    xs = np.arange(-half[0], half[0] + 1e-9, step)
    ys = np.arange(-half[1], half[1] + 1e-9, step)
    x, y = np.meshgrid(xs, ys)
    return np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], -1)


def test_the_block_slides_to_the_floor_only_within_the_clearance():
    """A 40 x 20 mm block over a slot 3 mm wider: moved up to 1.5 mm it drops to the
    floor, moved 2 mm or more it stops on the rim."""
    depth = slot_patch((0.0215, 0.0115))
    offsets = np.array([[0, 0], [0.001, 0], [0, -0.001], [0.0025, 0], [0, 0.003]])
    stops = slide_stops(depth, PIXEL, block_points((0.02, 0.01)), offsets, np.zeros(1))[0]
    assert stops == pytest.approx([FLOOR, FLOOR, FLOOR, RIM, RIM], abs=1e-6)


FLAT = {"roll_deg": 0.0, "tilt_deg": 0.0, "offset_step": 0.0005}


def test_the_search_moves_a_placement_3mm_off_to_the_slot_middle():
    cfg = SeatSearchConfig(**FLAT)
    depth = slot_patch((0.0215, 0.0115), centre=(-0.003, 0.002))
    stops = slide_stops(depth, PIXEL, block_points((0.02, 0.01)), cfg.offsets(), cfg.rolls())
    _, i, j = pick_seat(stops[None], cfg)
    # the free offsets are x in [-4.5, -2] mm (strict edges), y in [0.5, 3.5] mm: their
    # middle to within one 0.5 mm step
    assert cfg.offsets()[j] == pytest.approx([-0.003, 0.002], abs=5.1e-4)
    assert stops[i, j] == pytest.approx(FLOOR)


def test_the_search_finds_a_slot_turned_2_degrees():
    """A 100 x 20 mm bar 2 degrees off its slot fits no offset: 2 degrees over 50 mm is
    1.7 mm, more than the 1 mm clearance; turning it 2 degrees does."""
    cfg = SeatSearchConfig(offset=0.002, offset_step=0.0005, tilt_deg=0.0)
    depth = slot_patch((0.051, 0.011), angle_deg=2.0)
    stops = slide_stops(depth, PIXEL, block_points((0.05, 0.01)), cfg.offsets(), cfg.rolls())
    assert stops[len(cfg.rolls()) // 2].max() == pytest.approx(RIM)
    _, i, _ = pick_seat(stops[None], cfg)
    assert np.degrees(cfg.rolls()[i]) == pytest.approx(2.0)


def test_a_placement_that_already_fits_or_finds_nothing_is_kept():
    cfg = SeatSearchConfig(**FLAT)
    pts = block_points((0.02, 0.01))
    fits = slide_stops(slot_patch((0.0215, 0.0115)), PIXEL, pts, cfg.offsets(), cfg.rolls())
    assert pick_seat(fits[None], cfg) is None
    flat = np.full((PIXELS, PIXELS), RIM, np.float32)
    stops = slide_stops(flat, PIXEL, pts, cfg.offsets(), cfg.rolls())
    assert pick_seat(stops[None], cfg) is None


def test_a_slide_past_the_fixture_is_not_taken():
    """A 4 mm block on the fixture's flat top, its edge 3 mm away: offsets of 5 mm clear
    the edge and would let it fall 10 cm to the table, more than ``max_gain``, so the
    search keeps the placement."""
    cfg = SeatSearchConfig(**FLAT)
    depth = np.full((PIXELS, PIXELS), RIM, np.float32)
    depth[:, 412:] = 0.40  # x >= 3 mm: past the fixture's edge
    stops = slide_stops(depth, PIXEL, block_points((0.002, 0.002)), cfg.offsets(), cfg.rolls())
    assert stops.max() == pytest.approx(0.40)
    assert pick_seat(stops[None], cfg) is None
    assert pick_seat(stops[None], SeatSearchConfig(**FLAT, max_gain=0.2)) is not None


def test_leading_points_keep_the_front_of_each_column():
    r = np.array([[0.0002, 0, -0.01], [0.0003, 0, 0.01], [0.0015, 0, 0.0]])
    assert sorted(leading_points(r, 0.001)[:, 2].tolist()) == [0.0, 0.01]


class SlotScene:
    """A fixture's flat top with a rectangular slot ``DEPTH`` deep, cast analytically:
    rim plane through ``C0`` with normal ``-s``, slot axes ``e1``, ``e2``, half sizes
    ``half``; rays that enter the slot's opening end on its floor (walls left out)."""

    DEPTH = 0.02

    def __init__(self, C0, s, e1, e2, half):
        self.C0, self.s, self.e1, self.e2, self.half = C0, s, e1, e2, half

    def render_parallel(self, T, size, pixels):
        ax = (np.arange(pixels) + 0.5) * size / pixels - size / 2
        x, y = np.meshgrid(ax, ax, indexing="xy")
        o = T[:3, 3] + np.stack([x, y, np.zeros_like(x)], -1) @ T[:3, :3].T
        d = T[:3, 2]
        t = ((self.C0 - o) @ self.s) / (d @ self.s)
        h = o + t[..., None] * d - self.C0
        inside = (np.abs(h @ self.e1) < self.half[0]) & (np.abs(h @ self.e2) < self.half[1])
        t_floor = ((self.C0 + self.DEPTH * self.s - o) @ self.s) / (d @ self.s)
        return np.where(inside, t_floor, t).astype(np.float32)


def test_seat_search_turns_and_moves_the_placement_onto_the_slot():
    """A placement along a tilted direction, its slot's axis turned 2 degrees from the
    direction, its sides 2 degrees about it, its middle 3 mm and 1 mm off: the search
    turns the direction onto the slot's axis, the object to the slot's sides and over its
    middle, seats it at the floor less clearance plus press, and moves the gripper with it
    rigidly."""
    d = np.array([0.3, 0.0, -1.0]) / np.linalg.norm([0.3, 0.0, -1.0])
    R_P = view_rotation(d)
    centre = np.array([0.5, 0.1, 0.2])
    F = R_P @ euler_to_matrix((np.radians(2.0), 0.0, 0.0))
    a = np.radians(2.0)
    Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])
    C0 = centre + F @ np.array([-0.003, 0.001, 0.05])
    scene = SlotScene(C0, F[:, 2], F @ Rz[:, 0], F @ Rz[:, 1], (0.0215, 0.0115))
    pts_O = block_points((0.02, 0.01))
    up = np.array([0.0, 0.0, 0.01])
    pts_O = np.concatenate([pts_O + up, pts_O - up])  # 20 mm thick
    c = SimpleNamespace(seat_search=SeatSearchConfig(), seat_scene=lambda centre: scene,
                        seat_points=pts_O, seat_gap=0.0,
                        tsdf=SimpleNamespace(inside_points=lambda: pts_O))
    T_world_O = make_transform(R_P, centre)  # the volume frame's axes along the patch's
    T_place = T_world_O @ make_transform(translation=(0.0, 0.0, -0.05))
    p = Placement(1.0, 0, 0, (0, 0), d, np.eye(3), np.eye(4), T_place, T_world_O)
    q = seat_search(p, c, clearance=0.005, press=0.03)
    assert np.degrees(np.arccos(np.clip(q.a_insert @ F[:, 2], -1, 1))) < 0.1
    local = F.T @ (q.T_world_O[:3, 3] - centre)
    # the bottom face (10 mm ahead of the centre) on the floor, 70 mm ahead of it
    assert local == pytest.approx([-0.003, 0.001, 0.06 - 0.005 + 0.03], abs=5e-4)
    assert q.T_world_O[:3, :3] == pytest.approx(F @ Rz, abs=np.radians(0.6))
    rel = np.linalg.inv(q.T_world_O) @ q.T_place
    assert rel == pytest.approx(np.linalg.inv(T_world_O) @ T_place, abs=1e-9)
    assert seat_search(p, SimpleNamespace(seat_search=None), 0.005) is p


def test_a_seen_surface_is_swept_down_to_the_support():
    """A point 40 mm over the table gives 5 points 10 mm apart down to the table; one
    under it stays alone."""
    pts = np.array([[0.1, 0.2, 0.04], [0.0, 0.0, -0.01]])
    out = swept_down(pts, 0.0, 0.01)
    above = out[np.isclose(out[:, 0], 0.1)]
    assert sorted(above[:, 2].round(6).tolist()) == [0.0, 0.01, 0.02, 0.03, 0.04]
    assert (above[:, :2] == [0.1, 0.2]).all()
    assert out[~np.isclose(out[:, 0], 0.1)].tolist() == [[0.0, 0.0, -0.01]]


def test_captures_far_from_a_placement_are_left_out_of_the_fine_scene():
    """Two views of a floor 1 m below their cameras: pixels whose point lies more than
    0.2 m from a point on the floor are set to 0, the rest kept as they are."""
    intr = Intrinsics.from_fov(64, 48, 60.0)
    T = np.stack([make_transform(np.diag([1.0, -1.0, -1.0]), (x, 0.0, 1.0))
                  for x in (0.0, 0.3)])
    depth = np.ones((2, 48, 64), np.float32)
    cap = CaptureSet(np.zeros((2, 48, 64, 3), np.uint8), depth, np.zeros((2, 48, 64), np.int32),
                     intr, T, 0.05, 5.0, "tiny")
    out = within(cap, np.array([0.0, 0.0, 0.0]), 0.2)
    for view in range(2):
        points, uv = depth_to_world_points(depth[view], intr, T[view])
        u, v = np.rint(uv).astype(int).T
        near = np.linalg.norm(points, axis=1) <= 0.2
        assert (out.depth[view][v[near], u[near]] == 1.0).all()
        assert (out.depth[view][v[~near], u[~near]] == 0.0).all()
        assert near.any() and (~near).any()
