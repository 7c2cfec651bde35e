"""pick2place models: the object model (shell, TSDF, grasps, pick-place conversion) now;
the scene representations, Pick2Place and the baselines as they land.

Modules: ``shell`` (shells and the oracle predictor), ``shell_data`` and ``shell_net`` (the
learned predictor), ``tsdf`` (object TSDF, rotation), ``grasps`` (antipodal sampler),
``conversion`` (R_insert, R_object, placement from a pixel, f_p).
"""
