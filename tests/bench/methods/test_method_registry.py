"""The method registry: every method behind one interface; the harness and the CLI
dispatch through it."""

from pathlib import Path

import pytest

from p2p_bench.methods import METHODS, TRAIN_METHODS, TrainRequest, get_method
from p2p_bench.methods.base import Method
from p2p_bench.methods.evaluation import METHODS as EVAL_METHODS
from p2p_bench.methods.evaluation import EvalConfig
from p2p_bench.tables.harness import TrainCell, train_cell
from p2p_bench.tables.profiles import PROFILES
from p2p_data.config import ConfigError
from p2p_data.errors import UserError
from p2p_data.tasks import Task, get_task


def test_the_registry_holds_the_paper_s_methods_and_the_oracles():
    assert list(METHODS) == ["pick2place", "pick2place-oracle-shell", "pick2place-other-shell",
                             "gt-state", "transporter", "oracle", "oracle-choice"]
    assert EVAL_METHODS == tuple(METHODS)
    assert TRAIN_METHODS == ("pick2place", "gt-state", "transporter")
    assert all(m.name == name for name, m in METHODS.items())


def test_an_unknown_method_is_one_clear_error():
    with pytest.raises(UserError, match="unknown method 'cliport'; one of pick2place"):
        get_method("cliport")


@pytest.mark.parametrize("name", ["oracle", "oracle-choice"])
def test_the_oracles_train_nothing(name):
    with pytest.raises(UserError, match=f"{name} needs no training"):
        get_method(name).train(TrainRequest("block-insertion", ("x",)), Path("o.pt"))
    EvalConfig(task="block-insertion", method=name)


def test_both_oracles_act_on_both_tasks(monkeypatch):
    EvalConfig(task="shelf", method="oracle")  # the shelf's ground-truth planner
    EvalConfig(task="shelf", method="oracle-choice")  # the planner's checks choose
    # a task with neither a goal pose nor a ground-truth chooser is refused
    shelf = type(get_task("shelf"))
    monkeypatch.setattr(shelf, "choose_among", Task.choose_among)
    with pytest.raises(ConfigError, match="needs a goal pose or a ground-truth chooser"):
        EvalConfig(task="shelf", method="oracle-choice")


@pytest.mark.parametrize("name", ["gt-state", "transporter"])
def test_baselines_refuse_online_trial_and_error(name):
    req = TrainRequest("shelf", ("x",), online_episodes=3)
    with pytest.raises(UserError, match=f"{name} learns from stored attempts only"):
        get_method(name).train(req, Path("o.pt"))


def test_every_trainable_method_names_its_defaults():
    for name in TRAIN_METHODS:
        d = get_method(name).defaults()
        assert d["steps"] >= 1 and d["lr"] > 0, name


class _Recorder(Method):
    name = "gt-state"

    def __init__(self) -> None:
        self.requests: list[TrainRequest] = []

    def _train(self, req, out, progress):
        self.requests.append(req)
        Path(out).write_bytes(b"checkpoint")
        return {}

    def decider(self, task, checkpoint, shell_checkpoint=None):
        raise NotImplementedError


@pytest.mark.parametrize(("table", "n_demos", "episodes"), [("block-insertion", 10, 10),
                                                            ("shelf", 0, -1)])
def test_the_harness_trains_a_cell_through_the_registry(tmp_path, monkeypatch, table, n_demos,
                                                        episodes):
    rec = _Recorder()
    monkeypatch.setitem(METHODS, "gt-state", rec)
    profile = PROFILES["cpu"]
    out = tmp_path / "cell.pt"
    train_cell(TrainCell(table, "gt-state", n_demos, 3), (tmp_path / "store",), profile, out,
               progress=False, runs=tmp_path)
    (req,) = rec.requests
    assert (req.task, req.data, req.episodes, req.seed) == (table, (str(tmp_path / "store"),),
                                                            episodes, 3)
    assert req.steps == profile.gt_state_steps and req.online_episodes == 0
    assert out.read_bytes() == b"checkpoint" and not out.with_suffix(".part").exists()


def test_shelf_cells_train_on_every_round_s_store_and_pick2place_on_the_learned_shell(
        tmp_path):
    cpu = PROFILES["cpu"]
    stores = ("r0", "r1")
    shelf = cpu.train_request("pick2place", "shelf", stores, 0, 0, "shell.pt")
    block = cpu.train_request("pick2place", "block-insertion", ("s",), 10, 0, "shell.pt")
    gt = cpu.train_request("gt-state", "shelf", stores, 0, 0, "shell.pt")
    assert (shelf.data, shelf.episodes, shelf.shell_checkpoint) == (stores, -1, "shell.pt")
    assert (gt.data, gt.shell_checkpoint, gt.steps) == (stores, "", cpu.gt_state_steps)
    assert (block.episodes, block.shell_checkpoint) == (10, "")  # as Table I was trained
    assert (block.steps, block.batch) == (cpu.pick2place_steps, cpu.pick2place_batch)
    assert shelf.online_episodes == block.online_episodes == 0  # the rounds are the trials
    (tmp_path / "shell.pt").write_bytes(b"unet")
    t = cpu.trials_config("shelf", tmp_path / "shell.pt")
    assert (t.rounds, t.scenes, t.attempts, t.epsilon, t.shell_checkpoint) == \
        (cpu.shelf_rounds, cpu.shelf_episodes, cpu.shelf_attempts, cpu.epsilon,
         str(tmp_path / "shell.pt"))
    assert t.plateau.max_steps == cpu.shelf_round_steps


def test_the_other_shell_ablation_decides_pick2place_s_checkpoints_on_any_unet():
    m = get_method("pick2place-other-shell")
    assert (m.checkpoint_of, m.shell, m.shell_of_training) == ("pick2place", "learned", False)
    assert get_method("pick2place").shell_of_training
    assert "pick2place-other-shell" not in TRAIN_METHODS


def test_the_oracle_shell_ablation_evaluates_pick2place_s_checkpoints_and_trains_none():
    m = get_method("pick2place-oracle-shell")
    assert (m.checkpoint_of, m.shell, get_method("pick2place").shell) == ("pick2place",
                                                                          "oracle", "learned")
    with pytest.raises(UserError, match="evaluates pick2place's checkpoints: train --method "
                                        "pick2place"):
        m.train(TrainRequest("block-insertion", ("x",)), Path("o.pt"))
    steps = PROFILES["cpu"].train_request("pick2place-oracle-shell", "block-insertion", "s",
                                          10, 0).steps
    assert steps == PROFILES["cpu"].pick2place_steps


@pytest.mark.parametrize(("name", "shell", "match"), [
    ("pick2place", "", "decides on the learned shell: give --shell-checkpoint"),
    ("pick2place", "missing.pt", "--shell-checkpoint missing.pt: no such file"),
    ("pick2place-oracle-shell", "x.pt", "decides on no learned shell; drop --shell-checkpoint"),
    ("transporter", "x.pt", "decides on no learned shell; drop --shell-checkpoint")])
def test_a_shell_checkpoint_is_asked_for_exactly_where_the_shell_is_learned(name, shell,
                                                                           match):
    with pytest.raises(UserError, match=match):
        get_method(name).check_shell_checkpoint(shell)


def test_the_learned_shell_s_checkpoint_is_accepted_where_it_exists(tmp_path):
    (tmp_path / "s.pt").write_bytes(b"")
    get_method("pick2place").check_shell_checkpoint(tmp_path / "s.pt")
    get_method("pick2place-oracle-shell").check_shell_checkpoint("")
