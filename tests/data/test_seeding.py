"""Episode seeds: pure, split-disjoint, order- and worker-independent."""

import pytest

from p2p_data.seeding import episode_rng, episode_seed, split_of_seed


def test_seed_is_a_pure_function_of_its_inputs():
    assert episode_seed(0, "shelf", "train", 5) == episode_seed(0, "shelf", "train", 5)
    forward = [episode_seed(3, "shelf", "test", i) for i in range(50)]
    backward = [episode_seed(3, "shelf", "test", i) for i in reversed(range(50))][::-1]
    assert forward == backward


def test_train_and_test_seeds_never_overlap():
    train = {episode_seed(0, "block-insertion", "train", i) for i in range(5000)}
    test = {episode_seed(0, "block-insertion", "test", i) for i in range(5000)}
    assert len(train) == len(test) == 5000
    assert not train & test
    assert all(s % 2 == 0 for s in train) and all(s % 2 == 1 for s in test)
    assert {split_of_seed(s) for s in train} == {"train"}


def test_every_input_changes_the_seed():
    base = episode_seed(0, "shelf", "train", 0)
    assert episode_seed(1, "shelf", "train", 0) != base
    assert episode_seed(0, "block-insertion", "train", 0) != base
    assert episode_seed(0, "shelf", "train", 1) != base
    assert 0 <= base < 2**63


def test_known_value_is_stable_across_releases():
    # A stored dataset's seeds must stay reproducible: this value is pinned on purpose.
    assert episode_seed(0, "primitives", "train", 0) == 6086520012806843452


def test_rng_streams_are_reproducible():
    s = episode_seed(0, "shelf", "train", 0)
    assert episode_rng(s).random(3).tolist() == episode_rng(s).random(3).tolist()


def test_bad_inputs():
    with pytest.raises(ValueError, match="split"):
        episode_seed(0, "shelf", "val", 0)
    with pytest.raises(ValueError, match=">= 0"):
        episode_seed(-1, "shelf", "train", 0)
