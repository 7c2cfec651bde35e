"""Antipodal grasps for the parallel-jaw gripper, sampled on a reconstructed shell.

Input: a :class:`p2p_models.object.shell.Shell` (the object seen from one camera) and the height of
the support it stands on. Output: up to K diverse grasps ``T_world_G`` (gripper frame of
:mod:`p2p_data.sim.gripper`), best first, with their scores.

1. **Points and normals**: the shell's entry, exit and border-wall points (world frame);
   normals by open3d (20 neighbours), turned outward: a normal whose tip (3 mm out) falls
   inside the shell is flipped.
2. **Contact pairs**: a random contact ``p1`` (any shell point) with outward normal
   ``n1``; along each of ``axes`` closing directions in the friction cone of ``-n1``
   (``-n1`` itself, its horizontal part where that lies in the cone, then random ones
   within it, as Dex-Net's antipodal sampler draws them) the nearest point ``p2`` within
   3 mm of that line, 5 mm to ``MAX_OPENING - 2 * min_clearance`` away, whose normal faces
   along the line. Along ``-n1`` alone an upright cone has no pair above its base: its
   sides' inward normals point down into it, and only a level line meets the opposite side
   within the cone. The pair is antipodal when both normals lie within
   ``cone_scale * atan(friction)`` of the closing axis ``y = (p2 - p1) / |p2 - p1|``.
3. **Poses**: ``rotations`` approach directions ``z`` about ``y`` (evenly spaced), then, for
   each of ``approach_elevations_deg``, the two about ``y`` that point that far below the
   horizontal (where one does: a grasp keeps the object's rest when it is placed along an
   insertion direction of the same tilt, so a task whose placements must stand asks for its
   directions' tilts); ``x = y x z``, the TCP at the contacts' midpoint (pads centred 10 mm
   behind the fingertips), or 6 mm further out along ``-z`` when that is what clears the
   support.
4. **Collision checks** of the motion the simulator makes (:mod:`p2p_data.sim.attempt`):
   the palm and the fingers with the jaws fully open (``MAX_OPENING``) over the last
   ``approach`` m of the approach, then each finger's travel at the grasp as the jaws close
   to the width plus ``2 * clearance`` (before 2026-12-23 all was checked with the jaws
   open to that width only: a tilted closing axis then put the lower finger of the fully
   open jaws into the table as the simulator approached). None of these boxes meets the
   convex hull of the shell points grown by ``hull_margin`` (the tasks simulate objects by
   their convex hulls, so a finger reaching into a concavity, a mug's handle, would hit
   there), except that with ``closing_check="surface"`` the closing fingers' travel is
   tested against the shell's points (one per 4 mm cube, grown by ``hull_margin``)
   instead: the simulator's fingers each stop where they first touch the object's hull
   and hold it there by a friction-limited constraint, without moving it
   (:meth:`p2p_data.sim.gripper.Gripper.close_on`), so a pad that meets a hull
   face spanning a gap (a clamp's jaws) or a taper (a bottle's shoulder) before the
   contacts still holds the object where the grasp put it. Nor the support: where the
   task knows the support's solid (``support``, the shelf's side table) they stay out
   of it grown by ``table_clearance``, so a finger may
   reach under the rim of an object that overhangs the support's edge (a wide plate or
   bowl offers no other pair within the jaws' opening); else the support is a plane
   without end at ``support_z``, and every corner of them stays ``table_clearance`` above
   it.
5. **Score** in [0, 1]: ``0.5 * antipodality`` (mean cosine of the normals to the closing
   axis) ``+ 0.3 * centring`` (1 at the shell's centroid, 0 at 5 cm off it, so gravity
   twists the grasp little) ``+ 0.2 * downness`` (how far ``z`` points down; top grasps
   keep the palm off the support).
6. **Diversity**: greedily, best first, a grasp is kept when it differs from every kept one
   by at least ``min_distance`` m or ``min_angle_deg`` in orientation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from p2p_data.config import require
from p2p_data.geometry import (
    OrientedBox,
    invert_transform,
    make_transform,
    rotation_angle_deg,
    transform_points,
)
from p2p_data.sim.gripper import FINGER_HALF, FINGER_Z, MAX_OPENING, PALM_HALF, PALM_Z
from p2p_models.object.shell import Shell, border_points


@dataclass(frozen=True)
class GraspConfig:
    """Sampling, checking and selection settings (m, degrees)."""

    samples: int = 400
    axes: int = 4
    """Closing directions tried per sampled contact (module docstring, step 2)."""
    rotations: int = 12
    approach_elevations_deg: tuple[float, ...] = ()
    """Further approach directions about each closing axis, this many degrees below the
    horizontal (module docstring, step 3)."""
    friction: float = 0.6
    cone_scale: float = 0.8
    clearance: float = 0.008
    """Jaw opening beyond the contacts' width, per side, down to which the closing fingers'
    travel is checked (module docstring, step 4)."""
    min_clearance: float = 0.002
    """The least opening beyond the width, per side: wider contacts are not grasped."""
    approach: float = 0.10
    hull_margin: float = 0.002
    """Growth (m) of the shell's convex hull that fingers and palm must stay out of."""
    table_clearance: float = 0.003
    closing_check: str = "hull"
    """What the closing fingers' travel must stay out of (module docstring, step 4):
    ``hull``, the shell's convex hull; ``surface``, the shell's points (a concavity's rim or
    a neighbouring part may then lie between the pads and the contacts' hull faces)."""
    k: int = 32
    min_distance: float = 0.01
    min_angle_deg: float = 20.0

    def __post_init__(self) -> None:
        require(self.samples >= 1 and self.axes >= 1 and self.rotations >= 1 and self.k >= 1,
                "samples, axes, rotations and k must be >= 1")
        require(0 < self.friction <= 2 and 0 < self.cone_scale <= 1,
                "friction must be in (0, 2] and cone_scale in (0, 1]")
        require(self.closing_check in ("hull", "surface"),
                f"closing_check must be hull or surface, got {self.closing_check!r}")
        require(all(0.0 <= e < 90.0 for e in self.approach_elevations_deg),
                f"approach_elevations_deg must lie in [0, 90), got {self.approach_elevations_deg}")


