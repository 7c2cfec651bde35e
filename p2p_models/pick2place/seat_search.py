"""Seating a chosen placement where the slot is: turns of the direction and object, rolls
about ``a_insert`` and offsets across it, searched for the deepest slide on a finer
reconstruction of the scene.

Why: the model's views come from a TSDF of 4 mm voxels fused from 160 x 120 captures (7.7 mm
pixels at 0.8 m), which does not resolve block insertion's slot (3 mm clearance a side): at
the demonstration's own goal pose the block stops 13-21 mm short of its seat on that scene
(``scripts/slide_depth.py``), so no search on it finds the slot, and the model's choices
are 1-7 mm and 3-8 degrees off it. The same 24 capture poses at 4 times the resolution
(:attr:`p2p_data.tasks.base.Task.seat_capture_scale`: 640 x 480, 1.9 mm pixels) fused at
1.5 mm voxels resolve it: the true block slides to within 1-2 mm of its seat at an offset
1-2 mm from its goal, and stops 15-20 mm short 4 mm away (``scripts/fine_slide.py``).

How (:func:`seat_search`): the finer captures within ``crop`` m of the placement fused
(:meth:`p2p_models.pick2place.candidates.Candidates.seat_scene`); the modelled object is
what the object view saw, swept down to the support it lay on
(:attr:`~p2p_models.pick2place.candidates.Candidates.seat_points`: a learned shell's
guessed back side, millimetres off along the view's oblique rays, seated the block beside
its slot); for each turn of direction and object together about the two axes across the
direction (``-tilt_deg..tilt_deg``), an orthographic depth patch (parallel rays along the
turned direction, ``pixel`` m apart) through the placement's volume centre; for each roll
of the object about the direction (``-roll_deg..roll_deg``) and offset across it (a square
grid, ``-offset..offset``), how far along the direction the centre goes before a point
meets the scene (each point bounds it by the scene's depth at its own pixel, less its own
depth; only the leading point of each 1 mm column counts). Where the deepest goes
``min_gain`` m or more past the placement's own (and at most ``max_gain``: further is
sliding past the fixture, not into it), the placement moves to the turn, roll and offset
nearest the mean of those within ``tol`` of the deepest (the middle of the free region, not
its edge), seated there as :func:`p2p_models.pick2place.seating.seat` seats (its inside
voxels' contact, less ``clearance`` and the task's seat gap, then ``press`` further: the
insertion is a guarded move); otherwise it is kept as it is. The gripper moves with the
object (its pick is unchanged) and ``a_insert`` turns with it, so the palm normal stays
along ``a_insert`` and the camera side is up to within ``roll_deg``.

Cost on block insertion: 25 patches of 640 x 640 rays, 9 rolls and 169 offsets each; about
2 s, and 1 s for the fusion.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Protocol

import numpy as np

from p2p_data.config import require
from p2p_data.geometry import euler_to_matrix, invert_transform, make_transform
from p2p_models.scene.views import view_rotation

if TYPE_CHECKING:
    from p2p_models.object.tsdf import ObjectTSDF
    from p2p_models.pick2place.policy import Placement
    from p2p_models.scene.representation import TSDFScene


class SeatCandidates(Protocol):
    """What the search asks of an episode's candidates
    (:class:`p2p_models.pick2place.candidates.Candidates`, which imports this module)."""

    seat_search: SeatSearchConfig | None
    seat_points: np.ndarray
    seat_gap: float
    tsdf: ObjectTSDF

    def seat_scene(self, centre: np.ndarray) -> TSDFScene | None: ...


@dataclass(frozen=True)
class SeatSearchConfig:
    """The fine scene and the search grid (module docstring; metres and degrees). The
    defaults cover the choices' errors on block insertion's OOD test scenes (a few mm
    across, 4-7 degrees), a grid step within its 3 mm clearance."""

    voxel_size: float = 0.0015
    offset: float = 0.006
    offset_step: float = 0.001
    roll_deg: float = 4.0
    roll_step_deg: float = 1.0
    tilt_deg: float = 4.0
    tilt_step_deg: float = 2.0
    pixel: float = 0.00025
    patch: float = 0.16
    point_grid: float = 0.001
    crop: float = 0.15
    tol: float = 0.0005
    min_gain: float = 0.002
    max_gain: float = 0.05

    def __post_init__(self) -> None:
        require(0.0005 <= self.voxel_size <= 0.004, "seat voxel_size must be in [0.5, 4] mm")
        require(0 < self.offset_step <= self.offset <= 0.02,
                "seat offsets: 0 < offset_step <= offset <= 20 mm")
        require(0 <= self.roll_deg <= 15 and self.roll_step_deg > 0,
                "seat rolls: roll_deg in [0, 15], roll_step_deg > 0")
        require(0 <= self.tilt_deg <= 15 and self.tilt_step_deg > 0,
                "seat tilts: tilt_deg in [0, 15], tilt_step_deg > 0")
        require(0 < self.pixel <= 0.002 and self.patch > 2 * self.offset,
                "seat patch: pixel in (0, 2] mm, patch wider than the offsets")
        require(0 <= self.min_gain < self.max_gain, "seat gains: 0 <= min_gain < max_gain")
        require(self.crop > self.patch / 2, "seat crop must reach past the patch's half width")

    def offsets(self) -> np.ndarray:
        """(M, 2) offsets (m) across the direction, the patch's x and y; the middle one 0."""
        ax = _steps(self.offset, self.offset_step)
        x, y = np.meshgrid(ax, ax, indexing="xy")
        return np.stack([x.ravel(), y.ravel()], -1)

    def rolls(self) -> np.ndarray:
        """(R,) rolls (radians) about the direction; the middle one 0."""
        return np.radians(_steps(self.roll_deg, self.roll_step_deg))

    def tilts(self) -> np.ndarray:
        """(T, 2) turns (radians) of the direction and object together about the patch's x
        and y axes; the middle one (0, 0)."""
        ax = np.radians(_steps(self.tilt_deg, self.tilt_step_deg))
        x, y = np.meshgrid(ax, ax, indexing="xy")
        return np.stack([x.ravel(), y.ravel()], -1)


