"""Object kernel and scene share one scale: a view pixel spans one TSDF voxel at the view
target, and a checkpoint refuses candidates of another size."""

from types import SimpleNamespace

import numpy as np
import pytest

from p2p_bench.methods.rollout import check_model_fits
from p2p_data.camera import Intrinsics
from p2p_data.errors import UserError
from p2p_data.tasks import get_task
from p2p_models.pick2place.affordance import AffordanceConfig, AffordanceModel
from p2p_models.pick2place.candidates import CandidateConfig
from p2p_models.scene.views import view_pose


@pytest.mark.parametrize("task", ["block-insertion", "shelf"])
def test_a_pixel_spans_one_voxel_at_the_view_target(task):
    cfg = CandidateConfig.for_task(task)
    res, voxel = get_task(task).object_volume
    assert (cfg.tsdf.resolution, cfg.tsdf.voxel_size) == (res, voxel)
    intr = Intrinsics.from_fov(160, 120, 60.0)
    target, d = np.array([0.5, 0.0, 0.1]), np.array([0.0, 0.6, -0.8])
    T = view_pose(target, d, cfg.distance(intr))
    # two points one voxel apart across the view at the target project one pixel apart
    x = T[:3, 0]
    pts = np.stack([target, target + voxel * x])
    cam = (pts - T[:3, 3]) @ T[:3, :3]
    u = intr.fx * cam[:, 0] / cam[:, 2] + intr.cx
    assert u[1] - u[0] == pytest.approx(1.0, abs=1e-9)


def test_block_insertion_voxels_are_finer_than_its_slot_clearance_needs():
    assert get_task("block-insertion").object_volume == (48, 0.004)
    assert CandidateConfig.for_task("block-insertion", view_distance=0.5).distance(
        Intrinsics.from_fov(160, 120, 60.0)) == 0.5  # a stated distance wins


def _candidates(r, fy):
    return SimpleNamespace(tsdf=SimpleNamespace(values=np.zeros((r, r, r))),
                           intrinsics=SimpleNamespace(fy=fy))


def test_a_checkpoint_refuses_candidates_of_another_size_in_one_line():
    model = AffordanceModel(AffordanceConfig(tsdf_resolution=32, focal_px=103.923))
    check_model_fits(model, _candidates(32, 103.923))  # fits: no error
    with pytest.raises(UserError, match="takes 32\\^3 object volumes; this task's "
                                        "candidates are 48\\^3: retrain"):
        check_model_fits(model, _candidates(48, 103.923))
    with pytest.raises(UserError, match=r"focal length 103\.92 px; these captures give "
                                        r"207\.85 px"):
        check_model_fits(model, _candidates(32, 207.846))
    check_model_fits(AffordanceModel(AffordanceConfig(tsdf_resolution=32)),
                     _candidates(32, 207.846))  # a depth-only model takes any focal length


def test_training_builds_its_model_for_the_task_s_volumes_and_views():
    from p2p_bench.methods.pick2place import TrainRunConfig

    cfg = TrainRunConfig(task="block-insertion", data=("store",))
    m = cfg.model_config()
    assert m.tsdf_resolution == 48
    assert m.focal_px == pytest.approx(60.0 / np.tan(np.radians(30.0)))  # 120 px, 60 deg
    assert m.object_stride == 2 and not m.subpixel  # new models; the defaults: old ones
    assert AffordanceConfig().object_stride == 1
    assert TrainRunConfig(task="shelf", data=("s",), normals=False).model_config().focal_px == 0
