"""Training and test data for shell predictors: exact shells of objects from random views.

Each sample is one object (from a named set, :mod:`p2p_data.assets.object_sets`) at a random
orientation (``orientation``: ``uniform`` over all rotations, or ``resting``: one of the
object's stable poses on a horizontal plane, drawn by its quasi-static probability
(:func:`trimesh.poses.compute_stable_poses`), turned by a uniform yaw about the vertical, as an
object lies on the table of the tasks' object view), seen by the object-view camera
(:class:`p2p_data.sim.object_view.ObjectViewConfig` intrinsics) from a random direction above it
(elevation U[``elevation_deg``]) at a distance U[``distance``], looking at its centre of mass;
with ``fill`` (the framed object view of :mod:`p2p_data.sim.object_view`, the shelf's), the
camera then moves along its line of sight until the object spans U[``fill``] of the image
(:func:`p2p_data.sim.object_view.framed_distance`, from the first view's mask).
The shell is ray cast exactly (:func:`p2p_models.object.shell.render_shell`): entry depth, exit
depth, mask. Everything is drawn from one Generator; sample ``j`` of object ``i`` uses ``[seed,
i, j]``.

For the network, images are cut to a ``crop`` x ``crop`` window centred on the mask's
bounding box (zero outside the image): :func:`crop_window`, :func:`to_inputs`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import trimesh
from tqdm import tqdm

from p2p_data.assets.meshes import prepare_mesh
from p2p_data.assets.object_sets import load_object, object_names
from p2p_data.camera import Intrinsics, look_at
from p2p_data.config import require
from p2p_data.geometry import make_transform, random_rotation
from p2p_data.sim.object_view import FRAMING_STEPS, ObjectViewConfig, framed_distance
from p2p_models.object.shell import render_shell

DEPTH_SCALE = 0.1
"""Metres per network unit: relative depths and thicknesses are divided by it."""
ORIENTATIONS = ("uniform", "resting")
"""How a sample's object is turned (module docstring)."""


@dataclass(frozen=True)
class ShellDataConfig:
    """Which objects, how many views of each, and the view ranges."""

    set_name: str = "synthetic"
    split: str = "train"
    objects: int = 200
    views: int = 8
    distance: tuple[float, float] = (0.28, 0.42)
    elevation_deg: tuple[float, float] = (30.0, 85.0)
    crop: int = 96
    seed: int = 0
    orientation: str = "resting"
    """One of :data:`ORIENTATIONS` (module docstring); checkpoints made before the option
    (2026-12-20) were trained ``uniform``."""
    fill: tuple[float, float] | None = None
    """Framed views: the share of the image the object is framed to, drawn uniformly in this
    range (module docstring); None: views stay at ``distance``."""

    def __post_init__(self) -> None:
        require(self.orientation in ORIENTATIONS, f"orientation must be one of "
                f"{', '.join(ORIENTATIONS)}, got {self.orientation!r}")
        require(self.objects >= 1 and self.views >= 1, "objects and views must be >= 1")
        require(self.crop % 8 == 0 and self.crop >= 32, "crop must be a multiple of 8, >= 32")
        require(self.fill is None or 0.05 <= self.fill[0] <= self.fill[1] <= 1.0,
                f"fill must be a range within [0.05, 1] (share of the image), got {self.fill}")


@dataclass(frozen=True, eq=False)
class ShellSamples:
    """``entry``, ``exit`` (N, crop, crop) float32 m (0 outside the mask), ``mask`` (N, crop,
    crop) bool, each window's ``top_left`` (N, 2) (row, col) in the full view, and which
    object each sample shows."""

    entry: np.ndarray
    exit: np.ndarray
    mask: np.ndarray
    top_left: np.ndarray
    names: list[str]

    def intrinsics(self, i: int) -> Intrinsics:
        """Intrinsics of sample ``i``'s window (the view's, principal point shifted)."""
        full, (r0, c0), s = view_intrinsics(), self.top_left[i], self.entry.shape[-1]
        return Intrinsics(s, s, full.fx, full.fy, full.cx - c0, full.cy - r0)


FILL_SPREAD = 0.1
"""Training views of a framed object view are framed within this much of its ``fill``."""
FRAMED_CROP = 128
"""The crop (px) of a UNet for framed views: a box spanning up to 80% of the 160 x 120 view."""


def framing_range(fill: float | None) -> tuple[float, float] | None:
    """The ``ShellDataConfig.fill`` range that trains a UNet for an object view framed to
    ``fill`` (:data:`FILL_SPREAD` either side, within [0.05, 1]); None for unframed views."""
    if fill is None:
        return None
    return max(0.05, fill - FILL_SPREAD), min(1.0, fill + FILL_SPREAD)


def for_framing(data: ShellDataConfig, fill: float | None) -> ShellDataConfig:
    """``data`` for an object view framed to ``fill`` (None: unframed, ``data`` itself): its
    :func:`framing_range` and the :data:`FRAMED_CROP` that holds the framed object."""
    if fill is None:
        return data
    return replace(data, fill=framing_range(fill), crop=FRAMED_CROP)


def view_intrinsics() -> Intrinsics:
    ov = ObjectViewConfig()
    return Intrinsics.from_fov(ov.width, ov.height, ov.fov_y_deg)


