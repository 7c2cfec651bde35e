"""Named object sets with deterministic, disjoint train/test splits, and real mesh loaders.

Sets
    ``synthetic``     procedural training shapes (:mod:`p2p_data.assets.shapes`), item i named
                      ``synthetic-NNNNNN``; unbounded.
    ``ycb-like``      procedural YCB categories (:mod:`p2p_data.assets.ycb_like`), item
                      ``<category>-NNN`` is variant NNN of that category; unbounded.
    ``ycb``           a YCB folder on disk in its standard layout (``root`` required), with
                      the official names (``003_cracker_box``, ``065-a_cups``): a test-only
                      set, as in the paper (train on synthetic shapes, test on YCB).
    ``random-urdfs``  the 1000 objects shipped in pybullet_data's ``random_urdfs``.

Splits: an item is ``test`` when the first byte of SHA-256("<set>/<name>") is below 52 (about
20 %), else ``train``: fixed forever, independent of how many items are listed, and never both.
Every ``ycb`` item is ``test``.
Procedural items are drawn from a Generator seeded by SHA-256 of "<set>/<name>", so an item is
the same mesh on every machine.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

import numpy as np
import pybullet_data
import trimesh

from p2p_data.assets.shapes import synthetic_shape
from p2p_data.assets.ycb_like import CATEGORIES, ycb_like
from p2p_data.errors import UserError

SETS = ("synthetic", "ycb-like", "ycb", "random-urdfs")
YCB_LAYOUT = ("<root>/<NNN>[-<letter>]_<name>/google_16k/textured.obj (or "
              "<NNN>[-<letter>]_<name>/tsdf/textured.obj)")
_YCB_DIR = re.compile(r"^\d{3}(-[a-z])?_[A-Za-z0-9_\-]+$")
_YCB_MESHES = ("google_16k/textured.obj", "tsdf/textured.obj")
TEST_ONLY = ("ycb",)
"""Sets whose every item is a test item."""
RANDOM_URDF_SCALE = 0.015  # the scale their URDFs apply to the OBJ files


def _digest(set_name: str, name: str) -> bytes:
    return hashlib.sha256(f"{set_name}/{name}".encode()).digest()


def split_of(set_name: str, name: str) -> str:
    """``train`` or ``test`` for an item; fixed by its name alone (``ycb``: always test)."""
    if set_name in TEST_ONLY:
        return "test"
    return "test" if _digest(set_name, name)[0] < 52 else "train"


def _item_rng(set_name: str, name: str) -> np.random.Generator:
    return np.random.default_rng(int.from_bytes(_digest(set_name, name)[:8], "little"))


def ycb_scan(root: Path) -> tuple[dict[str, Path], dict[str, str]]:
    """Every object of a YCB folder: mesh file by folder name (``003_cracker_box``,
    ``065-a_cups``), and every other folder with why it was skipped."""
    root = Path(root)
    if not root.is_dir():
        raise UserError(f"YCB folder {root} does not exist; expected layout: {YCB_LAYOUT}")
    found, skipped = {}, {}
    for sub in sorted(p for p in root.iterdir() if p.is_dir()):
        if not _YCB_DIR.match(sub.name):
            skipped[sub.name] = "not a YCB object name (NNN_name or NNN-x_name)"
            continue
        mesh = next((sub / rel for rel in _YCB_MESHES if (sub / rel).is_file()), None)
        if mesh is None:
            skipped[sub.name] = f"no mesh ({' or '.join(_YCB_MESHES)})"
        else:
            found[sub.name] = mesh
    return found, skipped


def ycb_meshes(root: Path) -> dict[str, Path]:
    """Mesh file of every object in a YCB folder, by folder name (:func:`ycb_scan`)."""
    found, _ = ycb_scan(root)
    if not found:
        raise UserError(f"{root} holds no YCB objects in the expected layout: {YCB_LAYOUT}")
    return found


def random_urdf_meshes() -> dict[str, Path]:
    """OBJ file of each of pybullet_data's ``random_urdfs``, by its three-digit name."""
    base = Path(pybullet_data.getDataPath()) / "random_urdfs"
    if not base.is_dir():
        raise UserError(f"pybullet_data has no random_urdfs folder at {base}; reinstall pybullet")
    return {p.name: p / f"{p.name}.obj" for p in sorted(base.iterdir())
            if (p / f"{p.name}.obj").is_file()}


def object_names(set_name: str, split: str, n: int | None = None, root: Path | None = None
                 ) -> list[str]:
    """The first ``n`` item names of ``set_name`` in ``split`` (all, for finite sets)."""
    if set_name not in SETS:
        raise UserError(f"unknown object set {set_name!r}; choose from {', '.join(SETS)}")
    if split not in ("train", "test"):
        raise UserError(f"split must be train or test, got {split!r}")
    if set_name in TEST_ONLY and split != "test":
        raise UserError(f"{set_name} is a test-only set (the paper trains on synthetic shapes "
                        f"and tests on YCB); use it as the test set")
    if set_name in ("ycb", "random-urdfs"):
        if set_name == "ycb" and root is None:
            raise UserError("the ycb set needs its folder: give --ycb-root DIR "
                            f"({YCB_LAYOUT})")
        pool = list(ycb_meshes(root) if set_name == "ycb" else random_urdf_meshes())
        names = [x for x in pool if split_of(set_name, x) == split]
        return names[:n] if n is not None else names
    if n is None:
        raise UserError(f"{set_name} is unbounded: say how many items (n)")
    names, i = [], 0
    cats = list(CATEGORIES)
    while len(names) < n:
        name = (f"synthetic-{i:06d}" if set_name == "synthetic"
                else f"{cats[i % len(cats)]}-{i // len(cats):03d}")
        if split_of(set_name, name) == split:
            names.append(name)
        i += 1
    return names


def load_object(set_name: str, name: str, root: Path | None = None) -> tuple[trimesh.Trimesh,
                                                                               float]:
    """An item's raw mesh and the scale that converts it to metres."""
    if set_name == "synthetic":
        return synthetic_shape(_item_rng(set_name, name)), 1.0
    if set_name == "ycb-like":
        category = name.rsplit("-", 1)[0]
        return ycb_like(category, _item_rng(set_name, name)), 1.0
    if set_name == "ycb" and root is None:
        raise UserError(f"ycb object {name!r} needs the YCB folder (--ycb-root DIR)")
    table = ycb_meshes(root) if set_name == "ycb" else random_urdf_meshes()
    if name not in table:
        raise UserError(f"{set_name} has no object named {name!r}")
    mesh = trimesh.load(table[name], force="mesh")
    return mesh, (1.0 if set_name == "ycb" else RANDOM_URDF_SCALE)
