"""Replay the 5 training scenes with a TransporterNet checkpoint (issue 9 overfit check).

Run from the repository root: ``python results/transporter-block-id-5-overfit/replay.py CKPT``
(the demos: ``p2p-gen --task block-insertion --n 5 --setting id``)."""
import sys

from p2p_bench.methods.rollout import rollout
from p2p_bench.methods.transporter import transporter_decider
from p2p_data.generation.config import GenConfig
from p2p_data.store.episodes import open_store, read_arrays
from p2p_models.checkpoints import load_transporter

model, meta = load_transporter(sys.argv[1])
print("metrics", meta["metrics"])
store = open_store("datasets/block-insertion-id-train", mode="r")
cfg = GenConfig(task="block-insertion", n=5, split="train", setting="id").task_config()
solved = 0
for i in range(5):
    seed = int(read_arrays(store, i, ["episode/seed"])["episode/seed"])
    r = rollout(transporter_decider(model, "block-insertion"), "block-insertion", cfg, seed)
    details = r.outcome.details if r.outcome is not None else {}
    print(i, seed, r.reason, {k: round(float(v), 4) for k, v in details.items()
                              if isinstance(v, float)}, flush=True)
    solved += r.success
print("solved", solved, "/ 5")
