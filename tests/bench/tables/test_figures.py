"""``p2p-bench report --figures``: the pictures hold the data they claim to show."""

import json
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import torch

from p2p_bench.tables.figures import (
    affordance_rows,
    demo_curves,
    draw_affordance_sheet,
    pick2place_checkpoint,
    success_vs_demos,
)
from p2p_bench.tables.report import Cell
from p2p_models.pick2place.affordance import AffordanceConfig, AffordanceModel


def _cells():
    return [Cell("block-insertion", "pick2place", "ID_10", 3, 20, ("0",), ("10",), ""),
            Cell("block-insertion", "pick2place", "ID_1", 0, 0, (), (), "not run"),
            Cell("block-insertion", "transporter", "OOD_100", 20, 20, ("0",), ("100",), ""),
            Cell("shelf", "pick2place", "fully_accessible", 5, 20, ("0",), ("0",), "")]


def test_success_against_demos_draws_computed_cells_only():
    curves = {(c.method, c.setting): c for c in demo_curves(_cells())}
    p2p = curves[("pick2place", "id")]
    assert (p2p.demos, p2p.success) == ([10], [15.0])  # 3/20; ID_1 has no rows: not drawn
    assert p2p.low[0] < 15.0 < p2p.high[0]
    assert (p2p.paper_demos, p2p.paper) == ([1, 10], [1.0, 85.0])  # the paper's, both cells
    tn = curves[("transporter", "ood")]
    assert (tn.demos, tn.success, tn.high) == ([100], [100.0], [100.0])
    assert curves[("gt-state", "id")].demos == []  # no cells, no curve
    assert len(curves) == 8  # 3 methods and 1 ablation x ID/OOD; the shelf's is not Table I's


def test_success_against_demos_is_written(tmp_path):
    out = success_vs_demos(_cells(), tmp_path / "s.png")
    h, w = mpimg.imread(out).shape[:2]
    assert (w, h) == (5.5 * 120, 3.6 * 120)


class WavyModel(AffordanceModel):
    """Maps that differ from grasp to grasp everywhere (an untrained model's barely do), so
    the best over grasps is not any one grasp's map."""

    def scores(self, depth, tsdfs=None, kernels=None, upsample=True):
        n = (kernels if kernels is not None else tsdfs).shape[0]
        v, h, w = depth.shape
        k = torch.arange(n, dtype=torch.float32)[None, :, None, None]
        y = torch.arange(h, dtype=torch.float32)[None, None, :, None]
        x = torch.arange(w, dtype=torch.float32)[None, None, None, :]
        return torch.sin(0.7 * k + x / 7.0 + y / 11.0).expand(v, n, h, w).clone()


def test_affordance_sheet_draws_each_view_s_best_map_over_grasps(tmp_path):
    torch.manual_seed(0)
    model = WavyModel(AffordanceConfig(tsdf_resolution=48)).eval()  # block's 48^3 volumes
    (row,) = affordance_rows(model, "block-insertion", "id", 1)
    c, p = row.rollout.choice.candidates, row.rollout.choice.placement
    assert row.views[0] == p.view and len(row.views) == 4  # the chosen view first
    v = row.views[1]
    with torch.no_grad():  # the best map is the max over grasps of each grasp's sigmoid map
        depth = torch.as_tensor(c.depths[v:v + 1], dtype=torch.float32)
        each = torch.sigmoid(model.scores(depth, kernels=model.object(c.grasp_volumes)))[0]
    seen = c.depths[v] > 0
    assert len(c.grasp_volumes) > 1
    assert np.allclose(row.maps[1][seen], each.amax(0).numpy()[seen], atol=1e-6)
    assert not np.allclose(row.maps[1][seen], each[0].numpy()[seen], atol=1e-3)
    assert np.isnan(row.maps[1][~seen]).all()
    # the attempt run again ends as the rollout did, and the camera sees the scene changed
    assert row.after_reason == row.rollout.reason
    first = row.rollout.agent_input.captures.rgb[0]
    assert row.after.shape == first.shape and (row.after != first).any()
    fig = draw_affordance_sheet([row], "test", tmp_path / "a.png")
    axes = fig.axes
    assert axes[1].get_title() == f"after: {row.rollout.reason}"
    assert (axes[1].images[0].get_array() == row.after).all()
    assert axes[2].get_title() == f"view {p.view}" and axes[3].get_title() == f"view {v}"
    assert np.allclose(np.ma.filled(axes[3].images[1].get_array(), np.nan)[seen],
                       row.maps[1][seen])
    assert axes[2].spines["top"].get_edgecolor()[:3] == (1.0, 0.0, 0.0)  # chosen: red frame
    # the placed object's dots are its inside voxels projected into the chosen view: the
    # placement's own pixel lies among them (the object is placed about the pixel's hit)
    dots = axes[2].lines[0].get_xydata()
    assert len(dots) == len(c.tsdf.inside_points())
    assert np.linalg.norm(dots - np.asarray(p.uv), axis=1).min() < 3.0
    assert axes[0].get_title().startswith(f"test 0: {row.rollout.reason}")
    h, w = mpimg.imread(tmp_path / "a.png").shape[:2]
    assert (w, h) == (int(2.2 * 6 * 110), int(2.0 * 110))


