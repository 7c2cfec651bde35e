"""The paper's baselines: GT-State MLP and TransporterNet-SE(3).

``gt_state`` (ground-truth poses to an action, MDN head), ``heightmap`` (top-down heightmaps
fused from the captures), ``transporter`` (the networks), ``transporter_labels`` (its action
space), ``transporter_policy`` (acting) and ``transporter_training``.
"""

from p2p_models.baselines.gt_state import GTStateConfig, GTStateMLP, fit_gt_state
from p2p_models.baselines.heightmap import HeightmapConfig, fuse
from p2p_models.baselines.transporter import TransporterConfig, TransporterSE3

__all__ = ["GTStateConfig", "GTStateMLP", "HeightmapConfig", "TransporterConfig",
           "TransporterSE3", "fit_gt_state", "fuse"]
