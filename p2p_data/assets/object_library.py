"""Objects of the named sets, made simulation-ready once and added to envs on demand.

An :class:`ObjectLibrary` turns ``(set, name)`` into a prepared mesh (metres, origin at the
centre of mass, which is also the body frame) and a URDF on disk, under
``<cache>/objects/<collision>/<mesh hash>/``, written once and reused by every later run.
Collision geometry is either the mesh's convex hull (``"hull"``, the default: a few
milliseconds per object, and conservative for collision checks since it contains the mesh)
or a coacd decomposition (``"coacd"``: concave objects behave correctly, about 13 s per
synthetic object the first time, then cached; see :mod:`p2p_data.assets.meshes`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import trimesh

from p2p_data.assets.meshes import (
    DecompositionConfig,
    PreparedMesh,
    convex_parts,
    default_cache_dir,
    mesh_hash,
    prepare_mesh,
    write_object,
)
from p2p_data.assets.object_sets import load_object
from p2p_data.sim.world import SimEnv

Collision = Literal["hull", "coacd"]


@dataclass(frozen=True, eq=False)
class LibraryObject:
    """A prepared object: ``set_name/name``, its mesh (body frame, m) and URDF path."""

    set_name: str
    name: str
    prepared: PreparedMesh
    urdf: Path

    @property
    def mesh(self) -> trimesh.Trimesh:
        return self.prepared.mesh

    @property
    def key(self) -> str:
        return f"{self.set_name}/{self.name}"


_PREPARED: dict[tuple[str, ...], LibraryObject] = {}
"""Prepared objects of every library in this process, by its settings and the object: an
evaluation makes a library per run, and preparing an object (its mesh made and centred)
took 70 ms a time, a tenth of the Table II smoke run."""


class ObjectLibrary:
    """Prepared objects by ``(set, name)``, memoised in this process (:data:`_PREPARED`) and
    cached on disk."""

    def __init__(self, collision: Collision = "hull", cache_dir: Path | None = None,
                 decomposition: DecompositionConfig | None = None,
                 ycb_root: Path | str | None = None) -> None:
        """``ycb_root``: the YCB folder that ``ycb`` objects are read from."""
        if collision not in ("hull", "coacd"):
            raise ValueError(f"collision must be 'hull' or 'coacd', got {collision!r}")
        self.collision = collision
        self.cache_dir = Path(cache_dir or default_cache_dir())
        self.decomposition = decomposition or DecompositionConfig()
        self.ycb_root = Path(ycb_root) if ycb_root else None
        self._objects: dict[tuple[str, str], LibraryObject] = {}

    def get(self, set_name: str, name: str) -> LibraryObject:
        """The prepared object (made on first use; shared with every library of the same
        settings in this process, :data:`_PREPARED`)."""
        key = (set_name, name)
        if key not in self._objects:
            shared = (self.collision, str(self.cache_dir), repr(self.decomposition),
                      str(self.ycb_root), set_name, name)
            if shared not in _PREPARED:
                _PREPARED[shared] = self._make(set_name, name)
            self._objects[key] = _PREPARED[shared]
        return self._objects[key]

    def _make(self, set_name: str, name: str) -> LibraryObject:
        mesh, scale = load_object(set_name, name, self.ycb_root)
        prepared = prepare_mesh(mesh, f"{set_name}/{name}", scale)
        folder = (self.cache_dir / "objects" / self.collision
                  / mesh_hash(prepared.mesh, repr(self.decomposition)))
        urdf = folder / "model.urdf"
        if not (folder / "DONE").is_file():
            folder.mkdir(parents=True, exist_ok=True)
            if self.collision == "hull":
                hull = folder / "hull.obj"
                hull.write_text(trimesh.exchange.obj.export_obj(
                    prepared.mesh.convex_hull, include_normals=False, include_texture=False))
                parts = [hull]
            else:
                parts, _ = convex_parts(prepared.mesh, self.decomposition, self.cache_dir)
            write_object(prepared, parts, folder)
            (folder / "DONE").write_text("ok\n")
        return LibraryObject(set_name, name, prepared, urdf)

    def add(self, env: SimEnv, obj: LibraryObject, T_world_body: np.ndarray,
            rgba: tuple[float, float, float, float] = (0.8, 0.8, 0.8, 1.0),
            friction: float = 0.5) -> int:
        """Add ``obj`` as a dynamic body at ``T_world_body``; returns its id."""
        body = env.load_urdf(obj.urdf, T_world_body, friction=friction)
        env.set_rgba(body, rgba)
        return body
