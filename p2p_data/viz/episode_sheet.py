"""``p2p-data show``: an episode as one picture, and a grid of episodes (headless, Agg).

The episode sheet holds, for one stored episode:

* every capture as RGB beside its depth (one colour scale for all, bar in metres);
* the object view's depth and mask;
* one capture, the one that sees the target most centrally, drawn large with the target's
  box projected into it: the shelf's target region, or the block task's fixture (its
  bounding box); and each stored attempt or demonstration as the object's bounding box at
  its placement (the object moves with the gripper from ``T_pick`` to ``T_place``), green
  for success, red otherwise, labelled with its reason.

Boxes are projected with :func:`p2p_data.camera.world_to_pixels` (the conventions of
:mod:`p2p_data.geometry`): their 8 corners, joined by the box's 12 edges.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from p2p_data.camera import Intrinsics, world_to_pixels
from p2p_data.geometry import OrientedBox, invert_transform, make_transform
from p2p_data.store.episodes import Store, read_arrays
from p2p_data.store.schema import decode_depth
from p2p_data.tasks import get_task

EDGES = [(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]
"""The 12 edges of :meth:`OrientedBox.corners` (corners that differ in one sign)."""
DPI = 100


def _body_box(a: dict[str, np.ndarray], slot: int, T_world_body: np.ndarray) -> OrientedBox:
    centre = make_transform(translation=a["bodies/centre"][slot])
    return OrientedBox(T_world_body @ centre, a["bodies/half_extents"][slot])


def _slot(a: dict[str, np.ndarray], body: int) -> int:
    return int(np.flatnonzero(a["bodies/body_id"] == body)[0])


def target_box(a: dict[str, np.ndarray], task: str) -> OrientedBox:
    """The box to draw (:meth:`p2p_data.tasks.base.Task.target_box`): the shelf's target
    region, or the block task's fixture."""
    return get_task(task).target_box(a)


def placed_boxes(a: dict[str, np.ndarray]) -> list[tuple[OrientedBox, int]]:
    """The object's bounding box at each stored attempt's placement, with its reward."""
    if "attempts/T_place" not in a:
        return []
    slot = _slot(a, int(a["episode/target_body"]))
    T0 = a["bodies/T_world_body"][slot]
    return [(_body_box(a, slot, T_place @ invert_transform(T_pick) @ T0), int(r))
            for T_pick, T_place, r in zip(a["attempts/T_pick"], a["attempts/T_place"],
                                          a["attempts/reward"], strict=True)]


def project_box(box: OrientedBox, intr: Intrinsics, T_world_cam: np.ndarray) -> np.ndarray:
    """``(8, 2)`` pixel coordinates of the box's corners (nan behind the camera)."""
    return world_to_pixels(box.corners(), intr, T_world_cam)[0]


def central_view(box: OrientedBox, intr: Intrinsics, poses: np.ndarray) -> int:
    """The capture whose image shows the box's centre nearest its principal point."""
    centre = box.T_world_box[:3, 3][None]
    off = [np.linalg.norm(world_to_pixels(centre, intr, T)[0][0] - (intr.cx, intr.cy))
           for T in poses]
    return int(np.nanargmin(np.where(np.isfinite(off), off, np.inf)))


def _draw_box(ax: plt.Axes, uv: np.ndarray, colour: str, label: str = "") -> None:
    for i, j in EDGES:
        ax.plot(uv[[i, j], 0], uv[[i, j], 1], color=colour, linewidth=1.2)
    if label and np.isfinite(uv).all():
        ax.text(*uv.min(axis=0), label, color=colour, fontsize=7, va="bottom")


def _zoom(uv: np.ndarray, intr: Intrinsics, margin: float = 0.6, least: float = 40.0
          ) -> dict[str, tuple[float, float]]:
    """Axis limits around the drawn boxes (with ``margin`` of their size, at least ``least``
    px), within the image and with its aspect ratio."""
    uv = uv[np.isfinite(uv).all(axis=1)]
    if not len(uv):
        return {"xlim": (0, intr.width - 1), "ylim": (intr.height - 1, 0)}
    (u0, v0), (u1, v1) = uv.min(axis=0), uv.max(axis=0)
    half_w = max((u1 - u0) * (0.5 + margin), (v1 - v0) * (0.5 + margin) * intr.width
                 / intr.height, least)
    half_w = min(half_w, (intr.width - 1) / 2)
    half_h = half_w * intr.height / intr.width
    cu = float(np.clip((u0 + u1) / 2, half_w, intr.width - 1 - half_w))
    cv = float(np.clip((v0 + v1) / 2, half_h, intr.height - 1 - half_h))
    return {"xlim": (cu - half_w, cu + half_w), "ylim": (cv + half_h, cv - half_h)}


