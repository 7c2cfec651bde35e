"""``p2p-bench train`` and ``evaluate``: the commands the harness runs, end to end, small."""

import csv
import json

import numpy as np
import pytest
import torch

from p2p_bench.cli.main import main as bench_main
from p2p_bench.methods.evaluation import COLUMNS, wilson
from p2p_bench.methods.pick2place import split_heldout, trained_candidates
from p2p_data.cli.gen import main as gen_main
from p2p_data.seeding import episode_seed
from p2p_data.store.episodes import open_store
from p2p_models.checkpoints import file_sha256, load_affordance
from p2p_models.object.shell_net import LearnedShell
from p2p_models.pick2place.candidates import CandidateConfig


def test_wilson_interval_known_values():
    lo, hi = wilson(10, 20)
    assert lo == pytest.approx(0.2993, abs=1e-4) and hi == pytest.approx(0.7007, abs=1e-4)
    lo, hi = wilson(0, 20)
    assert lo == 0.0 and hi == pytest.approx(0.1611, abs=1e-4)
    assert wilson(20, 20)[1] == 1.0


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    out = tmp_path_factory.mktemp("demos") / "block-id"
    assert gen_main(["--task", "block-insertion", "--n", "3", "--setting", "id", "--out",
                     str(out), "--workers", "1", "--no-progress"]) == 0
    return out


@pytest.fixture(scope="module")
def shell(tmp_path_factory):
    """A learned shell's UNet, trained a token 2 steps (what it predicts is not checked)."""
    out = tmp_path_factory.mktemp("shell") / "shell_unet.pt"
    assert bench_main(["train-shell", "--objects", "2", "--views", "1", "--steps", "2",
                       "--out", str(out)]) == 0
    return out


