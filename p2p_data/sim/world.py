"""The simulator layer: one pybullet world owned by one ``SimEnv``.

A ``SimEnv`` owns its own ``BulletClient`` (never pybullet's module-level default client), so
several environments live side by side in one process. It adds primitive and mesh bodies,
steps and settles the physics, and renders RGB, metric depth and segmentation from any
:class:`p2p_data.camera.Camera`. Frames and units are those of :mod:`p2p_data.geometry`.

Renderers: ``"tiny"`` is pybullet's CPU TinyRenderer; ``"egl"`` is its EGL (OpenGL) plugin,
fast on a GPU. ``"auto"`` picks ``"egl"`` only when a GPU device node is present
(``/dev/nvidia*`` or ``/dev/dri/renderD*``) and the plugin loads, otherwise ``"tiny"``: without
a GPU, EGL falls back to Mesa's software llvmpipe, which is no faster. The two renderers do not
give identical pixels, so the renderer used is recorded with every capture.

Snapshots: :meth:`SimEnv.snapshot` records how the world was built (every body-adding,
removing and recolouring call, in order) and its full physics state (pybullet's ``.bullet``
file); :meth:`SimEnv.from_snapshot` rebuilds that world in a fresh client. pybullet's in-memory
``restoreState`` restores poses and velocities but not the collision pairs' bookkeeping, so a
world that went through other contacts since saving steps differently afterwards (measured:
2e-6 m after 200 steps); a rebuilt world always starts the same.

Distances: pybullet grows every convex mesh shape (a URDF's ``<mesh>``, a convex part of
:meth:`SimEnv.add_mesh`) by a collision margin of :data:`CONVEX_MARGIN` (1 mm) in
``getClosestPoints``; boxes, spheres, cylinders and static concave meshes are exact. Measured:
two 5 cm convex mesh cubes 10, 5, 1, 0 mm apart read 8, 3, -1, -2 mm. :meth:`SimEnv.distance`
adds the margins back, so it is the true signed distance between the shapes (m; negative:
penetration), which every collision check of this package uses.
"""

from __future__ import annotations

import contextlib
import copy
import ctypes
import glob
import hashlib
import os
import pkgutil
import sys
import tempfile
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Literal, TypeVar

import numpy as np
import trimesh

from p2p_data.camera import (
    GL_PIXEL_CENTRE,
    Camera,
    depth_buffer_to_metric,
    gl_projection_matrix,
    gl_view_matrix,
)
from p2p_data.errors import ConfigError
from p2p_data.geometry import invert_transform, make_transform, matrix_to_pose, pose_to_matrix

RendererName = Literal["auto", "tiny", "egl"]

# Where each renderer samples inside a pixel (see p2p_data.camera.gl_projection_matrix).
_SAMPLE_OFFSET = {"tiny": (0.0, 0.0), "egl": GL_PIXEL_CENTRE}

CONVEX_MARGIN = 0.001
"""pybullet's collision margin of a convex mesh shape (m), by which ``getClosestPoints``
reads short per convex shape (module docstring)."""


@dataclass(frozen=True)
class SimConfig:
    """Physics and rendering settings of a :class:`SimEnv`."""

    timestep: float = 1.0 / 240.0
    """Physics step (s)."""
    gravity: float = -9.81
    """Gravity along world z (m/s^2)."""
    solver_iterations: int = 50
    """Constraint solver iterations per step."""
    renderer: RendererName = "auto"
    """``"tiny"`` (CPU), ``"egl"`` (OpenGL plugin) or ``"auto"`` (EGL only with a GPU)."""
    rolling_friction: float = 0.002
    """Rolling friction of every body (m): without it spheres and cylinders roll forever."""
    spinning_friction: float = 0.002
    """Torsional friction of every body (m)."""

    def __post_init__(self) -> None:
        if not 0.0 < self.timestep <= 0.05:
            raise ConfigError(f"timestep must be in (0, 0.05] s, got {self.timestep}")
        if self.solver_iterations < 1:
            raise ConfigError(f"solver_iterations must be >= 1, got {self.solver_iterations}")
        if self.rolling_friction < 0 or self.spinning_friction < 0:
            raise ConfigError("rolling_friction and spinning_friction must be >= 0")
        if self.renderer not in ("auto", "tiny", "egl"):
            raise ConfigError(f"renderer must be 'auto', 'tiny' or 'egl', got {self.renderer!r}")


