"""Pinhole cameras: intrinsics, look-at poses, OpenGL <-> OpenCV, projection and unprojection.

All conventions (OpenCV camera frame, pixel centres at integer coordinates, metric z-depth with
0 for "no surface", ``T_world_cam`` poses) are those written in :mod:`p2p_data.geometry`.
pybullet takes column-major 16-float OpenGL view and projection matrices; the functions here
are the only place that builds or reads them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from p2p_data.geometry import invert_transform, make_transform, transform_points

# OpenCV camera frame -> OpenGL camera frame (flip y and z); its own inverse.
_CV_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of a ``width x height`` image, focal lengths and principal point in px."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"image size must be positive, got {self.width} x {self.height}")
        if not (self.fx > 0 and self.fy > 0):
            raise ValueError(f"focal lengths must be positive, got fx={self.fx}, fy={self.fy}")

    @classmethod
    def from_fov(cls, width: int, height: int, fov_y_deg: float) -> Intrinsics:
        """Square pixels, a vertical field of view in degrees, the principal point centred."""
        if not 0.0 < fov_y_deg < 180.0:
            raise ValueError(f"vertical field of view must be in (0, 180) degrees, got {fov_y_deg}")
        f = 0.5 * height / math.tan(math.radians(fov_y_deg) / 2.0)
        return cls(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0)

    @property
    def K(self) -> np.ndarray:
        """The 3x3 intrinsic matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def to_dict(self) -> dict[str, float]:
        return {"width": self.width, "height": self.height, "fx": self.fx, "fy": self.fy,
                "cx": self.cx, "cy": self.cy}


@dataclass(frozen=True, eq=False)
class Camera:
    """A camera: intrinsics, its pose ``T_world_cam`` (4x4, OpenCV frame) and clip planes (m)."""

    intrinsics: Intrinsics
    T_world_cam: np.ndarray
    near: float = 0.05
    far: float = 5.0

    def __post_init__(self) -> None:
        T = np.asarray(self.T_world_cam, dtype=float)
        if T.shape != (4, 4):
            raise ValueError(f"T_world_cam must be 4x4, got shape {T.shape}")
        if not 0.0 < self.near < self.far:
            raise ValueError(f"need 0 < near < far, got near={self.near}, far={self.far}")
        object.__setattr__(self, "T_world_cam", T)


def look_at(eye: Sequence[float], target: Sequence[float],
            up: Sequence[float] = (0.0, 0.0, 1.0)) -> np.ndarray:
    """``T_world_cam`` of a camera at ``eye`` looking at ``target``, ``up`` pointing image-up.

    The camera's +z is along ``target - eye``; its -y (image up) is as close to ``up`` as
    possible. Raises ``ValueError`` if the view direction is parallel to ``up``: pass another
    ``up`` (for a top-down camera, e.g. the world +Y).
    """
    eye = np.asarray(eye, dtype=float)
    forward = np.asarray(target, dtype=float) - eye
    norm = np.linalg.norm(forward)
    if norm < 1e-9:
        raise ValueError("look_at: eye and target coincide")
    forward /= norm
    right = np.cross(forward, np.asarray(up, dtype=float))
    if np.linalg.norm(right) < 1e-6:
        raise ValueError(f"look_at: view direction {forward.round(3).tolist()} is parallel to "
                         f"up {list(up)}; pass a different up vector")
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    return make_transform(np.stack([right, down, forward], axis=1), eye)


def gl_view_matrix(T_world_cam: np.ndarray) -> list[float]:
    """pybullet's view matrix (world -> OpenGL camera, 16 floats column-major) of a pose."""
    view = _CV_TO_GL @ invert_transform(T_world_cam)
    return view.flatten(order="F").tolist()


def pose_from_gl_view(view: Sequence[float]) -> np.ndarray:
    """``T_world_cam`` (OpenCV frame) from pybullet's 16-float column-major view matrix."""
    V = np.asarray(view, dtype=float).reshape(4, 4, order="F")
    return invert_transform(_CV_TO_GL @ V)


# Where inside a pixel a renderer samples the scene, in OpenGL window coordinates (x right,
# y up, pixel (i, j) covering [i, i + 1] x [j, j + 1]). OpenGL samples pixel centres; pybullet's
# TinyRenderer samples the lower-left corner (measured: tests/data/sim/test_sim.py).
GL_PIXEL_CENTRE: tuple[float, float] = (0.5, 0.5)