def test_train_then_evaluate_block_insertion(demos, shell, tmp_path, capsys, monkeypatch):
    ckpt = tmp_path / "p2p.pt"
    # --no-refit: the refit is covered by its own tests, and doubles this one's time
    assert bench_main(["train", "--task", "block-insertion", "--data", str(demos),
                       "--episodes", "3", "--steps", "2", "--batch", "1", "--seed", "4",
                       "--no-refit", "--out", str(ckpt), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "from 3 stored episodes" in out and "labelled maps" in out
    _, meta = load_affordance(ckpt)
    assert meta["seeds"] == {"train": 4} and meta["training"]["n_demos"] == 3
    store = open_store(demos, mode="r")
    assert meta["datasets"][0].config_sha256 == store.attrs["config_sha256"]
    assert meta["datasets"][0].episodes == 3
    cand = meta["training"]["candidates"]
    assert cand["directions"]["n"] == 128 and cand["refine"]["rounds"] == 4
    assert cand["hide_support"] is True  # block insertion's views leave the table out
    assert meta["training"]["plateau"]["max_steps"] == 2
    assert meta["metrics"]["stop"]["stopped"] == "max_steps"  # 2 steps: no plateau yet

    rows_csv = tmp_path / "rows.csv"
    args = ["evaluate", "--task", "block-insertion", "--setting", "id", "--episodes", "1",
            "--checkpoint", str(ckpt), "--out", str(rows_csv), "--no-progress"]
    assert bench_main(args) == 2  # Pick2Place decides on the learned shell: which one?
    assert "give --shell-checkpoint" in capsys.readouterr().err and not rows_csv.exists()
    calls = []
    predict = LearnedShell.predict_exit
    monkeypatch.setattr(LearnedShell, "predict_exit",
                        lambda self, *a: calls.append(1) or predict(self, *a))
    assert bench_main([*args, "--shell-checkpoint", str(shell)]) == 0
    assert "success" in capsys.readouterr().out
    assert calls == [1]  # the object's shell came from the UNet, once for the episode
    rows = list(csv.DictReader(rows_csv.open()))
    assert tuple(rows[0]) == COLUMNS and len(rows) == 1
    r = rows[0]
    assert (r["method"], r["table"], r["setting"], r["n_demos"], r["train_seed"]) == \
        ("pick2place", "block-insertion", "id", "3", "4")
    assert int(r["episode_seed"]) == episode_seed(0, "block-insertion", "test", 0)
    assert r["success"] in ("0", "1") and float(r["decision_s"]) > 0
    saved = json.loads(rows_csv.with_suffix(".json").read_text())
    assert saved["eval"]["episodes"] == 1 and saved["checkpoint"] == str(ckpt)
    assert saved["eval"]["shell_checkpoint"] == str(shell)
    assert (saved["candidates"]["shell"], saved["candidates"]["shell_checkpoint"]) == \
        ("learned", str(shell))
    assert saved["candidates"]["hide_support"] is True
    assert saved["candidates"]["view_on_content"] is True
    # the environment the row was computed in
    assert saved["environment"]["numpy"] == np.__version__
    assert saved["environment"]["torch"] == torch.__version__

    # the ablation: the same checkpoint on the true shell, no UNet
    assert bench_main([*args, "--method", "pick2place-oracle-shell"]) == 0
    assert calls == [1]
    r = next(csv.DictReader(rows_csv.open()))
    assert (r["method"], r["n_demos"], r["train_seed"]) == ("pick2place-oracle-shell", "3",
                                                            "4")
    saved = json.loads(rows_csv.with_suffix(".json").read_text())
    assert (saved["candidates"]["shell"], saved["candidates"]["shell_checkpoint"]) == \
        ("oracle", None)
    assert saved["shell_sha256"] is None


@pytest.mark.slow  # two block-insertion decisions, about 2 minutes; the mean of logits and
# the ranking it gives are checked fast in tests/models/pick2place/test_ensemble.py
def test_an_ensemble_of_a_checkpoint_twice_decides_as_the_checkpoint(demos, tmp_path, capsys):
    """``p2p-bench ensemble`` makes a checkpoint that evaluate takes as any other; the mean of
    one model's logits twice is that model's, so the episode ends the same way."""
    ckpt, ens = tmp_path / "p2p.pt", tmp_path / "ens.pt"
    assert bench_main(["train", "--task", "block-insertion", "--data", str(demos),
                       "--episodes", "3", "--steps", "2", "--batch", "1", "--out", str(ckpt),
                       "--no-progress"]) == 0
    assert bench_main(["ensemble", "--members", str(ckpt), str(ckpt), "--out", str(ens)]) == 0
    rows = {}
    for name, path in (("one", ckpt), ("two", ens)):
        out = tmp_path / f"{name}.csv"
        assert bench_main(["evaluate", "--method", "pick2place-oracle-shell", "--task",
                           "block-insertion", "--episodes", "1", "--checkpoint", str(path),
                           "--out", str(out), "--no-progress"]) == 0
        rows[name] = [(r["episode_seed"], r["success"], r["reason"], r["n_demos"])
                      for r in csv.DictReader(out.open())]
        saved = json.loads(out.with_suffix(".json").read_text())
        assert saved["checkpoint_sha256"] == file_sha256(path)
    assert rows["one"] == rows["two"] and len(rows["one"]) == 1
    capsys.readouterr()
    assert bench_main(["ensemble", "--members", str(ckpt), "--out", str(ens)]) == 2
    assert "2 or more --members" in capsys.readouterr().err


def test_a_checkpoint_trained_on_the_learned_shell_is_decided_on_that_shell_only(
        demos, shell, tmp_path, capsys, monkeypatch):
    import hashlib

    calls = []
    predict = LearnedShell.predict_exit
    monkeypatch.setattr(LearnedShell, "predict_exit",
                        lambda self, *a: calls.append(1) or predict(self, *a))
    ckpt = tmp_path / "learned.pt"
    assert bench_main(["train", "--task", "block-insertion", "--data", str(demos),
                       "--episodes", "2", "--steps", "1", "--batch", "1", "--no-refit",
                       "--shell-checkpoint", str(shell), "--out", str(ckpt),
                       "--no-progress"]) == 0
    assert calls == [1, 1]  # each demonstration's candidates on the UNet's shell
    training = load_affordance(ckpt)[1]["training"]
    assert (training["candidates"]["shell"], training["candidates"]["shell_checkpoint"]) == \
        ("learned", str(shell))
    assert training["shell_sha256"] == hashlib.sha256(shell.read_bytes()).hexdigest()
    other = tmp_path / "other_unet.pt"
    other.write_bytes(shell.read_bytes() + b"x")
    args = ["evaluate", "--task", "block-insertion", "--episodes", "1", "--checkpoint",
            str(ckpt), "--out", str(tmp_path / "r.csv"), "--no-progress"]
    capsys.readouterr()
    assert bench_main([*args, "--shell-checkpoint", str(other)]) == 2
    err = capsys.readouterr().err
    assert "trained on the learned shell of another UNet" in err and str(shell) in err
    assert bench_main([*args, "--shell-checkpoint", str(shell)]) == 0
    saved = json.loads((tmp_path / "r.json").read_text())  # the rows name the bytes used
    assert saved["shell_sha256"] == training["shell_sha256"]
    assert saved["checkpoint_sha256"] == hashlib.sha256(ckpt.read_bytes()).hexdigest()
    # the shell-predictor ablation decides the same checkpoint on another UNet's shell
    other = tmp_path / "other_unet.pt"
    assert bench_main(["train-shell", "--objects", "2", "--views", "1", "--steps", "2",
                       "--seed", "1", "--out", str(other)]) == 0
    calls.clear()
    assert bench_main([*args, "--method", "pick2place-other-shell", "--out",
                       str(tmp_path / "o.csv"), "--shell-checkpoint", str(other)]) == 0
    assert calls == [1]  # the episode's candidates on the other UNet's shell
    saved = json.loads((tmp_path / "o.json").read_text())
    assert saved["shell_sha256"] == hashlib.sha256(other.read_bytes()).hexdigest() != \
        training["shell_sha256"]
    assert saved["eval"]["method"] == "pick2place-other-shell"
    # a method without a shell refuses one, before anything is trained
    assert bench_main(["train", "--method", "transporter", "--task", "block-insertion",
                       "--data", str(demos), "--shell-checkpoint", str(shell), "--out",
                       str(tmp_path / "t.pt")]) == 2
    assert "builds no object shell; drop --shell-checkpoint" in capsys.readouterr().err
    assert not (tmp_path / "t.pt").exists()


def test_a_checkpoint_is_decided_with_the_views_it_was_trained_on():
    assert trained_candidates("block-insertion", {"candidates": {"hide_support": True}}
                              ).hide_support
    # trained before views could hide the support: it saw the table
    assert not trained_candidates("block-insertion", {"candidates": {"press": 0.0}}
                                  ).hide_support
    assert not trained_candidates("block-insertion", {}).hide_support
    assert not CandidateConfig.for_task("shelf").hide_support
    assert CandidateConfig.for_task("block-insertion").hide_support
    # trained before views could look at the content: they looked at the task's target
    assert trained_candidates("block-insertion", {"candidates": {"view_on_content": True}}
                              ).view_on_content
    assert not trained_candidates("block-insertion", {"candidates": {"hide_support": True}}
                                  ).view_on_content
    assert CandidateConfig.for_task("block-insertion").view_on_content
    assert not CandidateConfig.for_task("shelf").view_on_content


@pytest.mark.parametrize("method", ["oracle", "oracle-choice"])
def test_the_oracles_reach_the_goal(method, tmp_path, capsys):
    rows_csv = tmp_path / "oracle.csv"
    # the suction cup reaches the seated pose in both (oracle-choice: 49 of the first 50)
    assert bench_main(["evaluate", "--method", method, "--task", "block-insertion",
                       "--setting", "id", "--episodes", "2", "--out", str(rows_csv),
                       "--no-progress"]) == 0
    rows = list(csv.DictReader(rows_csv.open()))
    assert [r["method"] for r in rows] == [method, method]
    assert [r["success"] for r in rows] == ["1", "1"], [r["reason"] for r in rows]
    if method == "oracle-choice":  # the candidates it chose among, as Pick2Place's
        cand = json.loads(rows_csv.with_suffix(".json").read_text())["candidates"]
        assert cand["hide_support"] is True and cand["refine"]["rounds"] == 4


def test_shelf_trial_and_error_online(tmp_path, capsys):
    ckpt = tmp_path / "shelf.pt"
    assert bench_main(["train", "--task", "shelf", "--online", "1", "--epsilon", "1.0",
                       "--updates", "1", "--batch", "1", "--out", str(ckpt),
                       "--no-progress"]) == 0
    out = capsys.readouterr().out
    _, meta = load_affordance(ckpt)
    online = meta["metrics"]["online"]
    assert online["episodes"] == 1 and f"online {online['successes']}/1 successes" in out
    assert meta["training"]["n_demos"] == 0


@pytest.mark.parametrize("argv,match", [
    (["train", "--task", "shelf", "--out", "x.pt"], "nothing to train on"),
    (["train", "--data", "/nonexistent", "--out", "x.pt"], "not a pick2place episode store"),
    (["evaluate", "--checkpoint", "/nonexistent.pt", "--out", "r.csv"], "no affordance"),
    (["evaluate", "--out", "r.csv"], "needs --checkpoint"),
    (["evaluate", "--setting", "sideways", "--checkpoint", "x.pt", "--out", "r.csv"],
     "setting"),
])
def test_bad_train_and_evaluate_arguments_are_one_line_errors(argv, match, capsys, tmp_path,
                                                              monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert bench_main(argv) == 2
    err = capsys.readouterr().err
    assert match in err and "Traceback" not in err


def test_train_from_stored_shelf_attempts(tmp_path, capsys):
    store = tmp_path / "shelf"
    assert gen_main(["--task", "shelf", "--n", "1", "--attempts", "3", "--out", str(store),
                     "--workers", "1", "--no-progress"]) == 0
    ckpt = tmp_path / "shelf.pt"
    assert bench_main(["train", "--task", "shelf", "--data", str(store), "--steps", "1",
                       "--batch", "1", "--out", str(ckpt), "--no-progress"]) == 0
    _, meta = load_affordance(ckpt)
    # the explorer's attempts are Pick2Place actions: each labels its own view and pixel
    assert 1 <= meta["metrics"]["samples"] <= 3
    assert meta["metrics"]["episodes"] == 1 and meta["training"]["n_demos"] == 1


def test_a_label_cache_serves_a_second_training_without_labelling(tmp_path, monkeypatch):
    import p2p_bench.methods.pick2place as p2p

    store, cache = tmp_path / "shelf", tmp_path / "labels"
    assert gen_main(["--task", "shelf", "--n", "1", "--attempts", "3", "--out", str(store),
                     "--workers", "1", "--no-progress"]) == 0
    argv = ["train", "--task", "shelf", "--data", str(store), "--steps", "1", "--batch", "1",
            "--label-cache", str(cache), "--no-progress"]
    assert bench_main([*argv, "--out", str(tmp_path / "a.pt")]) == 0
    assert len(list(cache.glob("*.pt"))) == 1  # the store's labels, kept

    def relabel(*args, **kwargs):
        raise AssertionError("labelled again")
    monkeypatch.setattr(p2p, "collect_stored", relabel)
    assert bench_main([*argv, "--seed", "1", "--out", str(tmp_path / "b.pt")]) == 0
    a, b = (load_affordance(tmp_path / f"{n}.pt")[1]["metrics"] for n in "ab")
    assert a["samples"] == b["samples"] >= 1


@pytest.mark.slow
@pytest.mark.parametrize("setting,least", [("id", 95), ("ood", 90)])
def test_oracle_choice_reaches_its_stated_rate(setting, least, tmp_path):
    """The ceiling of Pick2Place's action space on 100 test seeds (issue 21's bar: >= 95% ID,
    >= 90% OOD); results/cpu/rows/block-insertion/oracle-choice/ holds 99/100 and 98/100.
    About 4 minutes per setting on 2 cores."""
    rows_csv = tmp_path / "rows.csv"
    assert bench_main(["evaluate", "--method", "oracle-choice", "--task", "block-insertion",
                       "--setting", setting, "--episodes", "100", "--out", str(rows_csv),
                       "--no-progress"]) == 0
    rows = list(csv.DictReader(rows_csv.open()))
    assert sum(int(r["success"]) for r in rows) >= least


def test_empty_attempt_slots_are_not_labels():
    """A shelf episode whose explorer found no attempt stores empty slots (reason -1, zero
    poses and direction); they used to reach the labeller and fail on a nan direction."""
    from p2p_bench.methods.pick2place import _attempt_samples

    empty = {"attempts/T_pick": np.zeros((3, 4, 4)), "attempts/a_insert": np.zeros((3, 3)),
             "attempts/T_place": np.zeros((3, 4, 4)), "attempts/reward": np.zeros(3),
             "attempts/reason": np.full(3, -1, np.int8)}
    assert _attempt_samples(None, empty) == []  # the candidates are never touched


def test_an_object_too_large_for_the_volume_is_a_recorded_failure(monkeypatch):
    """Shelf test scenes hold YCB-like objects up to 0.22 m, more than the TSDF volume;
    that ended the cpu run with a ValueError, and is now the episode's outcome."""
    from p2p_bench.methods import rollout as ro
    from p2p_data.generation.config import GenConfig
    from p2p_models.object.tsdf import ObjectTooLarge
    from p2p_models.pick2place.affordance import AffordanceModel
    from p2p_models.pick2place.candidates import CandidateConfig

    def too_large(*args, **kwargs):
        raise ObjectTooLarge("object spans 0.217 m, more than the volume holds (0.208 m)")

    monkeypatch.setattr(ro, "make_candidates", too_large)
    decider = ro.model_decider(AffordanceModel(), CandidateConfig.for_task("block-insertion"))
    task_cfg = GenConfig(task="block-insertion", n=1, split="test").task_config()
    r = ro.rollout(decider, "block-insertion", task_cfg, episode_seed(0, "block-insertion",
                                                                      "test", 0))
    assert (r.success, r.reason, r.outcome) == (False, ro.OBJECT_TOO_LARGE, None)


@pytest.mark.parametrize("fit_loss, refit_loss, kept", [(1.0, 2.0, "fit"), (2.0, 1.0, "refit")])
def test_a_refit_worse_on_every_episode_than_the_fit_is_not_kept(
        demos, tmp_path, monkeypatch, fit_loss, refit_loss, kept):
    from p2p_bench.methods import pick2place as p2p
    from p2p_bench.methods.trainer import read_loss_log
    from p2p_models.pick2place import training
    from p2p_models.pick2place.training import AffordanceTrainConfig
    from p2p_models.plateau import PlateauConfig

    falling = iter(np.arange(10.0, 0.0, -1.0))  # the plateau's evaluations: each one better
    monkeypatch.setattr(training, "heldout_loss", lambda model, samples, mine=True:
                        float(next(falling)))
    judged = []  # (model, loss on every episode): the fit's best weights first, then the refit

    def check(model, samples, mine=True):
        judged.append((model, (fit_loss, refit_loss)[len(judged)]))
        return judged[-1][1]

    monkeypatch.setattr(p2p, "heldout_loss", check)
    cfg = p2p.TrainRunConfig(data=(str(demos),), episodes=3,
                             optim=AffordanceTrainConfig(batch=1, mine_every=0),
                             plateau=PlateauConfig(max_steps=2, eval_every=1))
    ckpt = tmp_path / "p2p.pt"
    metrics = p2p.train_pick2place(cfg, ckpt, progress=False)
    assert metrics["stop"]["best_step"] == 2 and metrics["refit"]
    assert metrics["refit_check"] == {"fit": fit_loss, "refit": refit_loss, "kept": kept}
    model, _ = load_affordance(ckpt)
    chosen = judged[0 if kept == "fit" else 1][0].state_dict()
    for k, v in model.state_dict().items():
        assert torch.equal(v, chosen[k]), k
    phases = {r["phase"] for r in csv.DictReader(ckpt.with_suffix(".losses.csv").open())}
    assert phases == {"fit", "refit" if kept == "refit" else "refit-rejected"}
    # the curve of the model kept: the fit's 2 steps either way (the refit also took 2)
    assert len(read_loss_log(ckpt.with_suffix(".losses.csv"))) == 2


def test_the_held_out_split_takes_the_last_episodes_up_to_its_cap():
    eps = [[i, i] for i in range(100)]  # two samples an episode
    train, held = split_heldout(eps, 0.2, at_most=5)
    assert held == [i for i in range(95, 100) for _ in range(2)] and len(train) == 190
    assert len(split_heldout(eps[:10], 0.2, at_most=5)[1]) == 4  # 2 of 10: under the cap
    assert split_heldout(eps[:1], 0.2, at_most=5) == ([0, 0], [])



def test_a_training_continued_from_a_checkpoint_starts_from_its_weights_and_curve(
        demos, tmp_path, capsys, monkeypatch):
    from p2p_bench.methods import pick2place as p2p
    from p2p_bench.methods.trainer import read_heldout_log, read_loss_log
    from p2p_data.errors import UserError
    from p2p_models.pick2place import training
    from p2p_models.pick2place.training import AffordanceTrainConfig
    from p2p_models.plateau import PlateauConfig

    falling = iter(np.arange(10.0, 0.0, -1.0))  # held-out evaluations, each one better
    monkeypatch.setattr(training, "heldout_loss", lambda model, samples, mine=True:
                        float(next(falling)))

    def cfg(steps, **kw):
        return p2p.TrainRunConfig(data=(str(demos),), episodes=2, refit=False,
                                  optim=AffordanceTrainConfig(batch=1, mine_every=0),
                                  plateau=PlateauConfig(max_steps=steps, eval_every=1,
                                                        patience=100), **kw)

    first, more = tmp_path / "first.pt", tmp_path / "more.pt"
    p2p.train_pick2place(cfg(3), first, progress=False)
    a = load_affordance(first)[0].state_dict()
    b = p2p.initial_model(cfg(2, init=str(first))).state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    m = p2p.train_pick2place(cfg(2, init=str(first)), more, progress=False)
    assert m["init"] == {"checkpoint": str(first), "total_steps": 3}
    # the log holds the first run's 3 steps, then 2 numbered on from them
    log = more.with_suffix(".losses.csv")
    assert read_loss_log(log)[:3] == read_loss_log(first.with_suffix(".losses.csv"))
    assert len(read_loss_log(log)) == 5
    assert [s for s, _ in read_heldout_log(log)] == [0, 1, 2, 3, 4, 5]
    # refused: a refit after it, a missing file, other settings, a method that cannot
    with pytest.raises(ValueError, match="--no-refit"):
        p2p.TrainRunConfig(data=(str(demos),), init=str(first))
    with pytest.raises(UserError, match="no such checkpoint"):
        p2p.initial_model(cfg(1, init=str(tmp_path / "none.pt")))
    lonely = tmp_path / "lonely.pt"
    lonely.write_bytes(first.read_bytes())
    with pytest.raises(UserError, match="no loss log beside it"):
        p2p.initial_model(cfg(1, init=str(lonely)))
    with pytest.raises(UserError, match="another task, model or candidates"):
        p2p.initial_model(cfg(1, init=str(first), normals=False))
    capsys.readouterr()
    assert bench_main(["train", "--method", "gt-state", "--task", "block-insertion", "--data",
                       str(demos), "--init", str(first), "--out", str(tmp_path / "g.pt")]) == 2
    assert "drop --init" in capsys.readouterr().err


def test_a_refit_of_an_earlier_search_trains_afresh_for_its_best_step_count(
        demos, shell, tmp_path, capsys, monkeypatch):
    from p2p_bench.methods import pick2place as p2p
    from p2p_bench.methods.trainer import read_heldout_log, read_loss_log
    from p2p_data.errors import UserError
    from p2p_models.pick2place import training
    from p2p_models.pick2place.training import AffordanceTrainConfig
    from p2p_models.plateau import PlateauConfig

    # held-out evaluations after 0, 1, 2, 3 steps: best after 2
    held = iter([9.0, 8.0, 5.0, 7.0])
    monkeypatch.setattr(training, "heldout_loss", lambda model, samples, mine=True:
                        float(next(held)))
    judged = iter([2.0, 1.0] * 2)  # on every episode: the search's weights, the refit's
    monkeypatch.setattr(p2p, "heldout_loss", lambda model, samples, mine=True:
                        next(judged))

    def cfg(**kw):
        kw = {"refit": False, **kw}
        return p2p.TrainRunConfig(data=(str(demos),), episodes=3,
                                  optim=AffordanceTrainConfig(batch=1, mine_every=0,
                                                              lr=kw.pop("lr", 3e-3)),
                                  plateau=PlateauConfig(max_steps=3, eval_every=1,
                                                        patience=100, smooth=1), **kw)

    search, refit = tmp_path / "search.pt", tmp_path / "refit.pt"
    first = p2p.train_pick2place(cfg(), search, progress=False)
    assert first["stop"]["best_step"] == 2 and not first["refit"]
    m = p2p.train_pick2place(cfg(refit=True, refit_of=str(search)), refit, progress=False)
    assert m["stop"] == first["stop"] and m["refit_of"] == str(search)
    assert m["refit_check"] == {"fit": 2.0, "refit": 1.0, "kept": "refit"}
    log = refit.with_suffix(".losses.csv")
    phases = [r["phase"] for r in csv.DictReader(log.open())]
    assert phases.count("refit") == 2  # the search's best step count
    assert phases.count("fit") == phases[:-2].count("fit") == 4  # step -1, then 3 steps
    assert read_heldout_log(log) == read_heldout_log(search.with_suffix(".losses.csv"))
    assert len(read_loss_log(log)) == 2
    # a fresh model: the refit's first step is not the search's weights continued
    a, b = load_affordance(search)[0].state_dict(), load_affordance(refit)[0].state_dict()
    assert any(not torch.equal(a[k], b[k]) for k in a)
    # the true shell's search gives the step count of a refit on the learned shell
    learned = p2p.train_pick2place(cfg(refit=True, refit_of=str(search),
                                       shell_checkpoint=str(shell)), tmp_path / "l.pt",
                                   progress=False)
    assert learned["stop"] == first["stop"] and learned["search_shell"] == "oracle"
    assert load_affordance(tmp_path / "l.pt")[1]["training"]["candidates"]["shell"] == "learned"
    assert len(read_loss_log(tmp_path / "l.losses.csv")) == 2 and m["search_shell"] == "oracle"
    # refused: with --no-refit or --init, another learning rate, a checkpoint that was refit
    with pytest.raises(ValueError, match="drop --init and --no-refit"):
        cfg(refit_of=str(search))
    with pytest.raises(UserError, match="other stores or settings"):
        p2p.train_pick2place(cfg(refit=True, refit_of=str(search), lr=1e-3),
                             tmp_path / "x.pt", progress=False)
    with pytest.raises(UserError, match="not a held-out search of its own"):
        p2p.train_pick2place(cfg(refit=True, refit_of=str(refit)), tmp_path / "y.pt",
                             progress=False)
    with pytest.raises(UserError, match="no such checkpoint"):
        p2p.train_pick2place(cfg(refit=True, refit_of=str(tmp_path / "none.pt")),
                             tmp_path / "z.pt", progress=False)
    capsys.readouterr()
    assert bench_main(["train", "--method", "gt-state", "--task", "block-insertion", "--data",
                       str(demos), "--refit-of", str(search), "--out",
                       str(tmp_path / "g.pt")]) == 2
    assert "drop --refit-of" in capsys.readouterr().err


def test_a_cut_off_evaluation_resumes_after_its_last_finished_episode(tmp_path, monkeypatch):
    import p2p_bench.methods.evaluation as ev

    cfg, out = ev.EvalConfig(method="oracle", setting="id", episodes=3), tmp_path / "rows.csv"
    whole = ev.evaluate(cfg, None, tmp_path / "whole.csv", progress=False)
    assert not ev.journal_path(tmp_path / "whole.csv").exists()  # removed once written
    real, seeds = ev.rollout, []

    def cut_after_two(decider, task, task_cfg, seed, lib):
        if len(seeds) == 2:
            raise KeyboardInterrupt
        seeds.append(seed)
        return real(decider, task, task_cfg, seed, lib)

    monkeypatch.setattr(ev, "rollout", cut_after_two)
    with pytest.raises(KeyboardInterrupt):
        ev.evaluate(cfg, None, out, progress=False)
    assert not out.exists() and len(ev.journal_path(out).read_text().splitlines()) == 3
    with open(ev.journal_path(out), "a") as f:
        f.write('{"method": "ora')  # a line cut off mid-write is not a row
    seeds.clear()
    monkeypatch.setattr(ev, "rollout", lambda *a: seeds.append(a[3]) or real(*a))
    rows = ev.evaluate(cfg, None, out, progress=False)
    assert seeds == [whole[2]["episode_seed"]]  # only the episode the cut run had not run

    def strip(rs):
        return [{k: v for k, v in r.items() if k != "decision_s"} for r in rs]

    assert strip(rows) == strip(whole)
    written = list(csv.DictReader(out.open()))
    assert [(r["episode_seed"], r["success"]) for r in written] == [
        (str(r["episode_seed"]), str(r["success"])) for r in whole]
    assert json.loads(out.with_suffix(".json").read_text())["resumed_episodes"] == 2
    # a journal of another run (here: other episodes) is set aside, not pooled
    ev.journal_path(out).write_text(json.dumps({"eval": "another run"}) + "\n"
                                    + json.dumps(whole[0]) + "\n")
    seeds.clear()
    ev.evaluate(cfg, None, out, progress=False)
    assert len(seeds) == 3 and ev.journal_path(out).with_suffix(".jsonl.stale").exists()


def test_outcome_detail_names_what_was_measured():
    from p2p_bench.methods.evaluation import outcome_detail
    hit = "body 7 hits body 9 at pre-place (0.0443 m)"
    assert outcome_detail({"detail": hit, "strict_success": False, "gripper_contact": ""}) == hit
    moved = {"moved": 0.0307, "turned_deg": 23.62, "strict_success": False,
             "gripper_contact": "gripper touches body 9 while retracting (0.0015 m)"}
    assert outcome_detail(moved) == ("moved 0.0307 m, turned 23.6 deg; gripper touches body 9 "
                                     "while retracting (0.0015 m)")
    ok = {"moved": 0.01, "turned_deg": 1.0, "others_moved": 2e-6, "others_turned_deg": 0.0}
    assert outcome_detail(ok) == "moved 0.0100 m, turned 1.0 deg; others moved 0.0000 m, " \
                                 "turned 0.0 deg"
    assert outcome_detail({}) == ""
