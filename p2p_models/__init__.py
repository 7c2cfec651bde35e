"""pick2place models: the object model, scene representations, Pick2Place and the baselines.

Subpackages: ``object`` (shells, TSDF, grasps), ``scene`` (scene representations and
insertion views), ``pick2place`` (the affordance model, candidates, labels, policy,
training) and ``baselines`` (GT-State MLP, TransporterNet-SE(3)); ``checkpoints`` reads and
writes every model's checkpoint. Data flows one way: ``p2p_data`` -> ``p2p_models`` ->
``p2p_bench``.
"""