@dataclass(frozen=True, eq=False)
class Grasp:
    """``T_world_G`` (4, 4), the two ``contacts`` (2, 3) (world, m; first on the -y finger's
    side), their ``width`` (m), and the ``score``."""

    T_world_G: np.ndarray
    contacts: np.ndarray
    width: float
    score: float


def _normals(points: np.ndarray, shell: Shell) -> np.ndarray:
    import open3d as o3d  # slow to import

    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(20))
    n = np.asarray(pcd.normals)
    cam = transform_points(invert_transform(shell.T_world_cam), points + 0.003 * n)
    return np.where(shell.contains(cam)[:, None], -n, n)


def shell_cloud(shell: Shell, step: float = 0.004) -> tuple[np.ndarray, np.ndarray]:
    """World points (N, 3) of the shell (entry, exit, border walls every ``step`` m) and
    their outward normals (N, 3)."""
    front, back = shell.points("world")
    walls = transform_points(shell.T_world_cam, border_points(shell, step))
    points = np.concatenate([front, back, walls])
    return points, _normals(points, shell)


def _axes(n1: np.ndarray, cos_cone: float, count: int, rng: np.random.Generator
          ) -> list[np.ndarray]:
    """``count`` unit closing directions within the cone of half-angle ``acos(cos_cone)``
    about ``-n1``: ``-n1``, its horizontal part where that lies in the cone, then random
    ones (uniform in solid angle)."""
    a = -n1 / np.linalg.norm(n1)
    out = [a]
    level = np.array([a[0], a[1], 0.0])
    if np.linalg.norm(level) > 1e-9 and level @ a / np.linalg.norm(level) >= cos_cone:
        out.append(level / np.linalg.norm(level))
    helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(a, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    while len(out) < count:
        c = rng.uniform(cos_cone, 1.0)
        phi = rng.uniform(0.0, 2 * np.pi)
        sin = np.sqrt(1.0 - c * c)
        out.append(c * a + sin * (np.cos(phi) * e1 + np.sin(phi) * e2))
    return out[:count]


def _partner(i: int, axis: np.ndarray, points: np.ndarray, normals: np.ndarray,
             cfg: GraspConfig, cos_cone: float) -> int | None:
    """The index of the nearest point along ``axis`` from ``points[i]`` that can close a
    pair with it (module docstring, step 2), or None."""
    p1 = points[i]
    rel = points - p1
    t = rel @ axis
    radial = np.linalg.norm(rel - t[:, None] * axis, axis=1)
    ok = ((radial < 0.003) & (t > 0.005) & (t < MAX_OPENING - 2 * cfg.min_clearance)
          & (normals @ axis > cos_cone))
    return int(np.flatnonzero(ok)[np.argmin(t[ok])]) if ok.any() else None


def _boxes(width_open: float, approach: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """(lo, hi) corners of the boxes in G the gripper sweeps to grasp (module docstring,
    step 4): the palm and both fingers, the jaws fully open (``MAX_OPENING``: the simulator
    approaches so, :mod:`p2p_data.sim.attempt`), over the last ``approach`` m; then, at the
    grasp, each finger's travel as the jaws close from fully open to ``width_open``."""
    back = np.array([0.0, 0.0, approach])
    fh, palm = np.array(FINGER_HALF), np.array([0.0, 0.0, PALM_Z])
    out = [(palm - PALM_HALF - back, palm + PALM_HALF)]
    for sign in (1.0, -1.0):
        c = np.array([0.0, sign * (MAX_OPENING / 2 + fh[1]), FINGER_Z])
        out.append((c - fh - back, c + fh))
        inner, outer = sign * width_open / 2, sign * (MAX_OPENING / 2 + 2 * fh[1])
        out.append((np.array([-fh[0], min(inner, outer), FINGER_Z - fh[2]]),
                    np.array([fh[0], max(inner, outer), FINGER_Z + fh[2]])))
    return out


_UNIT_CORNERS = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
"""The 8 corners of the cube [-1, 1]^3."""


@dataclass(frozen=True, eq=False)
class _Hull:
    """A convex hull: its vertices (V, 3) and outward face planes (F, 4), n . x + d <= 0."""

    vertices: np.ndarray
    planes: np.ndarray

    @classmethod
    def of(cls, points: np.ndarray, margin: float) -> _Hull:
        hull = ConvexHull(points)
        planes = hull.equations.copy()
        planes[:, 3] -= margin  # grown by ``margin`` m
        return cls(points[hull.vertices], planes)


def _collides(T: np.ndarray, width_open: float, hull: _Hull, support_z: float,
              cfg: GraspConfig, support: OrientedBox | None = None,
              surface: np.ndarray | None = None) -> np.ndarray:
    """(P,) bool, for each of the grasp poses ``T`` (P, 4, 4): whether fingers or palm, at the
    grasp or over the approach, meet the object's hull or come within ``table_clearance``
    of the support (the solid ``support`` where known, else the plane at ``support_z``).
    The hull test is by separating axes: the box's three axes and the hull's face normals
    (edge-edge axes are left out, so a miss can be reported as a hit, never the other way
    round). With ``surface`` (S, 3) points, the closing fingers' travel is tested against
    those (grown by ``hull_margin``) instead of the hull."""
    boxes = _boxes(width_open, cfg.approach)
    hit = _support_hits(T, boxes, support_z, cfg, support)
    todo = np.flatnonzero(~hit)  # the hull tests only where they can change the answer
    R, t = T[todo, :3, :3], T[todo, :3, 3]
    local = (hull.vertices[None] - t[:, None]) @ R  # (P', V, 3): in each pose's frame
    l_min, l_max = local.min(axis=1), local.max(axis=1)
    met = np.zeros(len(todo), bool)
    for n, (lo, hi) in enumerate(boxes):
        if surface is not None and n in _CLOSING:
            k = np.flatnonzero(~met)  # only where it can change the answer
            met[k] = _points_in_box(R[k], t[k], lo - cfg.hull_margin, hi + cfg.hull_margin,
                                    surface)
            continue
        near = ~(np.any(l_max < lo, axis=1) | np.any(l_min > hi, axis=1))
        k = np.flatnonzero(near & ~met)
        met[k] = ~_face_separates(R[k], t[k], lo, hi, hull)
    hit[todo] = met
    return hit


_CLOSING = (2, 4)
"""The indices in :func:`_boxes` of the closing fingers' travel."""


def _points_in_box(R: np.ndarray, t: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                   points: np.ndarray) -> np.ndarray:
    """(P,) bool: whether any of ``points`` (S, 3, world) lies in the box [lo, hi] of each
    frame (``R`` (P, 3, 3), ``t`` (P, 3))."""
    if len(R) == 0:
        return np.zeros(0, bool)
    centre = t.mean(axis=0)  # only the points within the boxes' reach of the frames
    reach = (np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi)))
             + np.linalg.norm(t - centre, axis=1).max())
    near = points[np.linalg.norm(points - centre, axis=1) <= reach]
    local = (near[None] - t[:, None]) @ R  # (P, S', 3): in each frame
    return np.any(np.all((local >= lo) & (local <= hi), axis=2), axis=1)


