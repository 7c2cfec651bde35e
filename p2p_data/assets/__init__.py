"""Assets: meshes made simulation-ready, the object sets, and the procedural task bodies.

``meshes`` (repair, scale, mass, convex parts, URDF), ``shapes`` (synthetic training shapes),
``ycb_like`` (procedural YCB categories), ``object_sets`` (named sets, splits, real-mesh
loaders), ``object_library`` (prepared objects added to worlds on demand), ``lblock``
(Ravens' L-block and its fixture) and ``shelf`` (procedural shelves).
"""

from p2p_data.assets.object_library import LibraryObject, ObjectLibrary
from p2p_data.assets.object_sets import SETS, load_object, object_names

__all__ = ["SETS", "LibraryObject", "ObjectLibrary", "load_object", "object_names"]
