"""``p2p-bench report --figures``: the pictures are drawn, headless, at their sizes."""

import matplotlib.image as mpimg
import torch

from p2p_bench.tables.figures import affordance_sheet, pick2place_checkpoint, success_vs_demos
from p2p_bench.tables.report import Cell
from p2p_models.pick2place.affordance import AffordanceModel


def test_success_against_demos_draws_computed_cells_only(tmp_path):
    cells = [Cell("block-insertion", "pick2place", "ID_10", 3, 20, ("0",), ("10",), ""),
             Cell("block-insertion", "pick2place", "ID_1", 0, 0, (), (), "not run")]
    out = success_vs_demos(cells, tmp_path / "s.png")
    h, w = mpimg.imread(out).shape[:2]
    assert (w, h) == (5.5 * 120, 3.6 * 120)


def test_affordance_sheet_of_one_test_episode(tmp_path):
    torch.manual_seed(0)
    out = affordance_sheet(AffordanceModel(), "block-insertion", "id", 1, tmp_path / "a.png")
    h, w = mpimg.imread(out).shape[:2]
    assert (w, h) == (int(2.2 * 5 * 110), int(2.0 * 110))


def test_the_checkpoint_with_most_demos_is_drawn(tmp_path):
    d = tmp_path / "checkpoints" / "block-insertion"
    d.mkdir(parents=True)
    for n in (1, 10, 100):
        (d / f"pick2place-n{n}-s0.pt").write_bytes(b"")
    (d / "transporter-n100-s0.pt").write_bytes(b"")
    assert pick2place_checkpoint(tmp_path, "block-insertion").name == "pick2place-n100-s0.pt"
    assert pick2place_checkpoint(tmp_path, "shelf") is None
