"""scripts/topk_study.py's summary: the scenes whose best k placements held a success."""

import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "topk_study.py"


def _module():
    spec = importlib.util.spec_from_file_location("topk_study", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_summary_counts_scenes_by_the_rank_of_their_first_success():
    rows = [{"episode": 0, "rank": 0, "success": 1, "reason": "success"},
            {"episode": 0, "rank": 1, "success": 0, "reason": "collision"},
            {"episode": 1, "rank": 0, "success": 0, "reason": "collision"},
            {"episode": 1, "rank": 3, "success": 1, "reason": "success"},
            {"episode": 2, "rank": 0, "success": 0, "reason": "unstable"},
            {"episode": 3, "rank": -1}]  # nothing to try
    text = _module().summary(rows)
    assert text.splitlines()[0] == "4 scenes, 5 attempts, 2 succeeded"
    assert "k=1: 1/4, k=3: 1/4, k=5: 2/4, k=10: 2/4" in text
    assert text.splitlines()[2] == "outcomes: collision 2, success 2, unstable 1"