def _steps(half: float, step: float) -> np.ndarray:
    k = round(half / step)
    return np.arange(-k, k + 1) * step


BACK = 0.3
"""Metres behind the placement's centre that the patch's rays start."""


def leading_points(r: np.ndarray, cell: float) -> np.ndarray:
    """(M, 3) of ``r`` (N, 3), the one furthest along z in each ``cell``-m column across
    x and y: the points that meet the scene first when slid along z."""
    keys = np.floor(r[:, :2] / cell).astype(np.int64)
    order = np.lexsort((-r[:, 2], keys[:, 1], keys[:, 0]))
    k = keys[order]
    first = np.r_[True, np.any(k[1:] != k[:-1], axis=1)]
    return r[order[first]]


def slide_stops(depth: np.ndarray, pixel: float, r: np.ndarray, offsets: np.ndarray,
                rolls: np.ndarray) -> np.ndarray:
    """(R, M) how far (m, along the rays) the object's centre goes from the patch's ray
    origins before one of its points ``r`` (N, 3; about the centre, patch axes, z along
    the rays) meets the scene, rolled by each of ``rolls`` (R,) about z and moved by each
    of ``offsets`` (M, 2): per point, the orthographic ``depth`` (P, P; 0: nothing, no
    bound) at its pixel less its own z; the minimum over points (inf: nothing bounds)."""
    p = depth.shape[0]
    half = p * pixel / 2
    out = np.empty((len(rolls), len(offsets)))
    for i, a in enumerate(rolls):
        c, s = np.cos(a), np.sin(a)
        x = c * r[:, 0] - s * r[:, 1]
        y = s * r[:, 0] + c * r[:, 1]
        col = np.floor((x[None] + offsets[:, :1] + half) / pixel).astype(np.int64)
        row = np.floor((y[None] + offsets[:, 1:] + half) / pixel).astype(np.int64)
        inside = (col >= 0) & (col < p) & (row >= 0) & (row < p)
        d = depth[np.clip(row, 0, p - 1), np.clip(col, 0, p - 1)]
        stop = np.where(inside & (d > 0), d - r[None, :, 2], np.inf)
        out[i] = stop.min(axis=1)
    return out