@dataclass(frozen=True, eq=False)
class Frame:
    """One rendered view.

    ``rgb`` (H, W, 3) uint8; ``depth`` (H, W) float32 metric z-depth in metres, 0 where no
    surface; ``seg`` (H, W) int32 pybullet body id, -1 for background; ``camera`` the view.
    """

    rgb: np.ndarray
    depth: np.ndarray
    seg: np.ndarray
    camera: Camera


@contextlib.contextmanager
def _quiet_c_output() -> Iterator[None]:
    """Silence C-level stdout and stderr: pybullet prints banners on import, connect and
    plugin load. Used around those calls only."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = []
    try:
        for fd in (1, 2):
            saved.append((fd, os.dup(fd)))
    except OSError:
        for _, dup in saved:
            os.close(dup)
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            for fd, _ in saved:
                os.dup2(null.fileno(), fd)
            yield
            _LIBC.fflush(None)
    finally:
        for fd, dup in saved:
            os.dup2(dup, fd)
            os.close(dup)


_LIBC = ctypes.CDLL(None)
with _quiet_c_output():
    import pybullet
    from pybullet_utils.bullet_client import BulletClient


def _gpu_present() -> bool:
    return bool(glob.glob("/dev/nvidia[0-9]*") or glob.glob("/dev/dri/renderD*"))


def resolve_renderer(wanted: RendererName) -> Literal["tiny", "egl"]:
    """The renderer ``wanted`` gives on this machine (``auto``: ``egl`` only with a GPU and
    a loadable plugin), found by opening and closing one world."""
    if wanted != "auto":
        return wanted
    with SimEnv(SimConfig(renderer="auto")) as env:
        return env.renderer


F = TypeVar("F", bound=Callable[..., Any])


def _recorded(method: F) -> F:
    """Record a world-building call (name, arguments, result) for :meth:`SimEnv.snapshot`;
    calls made inside another recorded call are not recorded again."""
    def wrapper(self: SimEnv, *args: Any, **kwargs: Any) -> Any:
        self._depth += 1
        try:
            result = method(self, *args, **kwargs)
        finally:
            self._depth -= 1
        if self._depth == 0:  # copied: a caller may reuse its arrays
            self._recipe.append((method.__name__, copy.deepcopy(args), copy.deepcopy(kwargs),
                                 result))
        return result
    wrapper.__name__, wrapper.__doc__ = method.__name__, method.__doc__
    return wrapper  # type: ignore[return-value]


@dataclass(frozen=True, eq=False)
class Snapshot:
    """A world's build calls, in order, and its physics state (``.bullet`` bytes)."""

    config: SimConfig
    recipe: tuple[tuple[str, tuple, dict, Any], ...]
    state: bytes