def crop_window(mask: np.ndarray, size: int) -> tuple[int, int]:
    """Top-left (row, col) of the ``size`` window centred on the mask's bounding box."""
    rows, cols = np.nonzero(mask)
    if len(rows) == 0:
        return (mask.shape[0] - size) // 2, (mask.shape[1] - size) // 2
    r = (rows.min() + rows.max() + 1) // 2 - size // 2
    c = (cols.min() + cols.max() + 1) // 2 - size // 2
    return int(r), int(c)


def crop(image: np.ndarray, top_left: tuple[int, int], size: int) -> np.ndarray:
    """The ``size`` x ``size`` window at ``top_left`` of ``image`` (H, W), zero outside."""
    out = np.zeros((size, size), dtype=image.dtype)
    r0, c0 = top_left
    rs, cs = max(r0, 0), max(c0, 0)
    re, ce = min(r0 + size, image.shape[0]), min(c0 + size, image.shape[1])
    if rs < re and cs < ce:
        out[rs - r0:re - r0, cs - c0:ce - c0] = image[rs:re, cs:ce]
    return out


def uncrop(window: np.ndarray, top_left: tuple[int, int], shape: tuple[int, int]
           ) -> np.ndarray:
    """Inverse of :func:`crop` (zero where the window did not reach)."""
    out = np.zeros(shape, dtype=window.dtype)
    size = window.shape[0]
    r0, c0 = top_left
    rs, cs = max(r0, 0), max(c0, 0)
    re, ce = min(r0 + size, shape[0]), min(c0 + size, shape[1])
    if rs < re and cs < ce:
        out[rs:re, cs:ce] = window[rs - r0:re - r0, cs - c0:ce - c0]
    return out


def to_inputs(entry: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Network input (2, S, S) float32 (mask; entry depth relative to its median within the
    mask, in :data:`DEPTH_SCALE` units) and that median (m), for one cropped sample."""
    ref = float(np.median(entry[mask])) if mask.any() else 0.0
    rel = np.where(mask, (entry - ref) / DEPTH_SCALE, 0.0)
    return np.stack([mask.astype(np.float32), rel.astype(np.float32)]), ref


Poses = tuple[np.ndarray, np.ndarray]
"""A mesh's stable poses: (P, 3, 3) rotations and their (P,) probabilities (summing to 1)."""


def stable_rotations(mesh: trimesh.Trimesh) -> Poses:
    """The rotations that rest ``mesh`` (centred at its COM) on a horizontal plane, and
    how likely each is (:func:`trimesh.poses.compute_stable_poses`; one upright pose, of
    probability 1, where it finds none)."""
    transforms, probs = trimesh.poses.compute_stable_poses(mesh)
    if len(transforms) == 0 or not np.sum(probs) > 0:
        return np.eye(3)[None], np.ones(1)
    probs = np.asarray(probs, dtype=float)
    return np.asarray(transforms)[:, :3, :3], probs / probs.sum()


def sample_rotation(rng: np.random.Generator, poses: Poses | None) -> np.ndarray:
    """(3, 3): uniform over all rotations (``poses`` None), or a stable pose drawn by its
    probability, turned by a uniform yaw about world z."""
    if poses is None:
        return random_rotation(rng)
    rots, probs = poses
    yaw = rng.uniform(-np.pi, np.pi)
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ rots[
        rng.choice(len(rots), p=probs)]


def _sample(mesh, rng: np.random.Generator, cfg: ShellDataConfig, poses: Poses | None):
    m = mesh.copy().apply_transform(make_transform(sample_rotation(rng, poses)))
    el = np.radians(rng.uniform(*cfg.elevation_deg))
    az = rng.uniform(-np.pi, np.pi)
    dist = rng.uniform(*cfg.distance)
    ray = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    shell = render_shell(m, view_intrinsics(), look_at(dist * ray, (0.0, 0.0, 0.0)))
    if cfg.fill is not None:
        ov, fill = ObjectViewConfig(), rng.uniform(*cfg.fill)
        for _ in range(FRAMING_STEPS):
            dist = framed_distance(shell.mask, dist, fill, ov.min_distance, ov.max_distance)
            shell = render_shell(m, view_intrinsics(), look_at(dist * ray, (0.0, 0.0, 0.0)))
    tl = crop_window(shell.mask, cfg.crop)
    return (crop(shell.entry, tl, cfg.crop), crop(shell.exit, tl, cfg.crop),
            crop(shell.mask, tl, cfg.crop), tl)


def make_samples(cfg: ShellDataConfig, progress: bool = False) -> ShellSamples:
    """``cfg.objects`` x ``cfg.views`` samples (module docstring)."""
    names = object_names(cfg.set_name, cfg.split, cfg.objects)
    entry, exit_, mask, corners, shown = [], [], [], [], []
    for i, name in enumerate(tqdm(names, desc=f"shells {cfg.set_name}", unit="object",
                                  disable=not progress)):
        raw, scale = load_object(cfg.set_name, name)
        mesh = prepare_mesh(raw, name, scale).mesh
        poses = stable_rotations(mesh) if cfg.orientation == "resting" else None
        for j in range(cfg.views):
            e, x, m, tl = _sample(mesh, np.random.default_rng([cfg.seed, i, j]), cfg, poses)
            if m.sum() < 10:
                continue
            entry.append(e)
            exit_.append(x)
            mask.append(m)
            corners.append(tl)
            shown.append(name)
    return ShellSamples(np.stack(entry), np.stack(exit_), np.stack(mask),
                        np.array(corners, dtype=int).reshape(-1, 2), shown)