def pick_seat(stops: np.ndarray, cfg: SeatSearchConfig) -> tuple[int, int, int] | None:
    """``(tilt, roll, offset)`` indices the placement moves to, or None to keep it (module
    docstring): ``stops`` (T, R, M) of each tilt's :func:`slide_stops`, the unmoved
    placement at the middle of each axis. Among those within ``tol`` of the deepest, the
    one nearest their mean (a degree counting as a millimetre)."""
    own = stops[len(stops) // 2, stops.shape[1] // 2, stops.shape[2] // 2]
    ok = np.isfinite(stops) & (stops <= own + cfg.max_gain)
    if not np.isfinite(own) or not ok.any():
        return None
    best = stops[ok].max()
    if best < own + cfg.min_gain:
        return None
    near = np.argwhere(ok & (stops >= best - cfg.tol))
    tilts, rolls, offs = cfg.tilts(), cfg.rolls(), cfg.offsets()
    pos = np.c_[np.degrees(tilts[near[:, 0]]) * 1e-3, np.degrees(rolls[near[:, 1]]) * 1e-3,
                offs[near[:, 2]]]
    k = int(np.argmin(((pos - pos.mean(0)) ** 2).sum(1)))
    return int(near[k, 0]), int(near[k, 1]), int(near[k, 2])


def search_stops(p: Placement, scene: TSDFScene, points_O: np.ndarray,
                 cfg: SeatSearchConfig) -> tuple[np.ndarray, np.ndarray]:
    """``(stops (T, R, M), frames (T, 3, 3))``: each tilt's patch frame (its z the turned
    direction) and :func:`slide_stops` on its patch. Object and direction turn together,
    so the object's points keep their coordinates in the turned patch's axes."""
    R_P = view_rotation(p.a_insert / np.linalg.norm(p.a_insert))
    centre = p.T_world_O[:3, 3]
    r = leading_points((points_O @ p.T_world_O[:3, :3].T) @ R_P, cfg.point_grid)
    pixels = round(cfg.patch / cfg.pixel)
    frames = np.stack([R_P @ euler_to_matrix((tx, ty, 0.0)) for tx, ty in cfg.tilts()])
    stops = np.stack([
        slide_stops(scene.render_parallel(make_transform(F, centre - BACK * F[:, 2]),
                                          cfg.patch, pixels),
                    cfg.pixel, r, cfg.offsets(), cfg.rolls()) for F in frames])
    return stops, frames


def seat_search(p: Placement, c: SeatCandidates, clearance: float, press: float = 0.0
                ) -> Placement:
    """``p`` turned and moved to where it slides deepest on ``c``'s fine scene and seated
    there, its direction turned with it (module docstring); ``p`` itself where ``c`` has
    no fine scene or nothing gains."""
    cfg = c.seat_search
    scene = None if cfg is None else c.seat_scene(p.T_world_O[:3, 3])
    if scene is None:
        return p
    stops, frames = search_stops(p, scene, c.seat_points, cfg)
    chosen = pick_seat(stops, cfg)
    if chosen is None:
        return p
    t, i, j = chosen
    F, a, off = frames[t], cfg.rolls()[i : i + 1], cfg.offsets()[j : j + 1]
    R_P = view_rotation(p.a_insert / np.linalg.norm(p.a_insert))
    centre = p.T_world_O[:3, 3]
    depth = scene.render_parallel(make_transform(F, centre - BACK * F[:, 2]), cfg.patch,
                                  round(cfg.patch / cfg.pixel))
    body = (c.tsdf.inside_points() @ p.T_world_O[:3, :3].T) @ R_P
    stop = float(slide_stops(depth, cfg.pixel, body, off, a)[0, 0])
    Rz = euler_to_matrix((0.0, 0.0, a[0]))
    z = stop - clearance - c.seat_gap + press - BACK
    T_world_O = make_transform(F @ Rz @ R_P.T @ p.T_world_O[:3, :3],
                               centre + F @ np.array([off[0, 0], off[0, 1], z]))
    moved = T_world_O @ invert_transform(p.T_world_O)
    return replace(p, a_insert=F[:, 2].copy(), T_place=moved @ p.T_place,
                   T_world_O=T_world_O)