class SimEnv:
    """One pybullet world: bodies, physics stepping, and rendering. Use as a context manager."""

    def __init__(self, config: SimConfig | None = None) -> None:
        self.config = config or SimConfig()
        with _quiet_c_output():
            self.client = BulletClient(connection_mode=pybullet.DIRECT)
        c = self.client
        c.resetSimulation()
        c.setPhysicsEngineParameter(fixedTimeStep=self.config.timestep,
                                    numSolverIterations=self.config.solver_iterations,
                                    deterministicOverlappingPairs=1)
        c.setGravity(0.0, 0.0, self.config.gravity)
        self.renderer: Literal["tiny", "egl"] = self._setup_renderer(self.config.renderer)
        self._scratch = tempfile.TemporaryDirectory(prefix="p2p-sim-")
        # pybullet reports and resets a base's centre-of-mass frame, but takes shapes (and the
        # creation pose) in the body frame; we keep each body's offset and always speak of the
        # body frame.
        self._T_body_com: dict[int, np.ndarray] = {}
        self._margin: dict[int, float] = {}
        """Each body's collision margin (m) where it has convex mesh shapes."""
        self._recipe: list[tuple[str, tuple, dict, Any]] = []
        self._depth = 0

    def _setup_renderer(self, wanted: RendererName) -> Literal["tiny", "egl"]:
        if wanted == "tiny" or (wanted == "auto" and not _gpu_present()):
            return "tiny"
        loader = pkgutil.get_loader("eglRenderer")
        plugin = -1
        if loader is not None:
            with _quiet_c_output():
                plugin = self.client.loadPlugin(loader.get_filename(), "_eglRendererPlugin")
        if plugin >= 0:
            return "egl"
        if wanted == "egl":
            raise RuntimeError("renderer='egl' asked for, but pybullet's EGL plugin did not load "
                               "(no EGL driver?); use renderer='tiny' or 'auto'")
        return "tiny"

    # ----------------------------------------------------------------- lifetime
    def close(self) -> None:
        """Disconnect the client; the env is unusable afterwards."""
        if getattr(self, "client", None) is not None:
            with contextlib.suppress(pybullet.error):
                self.client.disconnect()
            self.client = None  # type: ignore[assignment]
            self._scratch.cleanup()

    def __enter__(self) -> SimEnv:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ----------------------------------------------------------------- bodies
    def _add_body(self, collision: int, visual: int, mass: float, T_world_body: np.ndarray | None,
                  friction: float, com: Sequence[float] = (0.0, 0.0, 0.0)) -> int:
        pos, quat = matrix_to_pose(make_transform() if T_world_body is None else T_world_body)
        body = self.client.createMultiBody(baseMass=mass, baseCollisionShapeIndex=collision,
                                           baseVisualShapeIndex=visual, basePosition=pos.tolist(),
                                           baseOrientation=quat.tolist(),
                                           baseInertialFramePosition=[float(v) for v in com])
        if any(com):
            self._T_body_com[body] = make_transform(translation=com)
        self.client.changeDynamics(body, -1, lateralFriction=friction,
                                   rollingFriction=self.config.rolling_friction,
                                   spinningFriction=self.config.spinning_friction)
        return body

    @_recorded
    def add_box(self, half_extents: Sequence[float], T_world_body: np.ndarray | None = None,
                mass: float = 0.0, rgba: Sequence[float] = (0.7, 0.7, 0.7, 1.0),
                friction: float = 0.5) -> int:
        """A box with the given half extents (m); mass 0 makes it static. Returns its body id."""
        he = [float(h) for h in half_extents]
        if len(he) != 3 or min(he) <= 0:
            raise ValueError(f"box half extents must be 3 positive lengths, got {half_extents}")
        c = self.client
        col = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=he)
        vis = c.createVisualShape(pybullet.GEOM_BOX, halfExtents=he, rgbaColor=list(rgba))
        return self._add_body(col, vis, mass, T_world_body, friction)

    @_recorded
    def add_boxes(self, boxes: Sequence[tuple[Sequence[float], np.ndarray]],
                  T_world_body: np.ndarray | None = None, mass: float = 0.0,
                  rgba: Sequence[float] = (0.7, 0.7, 0.7, 1.0), friction: float = 0.5,
                  com: Sequence[float] = (0.0, 0.0, 0.0)) -> int:
        """One body made of several boxes: ``[(half_extents, T_body_box), ...]`` (m).

        Collision and visual use the exact boxes; the body has one id (one segmentation label).
        ``com`` is the centre of mass in the body frame (m); pybullet computes the inertia.
        """
        if not boxes:
            raise ValueError("add_boxes needs at least one box")
        halves, positions, orientations = [], [], []
        for half, T in boxes:
            he = [float(h) for h in half]
            if len(he) != 3 or min(he) <= 0:
                raise ValueError(f"box half extents must be 3 positive lengths, got {half}")
            pos, quat = matrix_to_pose(T)
            halves.append(he)
            positions.append(pos.tolist())
            orientations.append(quat.tolist())
        n, c = len(boxes), self.client
        col = c.createCollisionShapeArray([pybullet.GEOM_BOX] * n, halfExtents=halves,
                                          collisionFramePositions=positions,
                                          collisionFrameOrientations=orientations)
        vis = c.createVisualShapeArray([pybullet.GEOM_BOX] * n, halfExtents=halves,
                                       visualFramePositions=positions,
                                       visualFrameOrientations=orientations,
                                       rgbaColors=[list(rgba)] * n)
        return self._add_body(col, vis, mass, T_world_body, friction, com)

    @_recorded
    def add_cylinder(self, radius: float, height: float, T_world_body: np.ndarray | None = None,
                     mass: float = 0.0, rgba: Sequence[float] = (0.7, 0.7, 0.7, 1.0),
                     friction: float = 0.5) -> int:
        """A cylinder along its local z, centred on its origin (m). Returns its body id."""
        if radius <= 0 or height <= 0:
            raise ValueError(f"cylinder needs radius > 0 and height > 0, got {radius}, {height}")
        col = self.client.createCollisionShape(pybullet.GEOM_CYLINDER, radius=radius,
                                               height=height)
        mesh = trimesh.creation.cylinder(radius=radius, height=height, sections=64)
        return self._add_body(col, self._mesh_visual(mesh, rgba), mass, T_world_body, friction)

    @_recorded
    def add_sphere(self, radius: float, T_world_body: np.ndarray | None = None, mass: float = 0.0,
                   rgba: Sequence[float] = (0.7, 0.7, 0.7, 1.0), friction: float = 0.5) -> int:
        """A sphere of the given radius (m). Returns its body id."""
        if radius <= 0:
            raise ValueError(f"sphere needs radius > 0, got {radius}")
        col = self.client.createCollisionShape(pybullet.GEOM_SPHERE, radius=radius)
        mesh = trimesh.creation.icosphere(subdivisions=4, radius=radius)
        return self._add_body(col, self._mesh_visual(mesh, rgba), mass, T_world_body, friction)

    def _mesh_visual(self, mesh: trimesh.Trimesh, rgba: Sequence[float]) -> int:
        """A visual shape from an in-memory mesh (body frame, m).

        pybullet's own sphere and cylinder visuals are coarse tessellations whose surface lies
        up to 7 mm inside a 5 cm sphere, so rendered depth would disagree with the collision
        shape; a 4-times subdivided icosphere (0.05 mm for r = 5 cm) or a 64-sided cylinder
        (0.0012 r) stays within 0.1 mm.
        The mesh goes through an OBJ file in this env's scratch folder: the EGL renderer
        cannot draw meshes passed as vertex arrays.
        """
        text = trimesh.exchange.obj.export_obj(mesh, include_texture=False)
        name = hashlib.sha256(text.encode()).hexdigest()[:16] + ".obj"
        path = os.path.join(self._scratch.name, name)
        if not os.path.exists(path):
            with open(path, "w") as f:
                f.write(text)
        return self.client.createVisualShape(pybullet.GEOM_MESH, fileName=path,
                                             rgbaColor=list(rgba))

    @_recorded
    def add_mesh(self, visual_path: str, collision_paths: Sequence[str],
                 T_world_body: np.ndarray | None = None, mass: float = 0.0,
                 rgba: Sequence[float] = (0.7, 0.7, 0.7, 1.0), friction: float = 0.5) -> int:
        """A body whose visual is one mesh file and whose collision is convex part files.

        With ``mass == 0`` and a single collision file, the collision mesh is used as a static
        concave triangle mesh. Mesh vertices are in the body frame, in metres.
        """
        c = self.client
        if not collision_paths:
            raise ValueError("add_mesh needs at least one collision mesh file")
        for path in (visual_path, *collision_paths):
            if not os.path.isfile(path):
                raise FileNotFoundError(f"mesh file not found: {path}")
        if mass == 0.0 and len(collision_paths) == 1:
            col = c.createCollisionShape(pybullet.GEOM_MESH, fileName=collision_paths[0],
                                         flags=pybullet.GEOM_FORCE_CONCAVE_TRIMESH)
        else:
            n = len(collision_paths)
            col = c.createCollisionShapeArray([pybullet.GEOM_MESH] * n,
                                              fileNames=list(collision_paths))
        vis = c.createVisualShape(pybullet.GEOM_MESH, fileName=visual_path, rgbaColor=list(rgba))
        if col < 0 or vis < 0:
            raise ValueError(f"pybullet could not load the mesh {visual_path}")
        body = self._add_body(col, vis, mass, T_world_body, friction)
        if not (mass == 0.0 and len(collision_paths) == 1):
            self._margin[body] = CONVEX_MARGIN
        return body

    @_recorded
    def load_urdf(self, path: str | os.PathLike, T_world_body: np.ndarray | None = None,
                  fixed: bool = False, friction: float = 0.5) -> int:
        """Load a URDF (its inertial values used as written); returns its body id."""
        if not os.path.isfile(path):
            raise FileNotFoundError(f"URDF not found: {path}")
        pos, quat = matrix_to_pose(make_transform() if T_world_body is None else T_world_body)
        c = self.client
        with _quiet_c_output():
            body = c.loadURDF(str(path), pos.tolist(), quat.tolist(), useFixedBase=fixed,
                              flags=pybullet.URDF_USE_INERTIA_FROM_FILE)
        if any(shape[2] == pybullet.GEOM_MESH for shape in c.getCollisionShapeData(body, -1)):
            self._margin[body] = CONVEX_MARGIN  # the URDF importer's meshes are convex hulls
        info = c.getDynamicsInfo(body, -1)
        T_body_com = pose_to_matrix(info[3], info[4])
        if not np.allclose(T_body_com, np.eye(4)):
            self._T_body_com[body] = T_body_com
        c.changeDynamics(body, -1, lateralFriction=friction,
                         rollingFriction=self.config.rolling_friction,
                         spinningFriction=self.config.spinning_friction)
        return body

    def add_plane(self, z: float = 0.0, half_size: float = 5.0,
                  rgba: Sequence[float] = (0.9, 0.9, 0.9, 1.0)) -> int:
        """A static floor slab whose top face is at height ``z`` (m)."""
        thickness = 0.05
        return self.add_box((half_size, half_size, thickness),
                            make_transform(translation=(0.0, 0.0, z - thickness)), rgba=rgba)

    @_recorded
    def remove(self, body: int) -> None:
        """Remove a body from the world."""
        self.client.removeBody(body)
        self._T_body_com.pop(body, None)
        self._margin.pop(body, None)

    @_recorded
    def set_rgba(self, body: int, rgba: Sequence[float]) -> None:
        """Recolour a body's visual shape."""
        self.client.changeVisualShape(body, -1, rgbaColor=[float(v) for v in rgba])

    def snapshot(self) -> Snapshot:
        """This world's build calls and its current physics state (see the module docstring).

        Only bodies made through this env's methods are rebuilt; constraints are not saved.
        """
        path = os.path.join(self._scratch.name, "snapshot.bullet")
        self.client.saveBullet(path)
        with open(path, "rb") as f:
            state = f.read()
        return Snapshot(self.config, tuple(self._recipe), state)

    @classmethod
    def from_snapshot(cls, snapshot: Snapshot) -> SimEnv:
        """A fresh env that repeats ``snapshot``'s build calls and restores its state."""
        env = cls(snapshot.config)
        try:
            for name, args, kwargs, result in snapshot.recipe:
                again = getattr(env, name)(*args, **kwargs)
                if again != result:
                    raise RuntimeError(f"rebuilding a snapshot: {name} gave {again}, the "
                                       f"original gave {result}")
            path = os.path.join(env._scratch.name, "restore.bullet")
            with open(path, "wb") as f:
                f.write(snapshot.state)
            env.client.restoreState(fileName=path)
        except BaseException:
            env.close()
            raise
        return env

    def bodies(self) -> list[int]:
        """Ids of all bodies in the world, in creation order."""
        c = self.client
        return [c.getBodyUniqueId(i) for i in range(c.getNumBodies())]

    def margin(self, body: int) -> float:
        """The collision margin (m) by which pybullet grows ``body``'s shapes (module
        docstring): :data:`CONVEX_MARGIN` for convex mesh shapes, 0 for exact ones."""
        return self._margin.get(body, 0.0)

    def distance(self, a: int, b: int, within: float) -> float:
        """True signed distance (m) between bodies ``a`` and ``b`` (negative: penetration
        depth), pybullet's collision margins added back; ``inf`` when farther than ``within``
        (m)."""
        grown = self.margin(a) + self.margin(b)
        points = self.client.getClosestPoints(a, b, float(within))
        d = min((p[8] for p in points), default=float("inf")) + grown
        return d if d <= within else float("inf")

    # ----------------------------------------------------------------- state
    def pose(self, body: int) -> np.ndarray:
        """``T_world_body`` (4x4): the pose of the frame the body's shapes were given in."""
        pos, quat = self.client.getBasePositionAndOrientation(body)
        T_world_com = pose_to_matrix(pos, quat)
        if body in self._T_body_com:
            return T_world_com @ invert_transform(self._T_body_com[body])
        return T_world_com

    def set_pose(self, body: int, T_world_body: np.ndarray) -> None:
        """Teleport a body to ``T_world_body`` (its velocity is zeroed)."""
        T = np.asarray(T_world_body, dtype=float)
        if body in self._T_body_com:
            T = T @ self._T_body_com[body]
        pos, quat = matrix_to_pose(T)
        self.client.resetBasePositionAndOrientation(body, pos.tolist(), quat.tolist())
        self.client.resetBaseVelocity(body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])

    def velocity(self, body: int) -> tuple[np.ndarray, np.ndarray]:
        """Linear (m/s) and angular (rad/s) velocity of a body's base."""
        lin, ang = self.client.getBaseVelocity(body)
        return np.asarray(lin), np.asarray(ang)

    # ----------------------------------------------------------------- physics
    def step(self, n: int = 1) -> None:
        """Advance the physics by n steps of ``config.timestep``."""
        for _ in range(n):
            self.client.stepSimulation()

    def settle(self, max_steps: int = 2400, lin_tol: float = 1e-3, ang_tol: float = 1e-2,
               check_every: int = 24) -> int | None:
        """Step until every dynamic body is at rest; returns the steps taken, None if never.

        At rest: linear speed below ``lin_tol`` (m/s) and angular speed below ``ang_tol``
        (rad/s) for every body with mass, checked every ``check_every`` steps.
        """
        c = self.client
        dynamic = [b for b in self.bodies() if c.getDynamicsInfo(b, -1)[0] > 0]
        steps = 0
        while steps < max_steps:
            self.step(check_every)
            steps += check_every
            if all(self._at_rest(b, lin_tol, ang_tol) for b in dynamic):
                return steps
        return None

    def _at_rest(self, body: int, lin_tol: float, ang_tol: float) -> bool:
        lin, ang = self.velocity(body)
        return bool(np.linalg.norm(lin) < lin_tol and np.linalg.norm(ang) < ang_tol)

    # ----------------------------------------------------------------- rendering
    def render(self, camera: Camera) -> Frame:
        """Render RGB, metric depth and body segmentation from ``camera``."""
        intr = camera.intrinsics
        renderer = (pybullet.ER_TINY_RENDERER if self.renderer == "tiny"
                    else pybullet.ER_BULLET_HARDWARE_OPENGL)
        _, _, rgba, buffer, seg = self.client.getCameraImage(
            intr.width, intr.height,
            viewMatrix=gl_view_matrix(camera.T_world_cam),
            projectionMatrix=gl_projection_matrix(intr, camera.near, camera.far,
                                                 _SAMPLE_OFFSET[self.renderer]),
            renderer=renderer, shadow=0)
        shape = (intr.height, intr.width)
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(*shape, 4)[..., :3].copy()
        depth = depth_buffer_to_metric(np.asarray(buffer, dtype=np.float32).reshape(shape),
                                       camera.near, camera.far)
        seg = np.asarray(seg, dtype=np.int32).reshape(shape)
        depth[seg < 0] = 0.0
        return Frame(rgb=rgb, depth=depth, seg=seg, camera=camera)
