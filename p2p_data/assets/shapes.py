"""Synthetic shapes (the training family): random primitives and unions of two or three.

Every shape is a watertight trimesh in metres, centred on its bounding box (the mesh pipeline
moves the origin to the centre of mass), sized for a two-finger gripper with an 85 mm
opening: its thinnest oriented-bounding-box extent is at most ``GRASP_WIDTH`` (80 mm, leaving
5 mm of opening), its largest at most 0.20 m, its smallest at least 15 mm.

Randomizations (``synthetic_shape``, from an explicit Generator, in this order)
    * parts: 1 (probability 0.5), 2 (0.3) or 3 (0.2) primitives;
    * each primitive's kind, equally likely: box (half extents U[0.01, 0.05] m each),
      cylinder (radius U[0.01, 0.035] m, height U[0.03, 0.15] m), cone (radius U[0.015,
      0.04] m, height U[0.04, 0.12] m), ellipsoid (semi-axes U[0.012, 0.05] m each),
      superquadric (semi-axes U[0.012, 0.05] m, exponents e1, e2 U[0.2, 1.6]);
    * parts after the first: a uniform random rotation, and a centre uniform in a box of
      half size 0.6 x the first part's half extents, so parts always overlap;
    * a shape outside the size limits above, or whose union falls apart, is redrawn from the
      same Generator (deterministic), at most 50 times.
"""

from __future__ import annotations

import numpy as np
import trimesh

from p2p_data.geometry import make_transform, random_rotation

GRIPPER_OPENING = 0.085
GRASP_WIDTH = 0.080
MAX_EXTENT = 0.20
MIN_EXTENT = 0.015
PRIMITIVES = ("box", "cylinder", "cone", "ellipsoid", "superquadric")


def superquadric(a: float, b: float, c: float, e1: float, e2: float,
                 subdivisions: int = 4) -> trimesh.Trimesh:
    """Superellipsoid with semi-axes (a, b, c) m and exponents e1 (vertical), e2 (horizontal).

    Built by moving each vertex of an icosphere radially onto the implicit surface
    ``(|x/a|^(2/e2) + |y/b|^(2/e2))^(e2/e1) + |z/c|^(2/e1) = 1`` (which is star-shaped about
    its centre), so the mesh stays watertight.
    """
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions)
    d = sphere.vertices
    with np.errstate(divide="ignore"):
        f = ((np.abs(d[:, 0] / a) ** (2 / e2) + np.abs(d[:, 1] / b) ** (2 / e2)) ** (e2 / e1)
             + np.abs(d[:, 2] / c) ** (2 / e1))
    r = f ** (-e1 / 2)
    return trimesh.Trimesh(d * r[:, None], sphere.faces, process=True)


def primitive(kind: str, rng: np.random.Generator) -> trimesh.Trimesh:
    """One random primitive of ``kind`` centred at the origin (ranges: module docstring)."""
    if kind == "box":
        return trimesh.creation.box(extents=2 * rng.uniform(0.01, 0.05, size=3))
    if kind == "cylinder":
        return trimesh.creation.cylinder(radius=rng.uniform(0.01, 0.035),
                                         height=rng.uniform(0.03, 0.15), sections=48)
    if kind == "cone":
        r, h = rng.uniform(0.015, 0.04), rng.uniform(0.04, 0.12)
        cone = trimesh.creation.cone(radius=r, height=h, sections=48)
        cone.apply_translation([0, 0, -h / 2])
        return cone
    if kind == "ellipsoid":
        sphere = trimesh.creation.icosphere(subdivisions=3)
        sphere.apply_scale(rng.uniform(0.012, 0.05, size=3))
        return sphere
    if kind == "superquadric":
        a, b, c = rng.uniform(0.012, 0.05, size=3)
        e1, e2 = rng.uniform(0.2, 1.6, size=2)
        return superquadric(a, b, c, e1, e2)
    raise ValueError(f"unknown primitive {kind!r}; choose from {PRIMITIVES}")


def fits_gripper(mesh: trimesh.Trimesh, max_extent: float = MAX_EXTENT) -> bool:
    """Within the size limits: thinnest OBB extent in [MIN_EXTENT, GRASP_WIDTH], largest
    at most ``max_extent`` (m)."""
    extents = np.sort(mesh.bounding_box_oriented.primitive.extents)
    return bool(MIN_EXTENT <= extents[0] <= GRASP_WIDTH and extents[-1] <= max_extent)


def _draw(rng: np.random.Generator) -> trimesh.Trimesh:
    n_parts = int(rng.choice([1, 2, 3], p=[0.5, 0.3, 0.2]))
    first = primitive(PRIMITIVES[int(rng.integers(len(PRIMITIVES)))], rng)
    parts = [first]
    half = first.extents / 2
    for _ in range(n_parts - 1):
        part = primitive(PRIMITIVES[int(rng.integers(len(PRIMITIVES)))], rng)
        part.apply_transform(make_transform(random_rotation(rng),
                                            rng.uniform(-0.6 * half, 0.6 * half)))
        parts.append(part)
    if len(parts) == 1:
        return first
    return trimesh.boolean.union(parts, engine="manifold")


def synthetic_shape(rng: np.random.Generator, max_tries: int = 50) -> trimesh.Trimesh:
    """A random watertight training shape that fits the gripper (see the module docstring)."""
    for _ in range(max_tries):
        mesh = _draw(rng)
        if mesh.is_watertight and mesh.body_count == 1 and mesh.volume > 0 and fits_gripper(mesh):
            mesh.apply_translation(-mesh.bounds.mean(axis=0))
            return mesh
    raise RuntimeError(f"no valid synthetic shape in {max_tries} draws; the ranges are broken")
