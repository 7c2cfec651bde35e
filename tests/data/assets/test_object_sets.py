"""Object sets: deterministic disjoint splits, YCB folder and random_urdfs loaders."""

import pytest
import trimesh

from p2p_data.assets.meshes import prepare_mesh
from p2p_data.assets.object_sets import load_object, object_names, split_of, ycb_meshes
from p2p_data.errors import UserError


@pytest.mark.parametrize("set_name", ["synthetic", "ycb-like"])
def test_procedural_splits_are_disjoint_and_stable(set_name):
    train = object_names(set_name, "train", n=200)
    test = object_names(set_name, "test", n=50)
    assert len(set(train)) == 200 and len(set(test)) == 50
    assert not set(train) & set(test)
    assert object_names(set_name, "train", n=20) == train[:20]
    assert all(split_of(set_name, x) == "test" for x in test)


def test_random_urdfs_split_and_load():
    train = object_names("random-urdfs", "train")
    test = object_names("random-urdfs", "test")
    assert len(train) + len(test) == 1000 and not set(train) & set(test)
    assert 150 <= len(test) <= 250
    mesh, scale = load_object("random-urdfs", test[0])
    prepared = prepare_mesh(mesh, test[0], scale=scale)
    assert 0.01 < prepared.mesh.extents.max() < 0.3


def _fake_ycb(root, layout="google_16k"):
    for name in ("003_cracker_box", "005_tomato_soup_can"):
        folder = root / name / layout
        folder.mkdir(parents=True)
        trimesh.creation.box(extents=[0.1, 0.05, 0.2]).export(folder / "textured.obj")


@pytest.mark.parametrize("layout", ["google_16k", "tsdf"])
def test_ycb_folder_in_standard_layout_loads(tmp_path, layout):
    _fake_ycb(tmp_path, layout)
    found = ycb_meshes(tmp_path)
    assert list(found) == ["003_cracker_box", "005_tomato_soup_can"]
    # a test-only set (issue 23): every object is a test item, none a training item
    assert object_names("ycb", "test", root=tmp_path) == list(found)
    mesh, scale = load_object("ycb", "003_cracker_box", root=tmp_path)
    assert scale == 1.0 and mesh.is_watertight


def test_missing_or_misshapen_ycb_folder_names_the_layout(tmp_path):
    with pytest.raises(UserError, match="does not exist; expected layout"):
        ycb_meshes(tmp_path / "nope")
    (tmp_path / "cracker_box" / "meshes").mkdir(parents=True)
    with pytest.raises(UserError, match=r"google_16k/textured\.obj"):
        ycb_meshes(tmp_path)


def test_unknown_sets_and_unbounded_listing_are_errors():
    with pytest.raises(UserError, match="unknown object set"):
        object_names("shapenet", "train", n=1)
    with pytest.raises(UserError, match="unbounded"):
        object_names("synthetic", "train")
