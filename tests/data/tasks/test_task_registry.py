"""The task registry: every task behind one interface, and a new task added in one place."""

from types import SimpleNamespace

import numpy as np
import pytest

from p2p_data.config import ConfigError
from p2p_data.errors import UserError
from p2p_data.generation.config import GenConfig
from p2p_data.sim.captures import CaptureConfig
from p2p_data.sim.object_view import ObjectViewConfig
from p2p_data.sim.world import SimConfig
from p2p_data.store.schema import ArraySpec, schema
from p2p_data.tasks import TASKS, get_task, task_of
from p2p_data.tasks.base import DirectionCone, Task, TopDownBounds


def test_the_paper_s_two_tasks_are_registered_by_name():
    assert list(TASKS) == ["shelf", "block-insertion"]
    assert all(t.name == name for name, t in TASKS.items())


@pytest.mark.parametrize("name", list(TASKS))
def test_each_setting_gives_a_config_of_the_task(name):
    task = TASKS[name]
    for setting in task.settings:
        cfg = task.config(setting, task.capture(), SimConfig())
        assert isinstance(cfg, task.config_type) and task_of(cfg) is task
    assert GenConfig(task=name).setting == task.settings[0]
    assert GenConfig(task=name).attempts == task.default_attempts


@pytest.mark.parametrize("name", list(TASKS))
def test_a_store_holds_exactly_the_task_s_target_arrays(name):
    names = {s.name for s in schema(GenConfig(task=name).layout())}
    targets = {s.name for s in TASKS[name].target_specs()}
    assert {n for n in names if n.startswith("target/")} == targets


def test_settings_map_to_the_task_configs():
    shelf, block = TASKS["shelf"], TASKS["block-insertion"]
    cap, sim = CaptureConfig(), SimConfig()
    assert shelf.config("limited", cap, sim).limited_workspace
    assert not shelf.config("full", cap, sim).limited_workspace
    assert block.config("ood", cap, sim).distribution == "ood"


def test_an_unknown_task_is_one_clear_error():
    with pytest.raises(UserError, match="unknown task 'stacking'; one of shelf, block-insertion"):
        get_task("stacking")
    with pytest.raises(TypeError, match="not a task config"):
        task_of(object())


def test_each_task_s_view_target_and_box_come_from_its_arrays():
    region = np.eye(4)
    region[:3, 3] = (0.1, 0.2, 0.5)
    arrays = {"target/T_world_region": region,
              "target/region_half_extents": np.array([0.1, 0.05, 0.02])}
    shelf = TASKS["shelf"]
    assert np.allclose(shelf.view_target(arrays), (0.1, 0.2, 0.5))
    box = shelf.target_box(arrays)
    assert np.allclose(box.T_world_box, region) and np.allclose(box.half_extents,
                                                                (0.1, 0.05, 0.02))


class _Stacking(Task):
    """A task that exists only in this test: registering it is all GenConfig needs."""

    name = "stacking"
    config_type = SimpleNamespace
    settings = ("low", "high")
    default_attempts = 2
    max_attempts = 3
    learns_from_demos = True
    directions = DirectionCone((0.0, 0.0, -1.0), 30.0, 8)
    top_down = TopDownBounds((0.0, 1.0), (0.0, 1.0), (0.0, 0.5), 0.01)
    target_label = "tower"
    support_z = 0.0

    def capture(self):
        return CaptureConfig()

    def config(self, setting, capture, sim, test_set="", ycb_root=""):
        return SimpleNamespace(setting=setting, object_view=ObjectViewConfig())

    def build_scene(self, env, config, seed, library=None):
        raise NotImplementedError

    def library(self, config):
        return None

    def target_specs(self):
        return [ArraySpec("target/T_world_tower", (4, 4), "float64", "m", "the tower")]

    def stored_attempts(self, scene, n, rng):
        return []

    def view_target(self, target):
        return np.zeros(3)

    def target_box(self, arrays):
        raise NotImplementedError

    def stored_object_mesh(self, task_state, library):
        raise NotImplementedError


def test_a_new_task_needs_only_its_module_and_a_registry_entry(monkeypatch):
    monkeypatch.setitem(TASKS, "stacking", _Stacking())
    cfg = GenConfig(task="stacking")
    assert (cfg.setting, cfg.attempts) == ("low", 2)
    assert GenConfig(task="stacking", setting="high").task_config().setting == "high"
    assert "target/T_world_tower" in {s.name for s in schema(cfg.layout())}
    with pytest.raises(ConfigError, match="stacking stores at most 3 attempt"):
        GenConfig(task="stacking", attempts=4)
    with pytest.raises(ConfigError, match="setting 'mid' is not one of stacking's: low, high"):
        GenConfig(task="stacking", setting="mid")
