"""Scene representations fitted to the captures, rendering depth along any direction.

``representation`` (the interface, the oracle and the TSDF backend), ``nerf`` (a
depth-supervised NeRF) and ``views`` (insertion directions and the views along them).
"""

from p2p_models.scene.representation import OracleScene, SceneRepresentation, TSDFScene
from p2p_models.scene.views import insertion_directions, view_pose

__all__ = ["OracleScene", "SceneRepresentation", "TSDFScene", "insertion_directions",
           "view_pose"]
