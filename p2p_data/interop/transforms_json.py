"""Captures to and from the nerfstudio / instant-ngp ``transforms.json`` format.

A folder with ``transforms.json``, ``images/frame_NNNNN.png`` (RGB) and
``depth/frame_NNNNN.png`` (16-bit depth in millimetres, 0 = none). In the JSON:

* shared pinhole intrinsics ``fl_x``, ``fl_y``, ``cx``, ``cy``, ``w``, ``h`` (px) and
  ``camera_model: "OPENCV"`` with zero distortion;
* per frame ``file_path``, ``depth_file_path`` and ``transform_matrix``: camera-to-world in the
  OpenGL convention (camera looking along -z, +y up), i.e. ``T_world_cam @ diag(1, -1, -1, 1)``
  of our OpenCV-frame pose;
* ``depth_unit_scale_factor: 0.001`` (metres per depth unit), as nerfstudio reads it.

Real captures (e.g. posed by COLMAP and converted by nerfstudio's ``ns-process-data``) come
in the same way; depth is then optional.

Pixel centres: ours are at integer coordinates (pixel ``(u, v)`` covers ``[u - 0.5, u + 0.5)``,
:mod:`p2p_data.camera`); nerfstudio, instant-ngp and COLMAP put them at ``+0.5`` (a ray
through pixel index ``i`` passes ``i + 0.5``), so a centred camera has ``cx = W / 2`` there and
``(W - 1) / 2`` here. Export adds :data:`PIXEL_CENTRE` to ``cx`` and ``cy``; import subtracts
it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from PIL import Image

from p2p_data.camera import Intrinsics
from p2p_data.errors import UserError
from p2p_data.sim.captures import CaptureSet

CV_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])
DEPTH_UNIT = 0.001
PIXEL_CENTRE = 0.5
"""Where transforms.json's readers put a pixel's centre, relative to ours (px)."""


def export_captures(captures: CaptureSet, folder: Path) -> Path:
    """Write ``captures`` as a transforms.json folder; returns the JSON's path."""
    folder = Path(folder)
    (folder / "images").mkdir(parents=True, exist_ok=True)
    (folder / "depth").mkdir(parents=True, exist_ok=True)
    intr = captures.intrinsics
    frames = []
    for i, (rgb, depth, T) in enumerate(zip(captures.rgb, captures.depth, captures.T_world_cam,
                                            strict=True)):
        name = f"frame_{i:05d}.png"
        Image.fromarray(np.ascontiguousarray(rgb)).save(folder / "images" / name)
        mm = np.clip(np.rint(np.asarray(depth) / DEPTH_UNIT), 0, 65535).astype(np.uint16)
        Image.fromarray(mm).save(folder / "depth" / name)
        frames.append({"file_path": f"images/{name}", "depth_file_path": f"depth/{name}",
                       "transform_matrix": (np.asarray(T) @ CV_TO_GL).tolist()})
    meta = {"camera_model": "OPENCV", "fl_x": intr.fx, "fl_y": intr.fy,
            "cx": intr.cx + PIXEL_CENTRE, "cy": intr.cy + PIXEL_CENTRE, "w": intr.width,
            "h": intr.height, "k1": 0.0, "k2": 0.0, "p1": 0.0, "p2": 0.0,
            "depth_unit_scale_factor": DEPTH_UNIT, "near": captures.near, "far": captures.far,
            "frames": frames}
    path = folder / "transforms.json"
    path.write_text(json.dumps(meta, indent=1))
    return path


def _read_image(path: Path, what: str) -> np.ndarray:
    try:
        return np.asarray(Image.open(path))
    except (OSError, ValueError) as exc:
        raise UserError(f"{path}: cannot read the {what} image ({exc})") from exc


def import_captures(path: Path) -> CaptureSet:
    """Read a transforms.json (file or folder) into a :class:`CaptureSet` (depth in m;
    zeros where a frame has no depth file)."""
    path = Path(path)
    path = path / "transforms.json" if path.is_dir() else path
    try:
        meta = json.loads(path.read_text())
        intr = Intrinsics(int(meta["w"]), int(meta["h"]), float(meta["fl_x"]),
                          float(meta.get("fl_y", meta["fl_x"])),
                          float(meta["cx"]) - PIXEL_CENTRE, float(meta["cy"]) - PIXEL_CENTRE)
        frames = meta["frames"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise UserError(f"{path}: not a readable transforms.json ({type(exc).__name__}: "
                        f"{exc})") from exc
    if any(abs(float(meta.get(k, 0.0))) > 1e-12 for k in ("k1", "k2", "p1", "p2")):
        raise UserError(f"{path}: distorted cameras are not supported; undistort the images "
                        f"first (e.g. ns-process-data)")
    scale = float(meta.get("depth_unit_scale_factor", DEPTH_UNIT))
    rgb, depth, poses = [], [], []
    for f in frames:
        rgb.append(_read_image(path.parent / f["file_path"], "colour")[..., :3])
        d = f.get("depth_file_path")
        depth.append(_read_image(path.parent / d, "depth").astype(np.float32) * scale if d
                     else np.zeros((intr.height, intr.width), np.float32))
        poses.append(np.asarray(f["transform_matrix"], dtype=float) @ CV_TO_GL)
    n = len(frames)
    return CaptureSet(rgb=np.stack(rgb), depth=np.stack(depth).astype(np.float32),
                      seg=np.full((n, intr.height, intr.width), -1, np.int32),
                      intrinsics=intr, T_world_cam=np.stack(poses),
                      near=float(meta.get("near", 0.05)), far=float(meta.get("far", 5.0)),
                      renderer="imported")