def gl_projection_matrix(intr: Intrinsics, near: float, far: float,
                         sample_offset: tuple[float, float] = GL_PIXEL_CENTRE) -> list[float]:
    """OpenGL projection (16 floats column-major) that renders exactly the pinhole ``intr``.

    Image row v is OpenGL window row ``H - 1 - v`` (pybullet returns images top row first). A
    renderer sampling pixel (u, v) at window offset ``(ox, oy)`` sees NDC
    ``x = 2 (u + ox) / W - 1`` and ``y = 1 - 2 (v + 1 - oy) / H``; the matrix maps the ray
    through our pixel centre ``(u, v)`` there.
    """
    W, H = intr.width, intr.height
    ox, oy = sample_offset
    P = np.zeros((4, 4))
    P[0, 0] = 2.0 * intr.fx / W
    P[0, 2] = 1.0 - 2.0 * (intr.cx + ox) / W
    P[1, 1] = 2.0 * intr.fy / H
    P[1, 2] = 2.0 * (intr.cy + 1.0 - oy) / H - 1.0
    P[2, 2] = -(far + near) / (far - near)
    P[2, 3] = -2.0 * far * near / (far - near)
    P[3, 2] = -1.0
    return P.flatten(order="F").tolist()


def intrinsics_from_gl_projection(proj: Sequence[float], width: int, height: int,
                                  sample_offset: tuple[float, float] = GL_PIXEL_CENTRE
                                  ) -> Intrinsics:
    """Inverse of :func:`gl_projection_matrix` for a ``width x height`` image."""
    P = np.asarray(proj, dtype=float).reshape(4, 4, order="F")
    ox, oy = sample_offset
    fx = P[0, 0] * width / 2.0
    fy = P[1, 1] * height / 2.0
    cx = (1.0 - P[0, 2]) * width / 2.0 - ox
    cy = (P[1, 2] + 1.0) * height / 2.0 - 1.0 + oy
    return Intrinsics(width, height, fx, fy, cx, cy)


def near_far_from_gl_projection(proj: Sequence[float]) -> tuple[float, float]:
    """Clip planes (m) of an OpenGL perspective projection matrix."""
    P = np.asarray(proj, dtype=float).reshape(4, 4, order="F")
    a, b = P[2, 2], P[2, 3]
    return b / (a - 1.0), b / (a + 1.0)


def depth_buffer_to_metric(buffer: np.ndarray, near: float, far: float) -> np.ndarray:
    """Metric z-depth (m, float32) from an OpenGL depth buffer in [0, 1]; 0 where buffer >= 1."""
    buffer = np.asarray(buffer, dtype=np.float64)
    depth = far * near / (far - (far - near) * buffer)
    depth[buffer >= 1.0] = 0.0
    return depth.astype(np.float32)


def pixel_grid(intr: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """``(u, v)`` coordinates of every pixel centre, each ``(H, W)`` float64."""
    u, v = np.meshgrid(np.arange(intr.width, dtype=float), np.arange(intr.height, dtype=float))
    return u, v


def depth_to_camera_points(depth: np.ndarray, intr: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """Unproject a ``(H, W)`` metric depth image to camera-frame points.

    Returns ``points`` ``(N, 3)`` (m, OpenCV camera frame) for the N pixels with depth > 0, and
    their pixel coordinates ``uv`` ``(N, 2)`` (integers as float: column, row).
    """
    depth = np.asarray(depth, dtype=np.float64)
    if depth.shape != (intr.height, intr.width):
        raise ValueError(f"depth is {depth.shape}, intrinsics are {intr.height} x {intr.width}")
    u, v = pixel_grid(intr)
    valid = np.isfinite(depth) & (depth > 0)
    z = depth[valid]
    x = (u[valid] - intr.cx) / intr.fx * z
    y = (v[valid] - intr.cy) / intr.fy * z
    return np.stack([x, y, z], axis=1), np.stack([u[valid], v[valid]], axis=1)


def depth_to_world_points(depth: np.ndarray, intr: Intrinsics, T_world_cam: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Like :func:`depth_to_camera_points`, with the points in the world frame."""
    points, uv = depth_to_camera_points(depth, intr)
    return transform_points(T_world_cam, points), uv


def world_to_pixels(points: np.ndarray, intr: Intrinsics, T_world_cam: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Project ``(N, 3)`` world points; returns ``uv`` ``(N, 2)`` (px) and z-depth ``(N,)`` (m).

    Points behind the camera (z <= 0) get ``uv = nan``.
    """
    cam = transform_points(invert_transform(T_world_cam), points)
    z = cam[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = intr.fx * cam[:, 0] / z + intr.cx
        v = intr.fy * cam[:, 1] / z + intr.cy
    uv = np.stack([u, v], axis=1)
    uv[z <= 0] = np.nan
    return uv, z