def test_the_checkpoint_with_most_demos_is_drawn(tmp_path):
    d = tmp_path / "checkpoints" / "block-insertion"
    d.mkdir(parents=True)
    for n in (1, 10, 100):
        (d / f"pick2place-n{n}-s0.pt").write_bytes(b"")
    (d / "transporter-n100-s0.pt").write_bytes(b"")
    assert pick2place_checkpoint(tmp_path, "block-insertion").name == "pick2place-n100-s0.pt"
    assert pick2place_checkpoint(tmp_path, "shelf") is None


def test_the_shelf_sheet_takes_the_checkpoint_its_row_was_evaluated_with(tmp_path,
                                                                          monkeypatch):
    from p2p_bench.tables.figures import row_checkpoint
    monkeypatch.chdir(tmp_path)  # the row's paths are the repository root's
    rows = tmp_path / "runs" / "rows" / "shelf" / "pick2place"
    rows.mkdir(parents=True)
    assert row_checkpoint(tmp_path / "runs", "shelf", "full") is None  # no row
    meta = {"checkpoint": "trials/round-3/pick2place.pt",
            "eval": {"shell_checkpoint": "unet.pt"}}
    (rows / "full-pick2place-s0.json").write_text(json.dumps(meta))
    assert row_checkpoint(tmp_path / "runs", "shelf", "full") is None  # files not there
    (tmp_path / "trials" / "round-3").mkdir(parents=True)
    (tmp_path / "trials" / "round-3" / "pick2place.pt").write_bytes(b"")
    (tmp_path / "unet.pt").write_bytes(b"")
    assert row_checkpoint(tmp_path / "runs", "shelf", "full") == (
        Path("trials/round-3/pick2place.pt"), Path("unet.pt"))
    assert row_checkpoint(tmp_path / "runs", "shelf", "limited") is None


def test_training_curves_plot_each_checkpoint_s_loss_log(tmp_path):
    from p2p_bench.methods.trainer import write_loss_log
    from p2p_bench.tables.figures import cell_method, loss_curves, training_curves

    d = tmp_path / "checkpoints" / "block-insertion"
    write_loss_log(d / "pick2place-n10-s0.pt", [3.0, 2.0, 1.5])
    write_loss_log(d / "gt-state-n10-s0.part", [-1.0, -2.0])  # written aside, then renamed
    assert loss_curves(tmp_path) == {"block-insertion": {"gt-state-n10-s0": [-1.0, -2.0],
                                                         "pick2place-n10-s0": [3.0, 2.0, 1.5]}}
    write_loss_log(d / "pick2place-n100-s0.pt", [4.0, 1.0])
    fig = training_curves(tmp_path, tmp_path / "c.png")
    # a panel per method, each on its own scale
    assert [ax.get_title() for ax in fig.axes] == ["block-insertion: gt-state",
                                                   "block-insertion: pick2place"]
    lines = [{ln.get_label(): list(ln.get_ydata()) for ln in ax.get_lines()}
             for ax in fig.axes]
    assert lines == [{"gt-state-n10-s0": [-1.0, -2.0]},
                     {"pick2place-n10-s0": [3.0, 2.0, 1.5], "pick2place-n100-s0": [4.0, 1.0]}]
    # a negative NLL: no log axis; Pick2Place's positive losses: a log axis
    assert [ax.get_yscale() for ax in fig.axes] == ["linear", "log"]
    assert cell_method("pick2place-oracle-shell-n10-s3") == "pick2place-oracle-shell"
    assert cell_method("transporter-s0") == "transporter"
    assert training_curves(tmp_path / "empty", tmp_path / "d.png") is None
