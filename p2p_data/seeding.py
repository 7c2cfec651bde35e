"""Episode seeds: a pure function of (base seed, task, split, episode index).

Episode i's seed never depends on how many workers generate a dataset or in which order.
Train and test seeds never overlap: a train seed is even, a test seed odd (as in Ravens), and
the rest of its 63 bits come from ``numpy.random.SeedSequence`` over the four inputs, with the
task and split names hashed by SHA-256 (Python's ``hash`` differs between processes).
"""

from __future__ import annotations

import hashlib

import numpy as np

SPLITS = ("train", "test")


def _name_code(name: str) -> int:
    return int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "little")


def episode_seed(base_seed: int, task: str, split: str, index: int) -> int:
    """The seed of episode ``index`` of ``task``'s ``split``: a 63-bit int, even for train."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    if base_seed < 0 or index < 0:
        raise ValueError(f"base seed and episode index must be >= 0, got {base_seed}, {index}")
    entropy = [int(base_seed), _name_code(task), _name_code(split), int(index)]
    word = int(np.random.SeedSequence(entropy).generate_state(1, dtype=np.uint64)[0])
    word &= (1 << 63) - 1
    return (word & ~1) | SPLITS.index(split)


def episode_rng(seed: int) -> np.random.Generator:
    """The Generator an episode draws everything from."""
    return np.random.default_rng(seed)


def split_of_seed(seed: int) -> str:
    """Which split an episode seed belongs to."""
    return SPLITS[seed & 1]
