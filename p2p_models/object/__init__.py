"""The object model: shells from one depth view, the object TSDF, grasps, pick-place conversion.

``shell`` (shells and the oracle predictor), ``shell_data`` and ``shell_net`` (the learned
UNet predictor), ``predictors`` (the predictors by name), ``tsdf`` (object TSDF and its
rotation), ``grasps`` (antipodal parallel-jaw grasps on a shell) and ``conversion``
(R_insert, R_object, placement from a pixel, f_p back to the pick).
"""

from p2p_models.object.grasps import Grasp, GraspConfig, sample_grasps
from p2p_models.object.predictors import shell_factory
from p2p_models.object.shell import OracleShell, Shell, ShellPredictor, reconstruct
from p2p_models.object.tsdf import ObjectTSDF, TSDFConfig, rotate_tsdf, shell_tsdf

__all__ = ["Grasp", "GraspConfig", "ObjectTSDF", "OracleShell", "Shell", "ShellPredictor",
           "TSDFConfig", "reconstruct", "rotate_tsdf", "sample_grasps", "shell_factory",
           "shell_tsdf"]
