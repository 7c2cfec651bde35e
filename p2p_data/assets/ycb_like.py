"""YCB-like objects (the test family): procedural models of 15 YCB categories.

Each category is built from primitives at the YCB object's nominal size (m, from the YCB
object set's published dimensions, rounded), then every length is scaled by its own factor
U[0.9, 1.1] (one factor per named dimension, from an explicit Generator), so no two draws
are the same object. All are watertight, in metres, centred on their bounding box, and fit
the 85 mm gripper (thinnest oriented extent <= 80 mm, largest <= ``MAX_EXTENT`` = 0.30 m).

Categories (nominal size):
    cracker_box 0.16 x 0.06 x 0.21 box; sugar_box 0.09 x 0.04 x 0.175 box;
    tomato_soup_can r 0.034, h 0.10 cylinder; tuna_fish_can r 0.043, h 0.033;
    pudding_box 0.11 x 0.089 x 0.035; gelatin_box 0.085 x 0.073 x 0.028;
    foam_brick 0.05 x 0.075 x 0.05; potted_meat_can 0.10 x 0.058 x 0.083 rounded box;
    mustard_bottle 0.095 x 0.058 x 0.16 rounded body with a 0.03 m cap;
    bleach_cleanser 0.098 x 0.067 x 0.22 rounded body with a cap;
    mug r 0.036, h 0.08 hollow cylinder (6 mm walls) with a handle (a little slimmer than
    YCB's 8 cm mug, so that its body fits the 85 mm opening);
    bowl r 0.08, h 0.055 spherical cap shell (5 mm walls);
    banana 0.18 long, 0.036 thick, bent along an arc;
    large_clamp_like: a C of three 0.03 m thick bars with a cylindrical handle;
    power_drill_like: a 0.16 m barrel, a 0.11 m handle and a battery block.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import trimesh

from p2p_data.assets.shapes import fits_gripper, superquadric
from p2p_data.geometry import euler_to_matrix, make_transform

MAX_EXTENT = 0.30


def _box(x: float, y: float, z: float, at: tuple[float, float, float] = (0, 0, 0)
         ) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=[x, y, z], transform=make_transform(translation=at))


def _cyl(r: float, h: float, at: tuple[float, float, float] = (0, 0, 0),
         euler: tuple[float, float, float] = (0, 0, 0)) -> trimesh.Trimesh:
    return trimesh.creation.cylinder(radius=r, height=h, sections=48,
                                     transform=make_transform(euler_to_matrix(euler), at))


def _union(*parts: trimesh.Trimesh) -> trimesh.Trimesh:
    return trimesh.boolean.union(list(parts), engine="manifold")


def _minus(a: trimesh.Trimesh, b: trimesh.Trimesh) -> trimesh.Trimesh:
    return trimesh.boolean.difference([a, b], engine="manifold")


def _bottle(w: float, d: float, h: float, cap_r: float, cap_h: float) -> trimesh.Trimesh:
    body = superquadric(w / 2, d / 2, h / 2, 0.3, 0.6)
    return _union(body, _cyl(cap_r, cap_h, at=(0, 0, h / 2 + cap_h / 2 - 0.004)))


def _mug(r: float, h: float) -> trimesh.Trimesh:
    wall = 0.006
    cup = _minus(_cyl(r, h), _cyl(r - wall, h, at=(0, 0, wall)))
    t, reach, span = 0.012, 0.03, 0.6 * h
    handle = _union(_box(reach, t, t, at=(r + reach / 2 - 0.004, 0, span / 2)),
                    _box(reach, t, t, at=(r + reach / 2 - 0.004, 0, -span / 2)),
                    _box(t, t, span + t, at=(r + reach - t / 2 - 0.004, 0, 0)))
    return _union(cup, handle)


def _bowl(r: float, h: float) -> trimesh.Trimesh:
    wall = 0.005
    outer = trimesh.creation.icosphere(subdivisions=4, radius=r)
    inner = trimesh.creation.icosphere(subdivisions=4, radius=r - wall)
    keep = _box(2.2 * r, 2.2 * r, h, at=(0, 0, -r + h / 2))
    return _minus(trimesh.boolean.intersection([outer, keep], engine="manifold"), inner)


def _banana(length: float, thick: float) -> trimesh.Trimesh:
    body = trimesh.creation.icosphere(subdivisions=4)
    body.apply_scale([length / 2, thick / 2, thick / 2 * 0.9])
    v = body.vertices.copy()
    v[:, 1] += 1.6 * (v[:, 0] / length) ** 2 * length * 0.35  # bend along an arc
    return trimesh.Trimesh(v, body.faces)


def _clamp(size: float) -> trimesh.Trimesh:
    t = 0.03
    bar = _box(t, 0.02, size, at=(0, 0, 0))
    jaw_top = _box(0.6 * size, 0.02, t, at=(0.3 * size - t / 2, 0, size / 2 - t / 2))
    jaw_bottom = _box(0.6 * size, 0.02, t, at=(0.3 * size - t / 2, 0, -size / 2 + t / 2))
    handle = _cyl(0.012, 0.5 * size, at=(-0.25 * size, 0, 0), euler=(0, np.pi / 2, 0))
    return _union(bar, jaw_top, jaw_bottom, handle)


def _drill(barrel: float, handle: float) -> trimesh.Trimesh:
    body = _cyl(0.028, barrel, euler=(0, np.pi / 2, 0))
    grip = _box(0.035, 0.045, handle, at=(-0.02, 0, -handle / 2))
    battery = _box(0.08, 0.06, 0.04, at=(-0.01, 0, -handle - 0.015))
    chuck = _cyl(0.012, 0.03, at=(barrel / 2 + 0.01, 0, 0), euler=(0, np.pi / 2, 0))
    return _union(body, grip, battery, chuck)


Builder = Callable[[Callable[[float], float]], trimesh.Trimesh]

CATEGORIES: dict[str, Builder] = {
    "cracker_box": lambda s: _box(s(0.16), s(0.06), s(0.21)),
    "sugar_box": lambda s: _box(s(0.09), s(0.04), s(0.175)),
    "tomato_soup_can": lambda s: _cyl(s(0.034), s(0.10)),
    "tuna_fish_can": lambda s: _cyl(s(0.043), s(0.033)),
    "pudding_box": lambda s: _box(s(0.11), s(0.089), s(0.035)),
    "gelatin_box": lambda s: _box(s(0.085), s(0.073), s(0.028)),
    "foam_brick": lambda s: _box(s(0.05), s(0.075), s(0.05)),
    "potted_meat_can": lambda s: superquadric(s(0.05), s(0.029), s(0.0415), 0.2, 0.3),
    "mustard_bottle": lambda s: _bottle(s(0.095), s(0.058), s(0.16), s(0.013), s(0.03)),
    "bleach_cleanser": lambda s: _bottle(s(0.098), s(0.067), s(0.22), s(0.016), s(0.035)),
    "mug": lambda s: _mug(s(0.036), s(0.08)),
    "bowl": lambda s: _bowl(s(0.08), s(0.055)),
    "banana": lambda s: _banana(s(0.18), s(0.036)),
    "large_clamp_like": lambda s: _clamp(s(0.12)),
    "power_drill_like": lambda s: _drill(s(0.16), s(0.11)),
}


def ycb_like(category: str, rng: np.random.Generator) -> trimesh.Trimesh:
    """A random draw of ``category`` (see ``CATEGORIES``), watertight, centred, in metres."""
    if category not in CATEGORIES:
        raise ValueError(f"unknown YCB-like category {category!r}; choose from "
                         f"{', '.join(CATEGORIES)}")

    def scaled(nominal: float) -> float:
        return nominal * float(rng.uniform(0.9, 1.1))

    mesh = CATEGORIES[category](scaled)
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    if not (mesh.is_watertight and fits_gripper(mesh, MAX_EXTENT)):
        raise RuntimeError(f"{category}: the builder made an invalid mesh; this is a bug")
    return mesh