def _intrinsics(store: Store, key: str) -> Intrinsics:
    c = store.attrs["task_config"][key]
    return Intrinsics.from_fov(c["width"], c["height"], c["fov_y_deg"])


def _annotated(ax: plt.Axes, store: Store, a: dict[str, np.ndarray], reasons: list[str]
               ) -> int:
    intr, poses = _intrinsics(store, "capture"), a["captures/T_world_cam"]
    box = target_box(a, store.attrs["task"])
    v = central_view(box, intr, poses)
    ax.imshow(a["captures/rgb"][v])
    drawn = [project_box(box, intr, poses[v])]
    _draw_box(ax, drawn[0], "yellow", get_task(store.attrs["task"]).target_label)
    for (b, reward), why in zip(placed_boxes(a), reasons, strict=True):
        drawn.append(project_box(b, intr, poses[v]))
        _draw_box(ax, drawn[-1], "lime" if reward else "red", why)
    ax.set(**_zoom(np.concatenate(drawn), intr))
    ax.set_title(f"capture {v} (zoomed): target (yellow), placements (green success, red "
                 f"failure)", fontsize=8)
    ax.set_axis_off()
    return v


def episode_sheet(store: Store, index: int, entry: dict, path: Path) -> Path:
    """Draw committed episode ``index`` (its commit entry ``entry``) to ``path`` (PNG)."""
    a = read_arrays(store, index)
    rgb, depth = a["captures/rgb"], decode_depth(a["captures/depth"])
    n, cols = len(rgb), 8
    rows = -(-2 * n // cols)
    fig = plt.figure(figsize=(cols * 1.6, rows * 1.3 + 4.2))
    grid = fig.add_gridspec(rows + 3, cols, height_ratios=[1.3] * rows + [1.4, 1.4, 1.4])
    valid = depth[depth > 0]
    lo, hi = (float(valid.min()), float(valid.max())) if valid.size else (0.0, 1.0)
    image = None
    for i in range(n):
        r, c = divmod(2 * i, cols)
        ax_rgb, ax_d = fig.add_subplot(grid[r, c]), fig.add_subplot(grid[r, c + 1])
        ax_rgb.imshow(rgb[i])
        ax_rgb.set_title(f"view {i}", fontsize=6)
        image = ax_d.imshow(np.where(depth[i] > 0, depth[i], np.nan), vmin=lo, vmax=hi)
        for ax in (ax_rgb, ax_d):
            ax.set_axis_off()
    if image is not None:
        fig.colorbar(image, ax=fig.axes, fraction=0.015, pad=0.01).set_label("depth (m)")
    ov_d = decode_depth(a["object_view/depth"])
    for k, (img, title) in enumerate(((np.where(ov_d > 0, ov_d, np.nan), "object view depth"),
                                      (a["object_view/mask"], "object view mask"))):
        ax = fig.add_subplot(grid[rows:, k * 2:k * 2 + 2])
        ax.imshow(img, cmap="viridis" if k == 0 else "gray")
        ax.set_title(title, fontsize=8)
        ax.set_axis_off()
    reasons = [m["reason"] for m in entry["meta"].get("attempts", [])]
    reasons += [""] * (len(placed_boxes(a)) - len(reasons))
    _annotated(fig.add_subplot(grid[rows:, 4:]), store, a, reasons)
    fig.suptitle(f"{store.path} episode {index} (seed {entry['seed']}, {store.attrs['task']} "
                 f"{store.attrs['setting']}, {store.attrs['split']})", fontsize=9)
    fig.subplots_adjust(left=0.02, right=0.9, top=0.94, bottom=0.02, hspace=0.35, wspace=0.05)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return Path(path)


def grid_sheet(store: Store, indices: list[int], path: Path, cols: int = 6) -> Path:
    """The first capture of each episode in ``indices``, in a grid, to ``path`` (PNG)."""
    rows = -(-len(indices) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(cols * 2.0, rows * 1.7), squeeze=False)
    for ax in axes.flat:
        ax.set_axis_off()
    for ax, i in zip(axes.flat, indices, strict=False):
        ax.imshow(read_arrays(store, i, ["captures/rgb"])["captures/rgb"][0])
        ax.set_title(f"episode {i}", fontsize=7)
    fig.suptitle(f"{store.path}: first capture of {len(indices)} episodes", fontsize=9)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return Path(path)
