"""Insertion directions and the perspective views along them.

For a target with an opening, insertion directions ``d`` lie in a cone of half angle
``half_angle_deg`` around the opening's inward axis (shelf: +y, into the shelf, kept level or
downward; block insertion: into the fixture's slot). Each direction gets a view camera
(:func:`view_pose`): backed off ``distance`` m from the target centre along ``-d``, looking
along ``d`` with world +Z up (:func:`p2p_models.object.conversion.view_rotation`), so the view's
optical axis is the insertion direction and a pixel ``(u, v)`` with its rendered depth is a
placement position (:func:`p2p_models.object.conversion.place_from_pixel`).

Directions: :func:`insertion_directions` gives ``n`` of them, deterministic by default (a
Fibonacci spiral covering the cone evenly, the axis first) or uniform in the cone from a
Generator.

Hiding the support (:func:`hide_below`): a view may leave out everything below a height,
e.g. the table under a floating fixture, so that a view along the fixture's slot normal
shows the same thing at every tilt of the fixture.

Looking at the content (:func:`content_centre`): instead of a fixed task point, views may
look at the median of the captured points above the support and away from the object to be
placed (block insertion: the fixture). Every view's camera is then ``distance`` m from the
content whatever the direction, so the content appears at one scale in every view (with a
fixed target 0.416 m back, a fixture 0.1-0.2 m off the target along ``d`` sits 0.26-0.53 m
from the camera: a 2x spread of scale that the object kernel cannot match).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from p2p_data.camera import Intrinsics, depth_to_world_points, world_to_pixels
from p2p_data.geometry import make_transform
from p2p_models.object.conversion import view_rotation


def _basis(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(axis, e1)


def insertion_directions(axis: Sequence[float], half_angle_deg: float = 40.0, n: int = 16,
                         rng: np.random.Generator | None = None,
                         max_z: float | None = None) -> np.ndarray:
    """(n, 3) unit directions within ``half_angle_deg`` of ``axis``; with ``max_z``, their
    world z is clipped to at most it (shelf: 0, never upward through the board)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    cos_max = np.cos(np.radians(half_angle_deg))
    if rng is None:
        k = np.arange(n)
        cos_t = 1.0 - (1.0 - cos_max) * k / max(n - 1, 1)
        phi = k * np.pi * (3.0 - np.sqrt(5.0))  # golden angle
    else:
        cos_t = rng.uniform(cos_max, 1.0, n)
        phi = rng.uniform(-np.pi, np.pi, n)
    e1, e2 = _basis(a)
    sin_t = np.sqrt(np.clip(1.0 - cos_t ** 2, 0.0, None))
    d = cos_t[:, None] * a + sin_t[:, None] * (np.cos(phi)[:, None] * e1
                                               + np.sin(phi)[:, None] * e2)
    if max_z is not None:
        d[:, 2] = np.minimum(d[:, 2], max_z)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
    return d


def view_pose(target: Sequence[float], d: Sequence[float], distance: float) -> np.ndarray:
    """``T_world_V`` (4, 4): ``distance`` m back from ``target`` along ``-d``, looking
    along ``d``, world +Z up."""
    d = np.asarray(d, dtype=float) / np.linalg.norm(d)
    return make_transform(view_rotation(d), np.asarray(target, dtype=float) - distance * d)


def ring_directions(d: Sequence[float], angle_deg: float, n: int,
                    max_z: float | None = None) -> np.ndarray:
    """(m, 3) unit directions ``angle_deg`` from ``d``, ``n`` evenly about it; with
    ``max_z``, those whose world z exceeds it are left out (m <= n)."""
    a = np.asarray(d, dtype=float)
    a = a / np.linalg.norm(a)
    e1, e2 = _basis(a)
    t, phi = np.radians(angle_deg), np.arange(n) * 2 * np.pi / n
    out = np.cos(t) * a + np.sin(t) * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
    return out if max_z is None else out[out[:, 2] <= max_z + 1e-12]


def hide_below(depth: np.ndarray, intr: Intrinsics, T_world_V: np.ndarray,
               z_min: float) -> np.ndarray:
    """``depth`` (H, W) (m) with every pixel whose scene point lies below world height
    ``z_min`` (m) set to 0 (nothing seen); the view's pose ``T_world_V`` and intrinsics
    place the points."""
    h, w = depth.shape
    v, u = np.mgrid[0:h, 0:w]
    rays_z = (T_world_V[2, 0] * (u - intr.cx) / intr.fx + T_world_V[2, 1] * (v - intr.cy)
              / intr.fy + T_world_V[2, 2])
    z = T_world_V[2, 3] + depth * rays_z
    return np.where((depth > 0) & (z < z_min), 0.0, depth).astype(depth.dtype)


def composite_points(depth: np.ndarray, intr: Intrinsics, T_world_V: np.ndarray,
                     points: np.ndarray) -> np.ndarray:
    """``depth`` (H, W) (m, 0 = nothing) of the view at ``T_world_V`` with solid ``points``
    (N, 3) (m, world; e.g. an object's inside voxel centres) in front of what it saw: each
    point, projected, takes the nearer of its depth and the scene's at the 2 x 2 pixels
    around it (so points spaced about a pixel apart leave no gaps)."""
    uv, z = world_to_pixels(np.asarray(points, float), intr, T_world_V)
    front = z > 0
    corner, z = np.floor(uv[front]).astype(int), z[front]
    h, w = depth.shape
    near = np.full((h, w), np.inf)
    for du in (0, 1):
        for dv in (0, 1):
            u, v = corner[:, 0] + du, corner[:, 1] + dv
            ok = (u >= 0) & (u < w) & (v >= 0) & (v < h)
            np.minimum.at(near, (v[ok], u[ok]), z[ok])
    take = np.isfinite(near) & ((depth <= 0) | (near < depth))
    return np.where(take, near, depth).astype(depth.dtype)


def content_centre(depths: np.ndarray, intr: Intrinsics, T_world_cams: np.ndarray,
                   z_min: float, away_from: np.ndarray, margin: float = 0.02,
                   stride: int = 4) -> np.ndarray | None:
    """(3,) the per-axis median (m, world) of the points that the captures ``depths``
    (N, H, W) (m, 0 = nothing; poses ``T_world_cams`` (N, 4, 4)) see above world height
    ``z_min`` and more than ``margin`` m outside the axis-aligned box of ``away_from``
    (M, 3) (the object's own points); every ``stride``-th pixel in each image axis. None
    when no point is left."""
    lo, hi = away_from.min(axis=0) - margin, away_from.max(axis=0) + margin
    kept = []
    for depth, T in zip(depths, T_world_cams, strict=True):
        sub = np.zeros_like(depth)
        sub[::stride, ::stride] = depth[::stride, ::stride]
        pts, _ = depth_to_world_points(sub, intr, T)
        near_object = np.all((pts >= lo) & (pts <= hi), axis=1)
        kept.append(pts[(pts[:, 2] > z_min) & ~near_object])
    pts = np.concatenate(kept)
    return np.median(pts, axis=0) if len(pts) else None
