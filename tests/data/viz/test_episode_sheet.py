"""``p2p-data show``: projected boxes land where the pinhole model says, PNGs at their size,
bad input is a one-line error."""

import matplotlib.image as mpimg
import numpy as np
import pytest
from helpers import SMALL

from p2p_data.camera import Intrinsics
from p2p_data.cli.data import main as data_main
from p2p_data.cli.gen import main as gen_main
from p2p_data.geometry import OrientedBox, make_transform
from p2p_data.store.episodes import open_store, read_arrays
from p2p_data.viz.episode_sheet import (
    DPI,
    central_view,
    placed_boxes,
    project_box,
    target_box,
)


def test_a_box_on_the_optical_axis_projects_to_known_pixels():
    intr = Intrinsics(160, 120, 100.0, 100.0, 79.5, 59.5)
    box = OrientedBox(make_transform(translation=(0.0, 0.0, 1.0)), np.array([0.1, 0.05, 0.1]))
    uv = project_box(box, intr, np.eye(4))  # camera at the origin looking along +z
    # corner (-x, -y, -z) = (-0.1, -0.05, 0.9): u = cx - fx 0.1 / 0.9, v = cy - fy 0.05 / 0.9
    assert uv[0] == pytest.approx((79.5 - 100 * 0.1 / 0.9, 59.5 - 100 * 0.05 / 0.9))
    assert uv[7] == pytest.approx((79.5 + 100 * 0.1 / 1.1, 59.5 + 100 * 0.05 / 1.1))
    assert central_view(box, intr, np.stack([make_transform(translation=(0.5, 0, 0)),
                                             np.eye(4)])) == 1


def _pinhole(points, K, T_world_cam):
    """Independent projection: K (R^T (p - t)) / z."""
    R, t = T_world_cam[:3, :3], T_world_cam[:3, 3]
    cam = (points - t) @ R
    return (cam @ K.T)[:, :2] / cam[:, 2:3]


@pytest.mark.parametrize("task", ["block-insertion", "shelf"])
def test_stored_target_and_placements_project_through_the_stored_cameras(task, tmp_path):
    out = tmp_path / task
    extra = ["--attempts", "2"] if task == "shelf" else []
    assert gen_main(["--task", task, "--n", "1", "--out", str(out), "--workers", "1",
                     "--no-progress", *extra]) == 0
    store = open_store(out, mode="r")
    a = read_arrays(store, 0)
    box = target_box(a, task)
    if task == "shelf":
        assert np.allclose(box.T_world_box, a["target/T_world_region"])
    cap = store.attrs["task_config"]["capture"]
    intr = Intrinsics.from_fov(cap["width"], cap["height"], cap["fov_y_deg"])
    v = central_view(box, intr, a["captures/T_world_cam"])
    T = a["captures/T_world_cam"][v]
    uv = project_box(box, intr, T)
    assert np.allclose(uv, _pinhole(box.corners(), np.array(store.attrs["captures_K"]), T))
    centre = _pinhole(box.T_world_box[:3, 3][None], intr.K, T)[0]
    assert 0 <= centre[0] < intr.width and 0 <= centre[1] < intr.height  # seen in that view
    placed = placed_boxes(a)
    assert len(placed) == (1 if task == "block-insertion" else 2)
    if task == "block-insertion":  # the oracle's demonstration ends on its goal
        goal = a["target/T_world_goal"][:3, 3]
        assert placed[0][1] == 1
        assert np.linalg.norm(placed[0][0].T_world_box[:3, 3] - goal) < 0.05

    png = tmp_path / "sheet.png"
    assert data_main(["show", str(out), "--episode", "0", "--out", str(png)]) == 0
    h, w = mpimg.imread(png).shape[:2]
    assert (w, h) == (8 * 1.6 * DPI, round((6 * 1.3 + 4.2) * DPI))  # 24 views: 6 rows of 4


def test_grid_of_episodes_and_bad_input(tmp_path, capsys):
    out = tmp_path / "s"
    assert gen_main(["--task", "block-insertion", "--n", "3", "--out", str(out), "--workers",
                     "1", *SMALL]) == 0
    png = tmp_path / "grid.png"
    assert data_main(["show", str(out), "--grid", "3", "--out", str(png)]) == 0
    h, w = mpimg.imread(png).shape[:2]
    assert (w, h) == (6 * 2.0 * DPI, 1.7 * DPI)
    capsys.readouterr()
    for argv, needle in ((["show", str(out), "--episode", "7"],
                          "episode 7 is not committed in"),
                         (["show", str(out), "--grid", "0"], "--grid must be >= 1"),
                         (["show", str(tmp_path / "nope")], "is not a pick2place episode store")):
        assert data_main(argv) == 2
        err = capsys.readouterr().err
        assert needle in err and err.count("\n") == 1 and "Traceback" not in err
