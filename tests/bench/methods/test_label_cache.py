"""A store's labels kept on disk: read back for the same store and settings, made again
for any other."""

from types import SimpleNamespace

import torch

from p2p_bench.methods import label_cache
from p2p_bench.methods.label_cache import cached, label_key


def _store(sha="abc", committed=(0, 1), by=""):
    st = SimpleNamespace(attrs={"config_sha256": sha, **({"attempts_by": by} if by else {})})
    st.committed = {i: {} for i in committed}
    return st


def test_labels_are_made_once_for_the_same_store_and_settings(tmp_path, monkeypatch):
    monkeypatch.setattr(label_cache, "committed_episodes", lambda st: st.committed)
    made = []

    def make():
        made.append(1)
        return {"samples": [torch.arange(3.0)], "episodes": 2}

    first = cached(tmp_path, _store(), {"seed": 0}, make)
    again = cached(tmp_path, _store(), {"seed": 0}, make)
    assert len(made) == 1 and again["episodes"] == 2
    assert torch.equal(again["samples"][0], first["samples"][0])
    assert not list(tmp_path.glob("*.part"))  # written aside, then renamed


def test_any_change_of_store_or_settings_names_another_entry(monkeypatch):
    monkeypatch.setattr(label_cache, "committed_episodes", lambda st: st.committed)
    base = label_key(_store(), {"seed": 0})
    assert base == label_key(_store(), {"seed": 0})
    others = {label_key(_store(), {"seed": 1}), label_key(_store(sha="abd"), {"seed": 0}),
              label_key(_store(committed=(0,)), {"seed": 0}),
              label_key(_store(by="pick2place 123"), {"seed": 0})}
    assert base not in others and len(others) == 4


def test_the_training_seed_names_another_labelling_only_where_demonstrations_use_it():
    from p2p_bench.methods.pick2place import TrainRunConfig, _label_settings

    def settings(task, seed):
        return _label_settings(TrainRunConfig(task=task, data=("store",), seed=seed))

    # a shelf attempt's label draws nothing from the seed: models of several seeds share one
    assert settings("shelf", 0) == settings("shelf", 1)
    # a demonstration's negatives are drawn from it
    assert settings("block-insertion", 0) != settings("block-insertion", 1)
