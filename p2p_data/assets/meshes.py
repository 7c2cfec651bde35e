"""Mesh pipeline: repair or reject, scale, centre, mass and inertia, convex parts, URDF.

A mesh becomes a simulation-ready object in three steps:

1. :func:`prepare_mesh`: merge duplicate vertices, drop degenerate faces, fill holes, fix
   normals; reject (with :class:`MeshError`) anything still not watertight, with non-positive
   volume, or non-finite; scale to metres; move the origin to the centre of mass; mass and
   inertia from the volume and a density.
2. :func:`convex_parts`: the collision geometry: the mesh itself when convex, otherwise a
   coacd convex decomposition, cached on disk by a hash of the mesh's content and the coacd
   settings, so each mesh is decomposed once (``P2P_CACHE_DIR``, default
   ``~/.cache/pick2place``).
3. :func:`write_object`: visual OBJ, one OBJ per convex part and a URDF beside them.
"""

from __future__ import annotations

import hashlib
import os
import types
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from p2p_data.config import require
from p2p_data.errors import UserError

DEFAULT_DENSITY = 600.0  # kg/m^3: between packaging and solid plastic


class MeshError(UserError):
    """A mesh that cannot be made simulation-ready; the message names it and why."""


@dataclass(frozen=True)
class DecompositionConfig:
    """coacd settings: concavity threshold and the most convex parts kept."""

    threshold: float = 0.05
    max_convex_hull: int = 16
    preprocess_resolution: int = 40

    def __post_init__(self) -> None:
        require(0.01 <= self.threshold <= 1.0, f"coacd threshold must be in [0.01, 1], got "
                f"{self.threshold}")
        require(1 <= self.max_convex_hull <= 128, "max_convex_hull must be in [1, 128]")


@dataclass(frozen=True, eq=False)
class PreparedMesh:
    """A watertight mesh in metres with its origin at its centre of mass."""

    name: str
    mesh: trimesh.Trimesh
    mass: float
    """kg"""
    inertia: np.ndarray
    """(3, 3) kg m^2 about the centre of mass, in the mesh frame."""


def default_cache_dir() -> Path:
    return Path(os.environ.get("P2P_CACHE_DIR", Path.home() / ".cache" / "pick2place"))


def repair_mesh(mesh: trimesh.Trimesh, name: str) -> trimesh.Trimesh:
    """A repaired copy of ``mesh``; :class:`MeshError` if it cannot be made watertight."""
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise MeshError(f"{name}: not a triangle mesh with faces (got {type(mesh).__name__})")
    if not np.all(np.isfinite(mesh.vertices)):
        raise MeshError(f"{name}: vertices contain NaN or infinity")
    m = mesh.copy()
    m.merge_vertices()
    m.update_faces(m.nondegenerate_faces())
    m.update_faces(m.unique_faces())
    m.remove_unreferenced_vertices()
    if len(m.faces) < 4:
        raise MeshError(f"{name}: degenerate mesh ({len(m.faces)} faces left after repair)")
    trimesh.repair.fill_holes(m)
    trimesh.repair.fix_normals(m)
    if not m.is_watertight:
        raise MeshError(f"{name}: not watertight after repair (open edges remain); close the "
                        f"mesh or leave it out of the set")
    if not m.volume > 0:
        raise MeshError(f"{name}: non-positive volume {m.volume:.3g} after repair")
    return m


def prepare_mesh(mesh: trimesh.Trimesh, name: str, scale: float = 1.0,
                 density: float = DEFAULT_DENSITY) -> PreparedMesh:
    """Repair, scale (``scale`` converts the mesh's units to metres), centre at the COM."""
    if not (scale > 0 and density > 0):
        raise MeshError(f"{name}: scale and density must be positive, got {scale}, {density}")
    m = repair_mesh(mesh, name)
    if scale != 1.0:
        m.apply_scale(scale)
    extent = float(m.extents.max())
    if not 0.005 <= extent <= 2.0:
        raise MeshError(f"{name}: largest extent {extent:.4g} m is outside [5 mm, 2 m]; wrong "
                        f"units? pass the scale that converts to metres")
    m.apply_translation(-m.center_mass)
    m.density = density
    return PreparedMesh(name=name, mesh=m, mass=float(m.mass), inertia=np.array(m.moment_inertia))


