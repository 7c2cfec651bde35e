"""Pick2Place: the affordance model, its candidates, labels, policy and training.

``conversion`` (R_insert, R_object, placement from a pixel), ``affordance`` (object-kernel
cross-correlation over perspective views), ``candidates`` (grasps, TSDF and views of an
episode), ``policy`` (ranking every placement), ``labels`` (demo and attempt labels),
``training`` (behaviour cloning and trial and error) and ``data_parallel`` (torchrun DDP).
"""
