"""The store schema: depth quantisation, array names, and the dataset card covering them."""

from pathlib import Path

import numpy as np
import pytest

from p2p_data.generation.config import GenConfig
from p2p_data.store.schema import DEPTH_STEP_M, MAX_DEPTH_M, decode_depth, encode_depth, schema

CARD = Path(__file__).resolve().parents[3] / "datasets" / "README.md"


def test_depth_round_trip_is_within_half_a_step():
    depth = np.random.default_rng(0).uniform(0.05, 10.0, (50, 40)).astype(np.float32)
    depth[0, :5] = 0.0
    back = decode_depth(encode_depth(depth))
    assert back.dtype == np.float32
    assert np.abs(back - depth).max() <= DEPTH_STEP_M / 2 + 1e-6  # 0.125 mm: "at most 1 mm"
    assert (back[0, :5] == 0).all()


def test_depth_out_of_range_is_refused():
    with pytest.raises(ValueError, match="far plane"):
        encode_depth(np.array([MAX_DEPTH_M + 0.01]))


def test_schema_names_are_unique_and_attempts_optional():
    shelf = [s.name for s in schema(GenConfig(task="shelf").layout())]
    assert len(shelf) == len(set(shelf)) and not any(n.startswith("attempts/") for n in shelf)
    block = [s.name for s in schema(GenConfig(task="block-insertion").layout())]
    assert "attempts/T_pick" in block and "target/T_world_goal" in block
    explored = schema(GenConfig(task="shelf", attempts=4).layout())
    assert next(s for s in explored if s.name == "attempts/reason").shape == (4,)


def test_the_dataset_card_documents_every_array():
    text = CARD.read_text()
    names = {s.name for t in ("shelf", "block-insertion")
             for s in schema(GenConfig(task=t, attempts=1).layout())}
    missing = sorted(n for n in names if f"`{n}`" not in text)
    assert not missing, f"datasets/README.md does not document {missing}"