def _support_hits(T: np.ndarray, boxes: list[tuple[np.ndarray, np.ndarray]],
                  support_z: float, cfg: GraspConfig, support: OrientedBox | None
                  ) -> np.ndarray:
    """(P,) bool: whether a swept box ``(lo, hi)`` (the gripper's frame) meets the solid
    ``support``, or, without one, whether a corner of it comes within ``table_clearance``
    of the plane at ``support_z``."""
    hit = np.zeros(len(T), bool)
    for lo, hi in boxes:
        if support is not None:
            hit |= _boxes_overlap(T, lo, hi, support)
            continue
        corners = (lo + hi) / 2 + _UNIT_CORNERS * (hi - lo) / 2
        z = T[:, 2, :3] @ corners.T + T[:, 2:3, 3]  # (P, 8): the corners' world heights
        hit |= z.min(axis=1) < support_z + cfg.table_clearance
    return hit


def _face_separates(R: np.ndarray, t: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                    hull: _Hull) -> np.ndarray:
    """(P,) bool: whether the box [lo, hi] in each frame (``R`` (P, 3, 3), ``t`` (P, 3)) lies
    wholly outside one of the hull's face planes: its nearest corner to the plane,
    ``n . c - sum_k |n . R_k| h_k + d`` for centre ``c`` and half extents ``h``, is outside."""
    n, d = hull.planes[:, :3], hull.planes[:, 3]
    centre = R @ ((lo + hi) / 2) + t  # (P, 3), world
    reach = np.abs(n @ R) @ ((hi - lo) / 2)  # (P, F): the box's extent along each normal
    return np.any(centre @ n.T + d - reach > 0, axis=1)


