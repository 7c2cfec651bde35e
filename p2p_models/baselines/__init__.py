"""The paper's baselines: GT-State MLP and TransporterNet-SE(3).

``gt_state`` (ground-truth poses to an action, MDN head), ``heightmap`` (top-down heightmaps
fused from the captures), ``transporter`` (the networks), ``transporter_labels`` (its action
space), ``transporter_policy`` (acting) and ``transporter_training``.
"""