def mesh_hash(mesh: trimesh.Trimesh, salt: str = "") -> str:
    """Content hash of a mesh's vertices and faces (and a salt, e.g. settings)."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    h.update(salt.encode())
    return h.hexdigest()[:24]


def load_coacd() -> types.ModuleType:
    """Import coacd, loading open3d first: once coacd is loaded, ``import open3d`` fails
    with ``ImportError: std::bad_cast`` (pybind11 type clash), the other order works."""
    import open3d  # noqa: F401

    # isort: split
    import coacd

    return coacd


def _decompose(mesh: trimesh.Trimesh, cfg: DecompositionConfig) -> list[trimesh.Trimesh]:
    coacd = load_coacd()
    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(mesh.vertices, mesh.faces), threshold=cfg.threshold,
                            max_convex_hull=cfg.max_convex_hull,
                            preprocess_resolution=cfg.preprocess_resolution, seed=0)
    return [trimesh.Trimesh(v, f) for v, f in parts]


def convex_parts(mesh: trimesh.Trimesh, cfg: DecompositionConfig | None = None,
                 cache_dir: Path | None = None) -> tuple[list[Path], bool]:
    """OBJ files of the convex collision parts of ``mesh``, and whether they came from cache.

    A convex mesh is its own single part. Otherwise coacd decomposes it once; the parts are
    stored under ``cache_dir/coacd/<hash>/`` and served from there on every later call.
    """
    cfg = cfg or DecompositionConfig()
    folder = Path(cache_dir or default_cache_dir()) / "coacd" / mesh_hash(mesh, repr(cfg))
    done = folder / "DONE"
    if done.is_file():
        return sorted(folder.glob("part_*.obj")), True
    parts = [mesh] if mesh.is_convex else _decompose(mesh, cfg)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, part in enumerate(parts):
        path = folder / f"part_{i:03d}.obj"
        tmp = path.with_suffix(".tmp")
        tmp.write_text(trimesh.exchange.obj.export_obj(part, include_normals=False,
                                                       include_texture=False))
        tmp.replace(path)
        paths.append(path)
    done.write_text(f"{len(paths)}\n")  # written last: a crash leaves no half cache entry
    return paths, False


def _urdf(name: str, mass: float, inertia: np.ndarray, visual: str, collisions: list[str]
          ) -> str:
    i = inertia
    cols = "\n".join(f'    <collision><geometry><mesh filename="{c}"/></geometry></collision>'
                     for c in collisions)
    return f"""<?xml version="1.0"?>
<robot name="{name}">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="{mass:.9g}"/>
      <inertia ixx="{i[0, 0]:.9g}" ixy="{i[0, 1]:.9g}" ixz="{i[0, 2]:.9g}"
               iyy="{i[1, 1]:.9g}" iyz="{i[1, 2]:.9g}" izz="{i[2, 2]:.9g}"/>
    </inertial>
    <visual><geometry><mesh filename="{visual}"/></geometry></visual>
{cols}
  </link>
</robot>
"""


def write_object(prepared: PreparedMesh, parts: list[Path], out_dir: Path) -> Path:
    """Write ``visual.obj``, ``collision_NNN.obj`` and ``model.urdf`` into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "visual.obj").write_text(trimesh.exchange.obj.export_obj(
        prepared.mesh, include_texture=False))
    names = []
    for i, part in enumerate(parts):
        name = f"collision_{i:03d}.obj"
        (out_dir / name).write_bytes(Path(part).read_bytes())
        names.append(name)
    urdf = out_dir / "model.urdf"
    safe = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in prepared.name)
    urdf.write_text(_urdf(safe, prepared.mass, prepared.inertia, "visual.obj", names))
    return urdf