def _boxes_overlap(T: np.ndarray, lo: np.ndarray, hi: np.ndarray, box: OrientedBox
                   ) -> np.ndarray:
    """(P,) bool: whether the box [lo, hi] in each frame ``T`` (P, 4, 4) meets ``box``:
    separating axes, all 15 (each box's three and their nine cross products), so exact for
    two boxes."""
    Ra, Rb = T[:, :3, :3], box.T_world_box[:3, :3]
    ha, hb = (hi - lo) / 2, box.half_extents
    gap = box.T_world_box[:3, 3] - (Ra @ ((lo + hi) / 2) + T[:, :3, 3])  # (P, 3)
    a_axes = np.swapaxes(Ra, 1, 2)  # (P, 3, 3): row k is Ra's column k
    crosses = np.cross(a_axes[:, :, None, :], Rb.T[None, None, :, :]).reshape(len(T), 9, 3)
    axes = np.concatenate([a_axes, np.broadcast_to(Rb.T, (len(T), 3, 3)), crosses], axis=1)
    proj_a = np.abs(axes @ Ra) @ ha  # (P, 15)
    proj_b = np.abs(axes @ Rb) @ hb
    apart = np.abs((axes @ gap[:, :, None])[..., 0]) > proj_a + proj_b
    apart &= (axes * axes).sum(axis=2) >= 1e-12  # parallel edges: not an axis
    return ~apart.any(axis=1)


def _frames(y: np.ndarray, n: int, elevations_deg: tuple[float, ...] = ()
            ) -> list[np.ndarray]:
    """Rotations with closing axis ``y``: ``n`` approach directions about it, evenly spaced
    from the one pointing furthest down, then the two pointing each of ``elevations_deg``
    below the horizontal, where ``y`` leaves one (module docstring, step 3)."""
    helper = np.array([0.0, 0.0, -1.0]) if abs(y[2]) < 0.95 else np.array([1.0, 0.0, 0.0])
    e1 = helper - (helper @ y) * y
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(y, e1)
    phi = np.arange(n) * 2 * np.pi / n
    z = np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2  # (n, 3)
    x = np.cos(phi)[:, None] * e2 - np.sin(phi)[:, None] * e1  # y x z, as y x e1 = e2
    out = list(np.stack([x, np.broadcast_to(y, z.shape), z], axis=2))
    if abs(y[2]) >= 0.95:  # a near-vertical axis leaves no horizontal to tilt below
        return out
    for e in elevations_deg:
        a = np.sin(np.radians(e)) / max(-e1[2], 1e-9)  # z . (0, 0, -1) = a * (-e1_z)
        if a > 1.0:
            continue
        for b in (np.sqrt(1.0 - a * a), -np.sqrt(1.0 - a * a)):
            z_e = a * e1 + b * e2
            out.append(np.stack([np.cross(y, z_e), y, z_e], axis=1))
    return out


