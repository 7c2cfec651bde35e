"""Suction picks on a reconstructed shell: a surface point, its normal, and rolls about it.

Input: a :class:`p2p_models.object.shell.Shell` (the object seen from one camera). Output:
``points x rolls`` picks ``T_world_G`` (tool frame of :mod:`p2p_data.sim.end_effector`; the
cup of :mod:`p2p_data.sim.suction`), best point first, as :class:`p2p_models.object.grasps.Grasp`
(one contact, width 0).

1. **Points and normals**: the shell's entry points (the surface the camera sees, where a
   cup can go), normals by open3d (20 neighbours) turned towards the camera.
2. **Facing up**: points whose normal is within ``max_tilt_deg`` of world ``+Z`` (the cup
   comes from above, clear of the support).
3. **Seal**, as the simulated cup's (:meth:`p2p_data.sim.suction.Suction.grip`): the entry
   points under the lip (grown by ``margin``) lie within ``seal_tol`` of the point's tangent
   plane, and each probe point (the centre, and ``sectors`` points on rings at half the
   lip's radius and at the lip plus ``margin``) has such a point within ``coverage`` m (an
   edge or a hole leaves probes uncovered).
4. **Score**: how near the point lies to the line through the shell's centroid along its
   normal (1 on it, 0 at ``centre_scale`` m off): a cup near the centre of mass lifts with
   little torque.
5. **Picks**: the best ``points`` points at least ``min_distance`` m apart, each with ``z =
   -normal`` and ``rolls`` rolls about it, evenly spaced (72: every 5 degrees, the paper's
   "72 object orientations"; the roll is what turns the object about ``a_insert``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from p2p_data.config import require
from p2p_data.geometry import make_transform
from p2p_data.sim.suction import CUP_RADIUS
from p2p_models.object.grasps import Grasp, shell_cloud
from p2p_models.object.shell import Shell


@dataclass(frozen=True)
class SuctionGraspConfig:
    """Point selection and rolls (m, degrees)."""

    rolls: int = 72
    points: int = 1
    samples: int = 600
    """Entry points tried (a random subset when the shell has more)."""
    max_tilt_deg: float = 30.0
    seal_tol: float = 0.0015
    sectors: int = 12
    margin: float = 0.004
    """How far (m) beyond the lip the surface must reach, for the shell's error."""
    coverage: float = 0.0025
    """How near (m) some surface point must lie to every probe point under the lip (the
    object view's pixels are about 3 mm apart on the block: a probe is at most 2.1 mm from
    one; ``margin - coverage`` is what the lip is kept from an edge)."""
    centre_scale: float = 0.05
    min_distance: float = 0.01

    def __post_init__(self) -> None:
        require(self.rolls >= 1 and self.points >= 1 and self.samples >= 1,
                "rolls, points and samples must be >= 1")
        require(0 < self.max_tilt_deg < 90, "max_tilt_deg must be in (0, 90)")
        require(self.seal_tol > 0 and self.sectors >= 3, "seal_tol > 0 and sectors >= 3")


def _front_normals(shell: Shell) -> tuple[np.ndarray, np.ndarray]:
    import open3d as o3d  # slow to import

    front, _ = shell.points("world")
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(front))
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(20))
    n = np.asarray(pcd.normals)
    to_cam = shell.T_world_cam[:3, 3] - front
    n = np.where(((n * to_cam).sum(axis=1) < 0)[:, None], -n, n)
    return front, n


def seals(points: np.ndarray, p: np.ndarray, n: np.ndarray, cfg: SuctionGraspConfig
          ) -> bool:
    """Whether a cup at ``p`` (3,) with surface normal ``n`` (3,) seals on the surface
    ``points`` (N, 3) (module docstring, step 3)."""
    rel = points - p
    height = rel @ n
    flat = rel - height[:, None] * n
    r = np.linalg.norm(flat, axis=1)
    near = r <= CUP_RADIUS + cfg.margin + cfg.coverage
    under = r <= CUP_RADIUS + cfg.margin
    if not under.any() or np.abs(height[under]).max() > cfg.seal_tol:
        return False
    e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    phi = np.arange(cfg.sectors) * 2 * np.pi / cfg.sectors
    ring = np.column_stack([np.cos(phi), np.sin(phi)])
    probes = np.concatenate([np.zeros((1, 2)), 0.5 * CUP_RADIUS * ring,
                             (CUP_RADIUS + cfg.margin) * ring]) @ np.stack([e1, e2])
    local = flat[near & (np.abs(height) <= cfg.seal_tol)]
    if len(local) == 0:
        return False
    gaps = np.linalg.norm(probes[:, None, :] - local[None], axis=2).min(axis=1)
    return bool(gaps.max() <= cfg.coverage)


def roll_frames(n: np.ndarray, rolls: int) -> list[np.ndarray]:
    """``rolls`` rotations with ``z = -n`` (n the surface normal), evenly rolled about it."""
    z = -np.asarray(n, float) / np.linalg.norm(n)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x0 = helper - (helper @ z) * z
    x0 /= np.linalg.norm(x0)
    y0 = np.cross(z, x0)
    out = []
    for phi in np.arange(rolls) * 2 * np.pi / rolls:
        x = np.cos(phi) * x0 + np.sin(phi) * y0
        out.append(np.column_stack([x, np.cross(z, x), z]))
    return out


def sample_suction_grasps(shell: Shell, support_z: float, rng: np.random.Generator,
                          cfg: SuctionGraspConfig | None = None) -> list[Grasp]:
    """Up to ``points x rolls`` suction picks on ``shell``, best point first (module
    docstring); ``support_z`` (m) is unused (the cup comes from above)."""
    cfg = cfg or SuctionGraspConfig()
    front, normals = _front_normals(shell)
    if len(front) == 0:
        return []
    cloud, _ = shell_cloud(shell)
    centroid = cloud.mean(axis=0)
    up = normals[:, 2] >= np.cos(np.radians(cfg.max_tilt_deg))
    tried = np.flatnonzero(up)
    if len(tried) > cfg.samples:
        tried = rng.choice(tried, size=cfg.samples, replace=False)
    scored = []
    for i in tried:
        p, n = front[i], normals[i]
        if seals(front, p, n, cfg):
            off = (centroid - p) - ((centroid - p) @ n) * n
            scored.append((max(0.0, 1.0 - float(np.linalg.norm(off)) / cfg.centre_scale), i))
    kept: list[tuple[float, int]] = []
    for score, i in sorted(scored, key=lambda t: -t[0]):
        if all(np.linalg.norm(front[i] - front[j]) >= cfg.min_distance for _, j in kept):
            kept.append((score, i))
        if len(kept) == cfg.points:
            break
    return [Grasp(make_transform(R, front[i]), front[i][None], 0.0, score)
            for score, i in kept for R in roll_frames(normals[i], cfg.rolls)]
