"""YCB as the paper uses it: a folder in the standard layout with the official names, a
test-only set, objects that cannot serve listed with their reasons, and shelf test episodes
built from it. The folder is made here from procedural meshes (no download is possible)."""

import pytest
import trimesh
from helpers import SMALL

from p2p_data.assets.object_sets import object_names, split_of, ycb_scan
from p2p_data.cli.gen import main as gen_main
from p2p_data.errors import UserError
from p2p_data.generation.config import GenConfig
from p2p_data.generation.episode import record_episode
from p2p_data.store.episodes import open_store
from p2p_data.tasks import TASKS
from p2p_data.tasks.agent_input import from_store

MESHES = {  # official YCB names, letter suffixes too; sizes near the real objects' (m)
    "003_cracker_box": trimesh.creation.box((0.06, 0.158, 0.21)),  # longer than a level
    "006_mustard_bottle": trimesh.creation.box((0.095, 0.09, 0.19)),  # too thick to grasp
    "010_potted_meat_can": trimesh.creation.box((0.05, 0.097, 0.082)),
    "025_mug": trimesh.creation.cylinder(0.04, 0.08),
    "065-a_cups": trimesh.creation.cylinder(0.028, 0.05),
    "065-b_cups": trimesh.creation.cylinder(0.03, 0.052),
    "070-a_colored_wood_blocks": trimesh.creation.box((0.03, 0.03, 0.03)),
    "077_rubiks_cube": trimesh.creation.box((0.057, 0.057, 0.057)),
}


@pytest.fixture(scope="module")
def ycb_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("ycb")
    for name, mesh in MESHES.items():
        folder = root / name / ("tsdf" if name == "025_mug" else "google_16k")
        folder.mkdir(parents=True)
        mesh.export(folder / "textured.obj")
    (root / "011_banana").mkdir()  # no mesh
    (root / "notes").mkdir()  # not an object
    return root


def test_every_object_folder_with_a_mesh_is_found_and_the_rest_named(ycb_root):
    found, skipped = ycb_scan(ycb_root)
    assert sorted(found) == sorted(MESHES)
    assert found["025_mug"].parts[-2:] == ("tsdf", "textured.obj")
    assert set(skipped) == {"011_banana", "notes"}
    assert "no mesh" in skipped["011_banana"] and "not a YCB object name" in skipped["notes"]
    assert object_names("ycb", "test", root=ycb_root) == sorted(MESHES)


def test_ycb_is_a_test_only_set(ycb_root):
    assert {split_of("ycb", n) for n in MESHES} == {"test"}
    with pytest.raises(UserError, match="ycb is a test-only set"):
        object_names("ycb", "train", root=ycb_root)
    with pytest.raises(UserError, match="needs its folder"):
        object_names("ycb", "test")


def test_objects_that_cannot_serve_are_listed_with_their_reason(ycb_root):
    shelf = TASKS["shelf"]
    cfg = GenConfig(task="shelf", split="test", test_set="ycb", ycb_root=str(ycb_root))
    notes = shelf.pool_notes(cfg.task_config(), "test")
    assert notes[0] == "ycb: 6 objects can serve, 2 cannot:"
    assert any("003_cracker_box: longest side 210 mm > a level's 200 mm" in n for n in notes)
    assert any("006_mustard_bottle: thinnest side 90 mm > the gripper's 80 mm" in n
               for n in notes)


def test_a_shelf_test_episode_is_built_from_the_ycb_objects(ycb_root):
    cfg = GenConfig(task="shelf", n=1, split="test", test_set="ycb", ycb_root=str(ycb_root),
                    views=3, width=32, height=24)
    rec = record_episode(cfg, 0)
    target = rec.meta["task_state"]["target_object"]
    assert target.startswith("ycb/") and target.split("/")[1] in MESHES
    assert target.split("/")[1] not in ("003_cracker_box", "006_mustard_bottle")
    names = [b["name"] for b in rec.meta["bodies"] if b["kind"] == "object"]
    assert names and all(n.startswith("ycb/") for n in names)


def test_p2p_gen_makes_a_ycb_test_store_an_agent_can_read(ycb_root, tmp_path, capsys):
    out = tmp_path / "shelf-ycb"
    assert gen_main(["--task", "shelf", "--n", "1", "--split", "test", "--test-set", "ycb",
                     "--ycb-root", str(ycb_root), "--out", str(out), "--workers", "1",
                     *SMALL]) == 0
    printed = capsys.readouterr().out
    assert "ycb: 6 objects can serve, 2 cannot:" in printed and "003_cracker_box" in printed
    inp = from_store(open_store(out, mode="r"), 0)  # the mesh from the store's YCB folder
    assert inp.truth.mesh_world.is_watertight and len(inp.truth.mesh_world.faces) > 0


@pytest.mark.parametrize(("argv", "match"), [
    (["--task", "shelf", "--split", "test", "--test-set", "ycb"], "needs its folder"),
    (["--task", "block-insertion", "--test-set", "ycb-like"], "test set 'ycb-like' is not one"),
])
def test_bad_object_set_arguments_are_one_line_errors(tmp_path, capsys, argv, match):
    assert gen_main([*argv, "--out", str(tmp_path / "x"), *SMALL]) == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1


@pytest.mark.slow  # 45 s: the shelf smoke run again on YCB test scenes; the default suite
# builds a YCB test episode and store above, and runs the harness's shelf smoke
def test_table_ii_is_evaluated_on_ycb_test_scenes(ycb_root, shelf_runs, capsys):
    import json

    from p2p_bench.cli.main import main as bench_main

    runs = shelf_runs
    assert bench_main(["run", "--table", "shelf", "--profile", "smoke", "--methods",
                       "pick2place", "--test-set", "ycb", "--ycb-root", str(ycb_root),
                       "--runs", str(runs), "--no-progress"]) == 0
    evals = sorted((runs / "rows" / "shelf" / "pick2place").glob("*-s0.json"))
    assert [p.name for p in evals] == ["full-pick2place-s0.json", "limited-pick2place-s0.json"]
    for p in evals:
        assert json.loads(p.read_text())["eval"]["test_set"] == "ycb"
    assert json.loads((runs / "run.json").read_text())["test_objects"]["test_set"] == "ycb"
    capsys.readouterr()
    assert bench_main(["run", "--table", "shelf", "--profile", "smoke", "--methods",
                       "pick2place", "--runs", str(runs), "--no-progress"]) == 2
    assert "other sizes or test objects" in capsys.readouterr().err  # never pooled with ycb-like