def _score(R: np.ndarray, n1: np.ndarray, n2: np.ndarray, centre: np.ndarray,
           centroid: np.ndarray) -> float:
    y = R[:, 1]
    antipodal = 0.5 * (float(-n1 @ y) + float(n2 @ y))
    centring = max(0.0, 1.0 - float(np.linalg.norm(centre - centroid)) / 0.05)
    downness = max(0.0, float(-R[2, 2]))
    return 0.5 * antipodal + 0.3 * centring + 0.2 * downness


def _diverse(grasps: list[Grasp], cfg: GraspConfig,
             keep: Callable[[Grasp], bool] | None = None) -> list[Grasp]:
    kept: list[Grasp] = []
    for g in sorted(grasps, key=lambda g: -g.score):
        if keep is not None and not keep(g):
            continue
        if all(np.linalg.norm(g.T_world_G[:3, 3] - k.T_world_G[:3, 3]) >= cfg.min_distance
               or rotation_angle_deg(g.T_world_G[:3, :3], k.T_world_G[:3, :3])
               >= cfg.min_angle_deg for k in kept):
            kept.append(g)
        if len(kept) == cfg.k:
            break
    return kept


SURFACE_STEP = 0.004
"""Spacing (m) of the shell points the closing fingers are tested against, with
``closing_check="surface"``: one per cube of this edge."""


def thinned(points: np.ndarray, step: float) -> np.ndarray:
    """One of ``points`` (N, 3) per occupied cube of edge ``step`` (m), in input order."""
    _, first = np.unique(np.floor(points / step).astype(np.int64), axis=0, return_index=True)
    return points[np.sort(first)]


def sample_grasps(shell: Shell, support_z: float, rng: np.random.Generator,
                  cfg: GraspConfig | None = None, support: OrientedBox | None = None,
                  keep: Callable[[Grasp], bool] | None = None) -> list[Grasp]:
    """Up to ``cfg.k`` diverse, collision-checked antipodal grasps on ``shell``, best first
    (module docstring); ``support_z`` the support's height (m, world), ``support`` its solid
    where known (world; its top at ``support_z``); ``keep``: only grasps it admits are
    chosen (before the diversity step, so up to ``cfg.k`` of those)."""
    cfg = cfg or GraspConfig()
    cloud, normals = shell_cloud(shell)
    hull = _Hull.of(cloud, cfg.hull_margin)
    solid = None if support is None else OrientedBox(
        support.T_world_box, support.half_extents + cfg.table_clearance)
    surface = thinned(cloud, SURFACE_STEP) if cfg.closing_check == "surface" else None
    centroid = cloud.mean(axis=0)
    cos_cone = np.cos(cfg.cone_scale * np.arctan(cfg.friction))
    grasps = []
    for i in rng.choice(len(cloud), size=min(cfg.samples, len(cloud)), replace=False):
        for axis in _axes(normals[i], cos_cone, cfg.axes, rng):
            j = _partner(int(i), axis, cloud, normals, cfg, cos_cone)
            if j is not None:
                grasps += _pair_grasps(cloud[[i, j]], normals[[i, j]], hull, support_z,
                                       cfg, solid, centroid, cos_cone, surface)
    return _diverse(grasps, cfg, keep)


def _pair_grasps(contacts: np.ndarray, normals: np.ndarray, hull: _Hull, support_z: float,
                 cfg: GraspConfig, solid: OrientedBox | None, centroid: np.ndarray,
                 cos_cone: float, surface: np.ndarray | None = None) -> list[Grasp]:
    """The collision-free grasps (module docstring, steps 3-5) of one contact pair
    ``contacts`` (2, 3) with outward ``normals`` (2, 3): none unless it is antipodal."""
    axis = contacts[1] - contacts[0]
    width = float(np.linalg.norm(axis))
    y = axis / width
    if -normals[0] @ y < cos_cone or normals[1] @ y < cos_cone:
        return []
    mid, w_open = contacts.mean(axis=0), min(MAX_OPENING, width + 2 * cfg.clearance)
    poses = np.stack([make_transform(R, mid - depth * R[:, 2])
                      for R in _frames(y, cfg.rotations, cfg.approach_elevations_deg)
                      for depth in (0.0, 0.006)])
    free = ~_collides(poses, w_open, hull, support_z, cfg, solid, surface).reshape(-1, 2)
    out = []
    for k, row in enumerate(free):  # per rotation, the first depth that clears
        if row.any():
            T = poses[2 * k + int(np.argmax(row))]
            out.append(Grasp(T, contacts.copy(), width,
                             _score(T[:3, :3], normals[0], normals[1], mid, centroid)))
    return out
