"""The object model: shells from one depth view, the object TSDF, grasps on the shell.

``shell`` (shells and the oracle predictor), ``shell_data`` and ``shell_net`` (the learned
UNet predictor), ``tsdf`` (object TSDF and its rotation) and ``grasps`` (antipodal
parallel-jaw grasps on a shell).
"""
