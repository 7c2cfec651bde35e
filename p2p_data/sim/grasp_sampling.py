"""Antipodal parallel-jaw grasps sampled on a known mesh (ground truth, for the explorer).

A grasp is a gripper pose ``T_world_G`` (:mod:`p2p_data.sim.gripper` frame). Sampling: a surface
point ``p`` (area-weighted) with outward normal ``n``; a ray from ``p`` in a random direction
within the friction cone (half angle ``atan(friction)``) around ``-n`` finds the opposite
surface point ``q``; the pair is kept when ``|q - p|`` is at most ``max_width`` and the
normal at ``q`` lies within the friction cone of ``q - p`` (so tapered sides, e.g. a cone's,
still pair up). The closing axis ``y`` is ``(q - p) / |q - p|``, the TCP the midpoint, and the
approach ``z`` a random direction perpendicular to ``y`` within ``approach_cone_deg`` of
straight down (so the palm stays above the support), the TCP set back from the contacts so
they fall near the fingertips (fingers reaching below the contacts would hit the support).
"""

from __future__ import annotations

import numpy as np
import trimesh

from p2p_data.geometry import make_transform


def _surface_points(mesh: trimesh.Trimesh, rng: np.random.Generator, n: int
                    ) -> tuple[np.ndarray, np.ndarray]:
    areas = mesh.area_faces
    faces = rng.choice(len(areas), size=n, p=areas / areas.sum())
    u, v = rng.uniform(size=(2, n))
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    tri = mesh.triangles[faces]
    points = tri[:, 0] + u[:, None] * (tri[:, 1] - tri[:, 0]) + v[:, None] * (tri[:, 2] - tri[:, 0])
    return points, mesh.face_normals[faces]


def cone_directions(axes: np.ndarray, half_angle: float, rng: np.random.Generator
                     ) -> np.ndarray:
    """(N, 3) unit vectors uniform in the cones of ``half_angle`` (rad) around ``axes``."""
    n = len(axes)
    cos_t = rng.uniform(np.cos(half_angle), 1.0, size=n)
    phi = rng.uniform(-np.pi, np.pi, size=n)
    helper = np.where(np.abs(axes[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    e1 = np.cross(axes, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(axes, e1)
    sin_t = np.sqrt(1 - cos_t ** 2)[:, None]
    return (cos_t[:, None] * axes + sin_t * (np.cos(phi)[:, None] * e1
                                             + np.sin(phi)[:, None] * e2))


def _opposite(mesh: trimesh.Trimesh, points: np.ndarray, directions: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each point, the first hit of the ray along ``directions`` (into the object;
    open3d ray casting): (hit mask, hit points, outward normals there)."""
    import open3d as o3d  # imported here: open3d is slow to import and only needed here

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(np.asarray(mesh.vertices, dtype=np.float32)),
                        o3d.core.Tensor(np.asarray(mesh.faces, dtype=np.uint32)))
    origins = points + 1e-4 * directions
    rays = np.hstack([origins, directions]).astype(np.float32)
    ans = scene.cast_rays(o3d.core.Tensor(rays))
    t = ans["t_hit"].numpy().astype(float)
    hit = np.isfinite(t)
    tri = ans["primitive_ids"].numpy().astype(np.int64)
    q = origins + np.where(hit, t, 0.0)[:, None] * directions
    nq = np.zeros_like(points)
    nq[hit] = mesh.face_normals[tri[hit]]
    return hit, q, nq


def antipodal_grasps(mesh: trimesh.Trimesh, rng: np.random.Generator, n_samples: int = 256,
                     max_width: float = 0.08, friction: float = 0.5,
                     approach_cone_deg: float = 70.0, tip_offset: float = 0.006
                     ) -> list[np.ndarray]:
    """Grasps ``T_world_G`` (4, 4) on ``mesh`` (world frame, m); at most ``n_samples``.

    The TCP sits ``tip_offset`` behind the contacts' midpoint, so the pads touch the object
    ``0.010 - tip_offset`` m from the fingertips and the fingers reach little beyond it.
    """
    mid, y = antipodal_pairs(mesh, rng, n_samples, max_width, friction)
    grasps = []
    down = np.array([0.0, 0.0, -1.0])
    for i in range(len(mid)):
        z = _approach(y[i], down, rng, approach_cone_deg)
        if z is not None:
            grasps.append(make_transform(np.column_stack([np.cross(y[i], z), y[i], z]),
                                         mid[i] - tip_offset * z))
    return grasps


def antipodal_pairs(mesh: trimesh.Trimesh, rng: np.random.Generator, n_samples: int = 256,
                    max_width: float = 0.08, friction: float = 0.5
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The antipodal contact pairs of the module docstring, without an approach: (M, 3)
    midpoints of the two contacts (m, the mesh's frame) and (M, 3) unit closing axes from
    the first contact to the second; M <= ``n_samples``."""
    p, n = _surface_points(mesh, rng, n_samples)
    cone = float(np.arctan(friction))
    hit, q, nq = _opposite(mesh, p, cone_directions(-n, 0.9 * cone, rng))
    axis = q - p
    width = np.linalg.norm(axis, axis=1)
    ok = hit & (width > 1e-4) & (width <= max_width)
    y = np.divide(axis, width[:, None], out=np.zeros_like(axis), where=width[:, None] > 0)
    ok &= np.einsum("ij,ij->i", nq, y) >= np.cos(cone)
    return (p[ok] + q[ok]) / 2, y[ok]


def _approach(y: np.ndarray, down: np.ndarray, rng: np.random.Generator, cone_deg: float
              ) -> np.ndarray | None:
    """A random unit vector perpendicular to ``y`` within ``cone_deg`` of ``down``."""
    e1 = down - np.dot(down, y) * y
    if np.linalg.norm(e1) < 1e-6:
        return None
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(y, e1)
    cos_limit = np.cos(np.radians(cone_deg))
    for _ in range(8):
        phi = rng.uniform(-np.pi, np.pi)
        z = np.cos(phi) * e1 + np.sin(phi) * e2
        if np.dot(z, down) >= cos_limit:
            return z
    return None
