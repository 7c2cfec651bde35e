"""Scratch continuation of runs/tn/block-id-5-overfit.pt: 500 more steps, lr 3e-4, cosine.

Run from the repository root after the 1500-step overfit run (run.log); writes
runs/tn/block-id-5-overfit-ft.pt, which finetune-500.log then replays on the 5 training
scenes. Not the p2p-bench train path.
"""

import time
from pathlib import Path

import numpy as np
import torch

from p2p_bench.transporter_run import collect_samples
from p2p_data.store import open_store
from p2p_models.checkpoints import load_transporter, save_transporter
from p2p_models.heightmap import HeightmapConfig
from p2p_models.transporter_training import action_loss, sample_label

STEPS = 500
store = open_store(Path("datasets/block-insertion-id-train"), mode="r")
hm = HeightmapConfig.for_task("block-insertion")
samples = collect_samples(store, list(range(5)), hm, progress=False)
m, ck = load_transporter(Path("runs/tn/block-id-5-overfit.pt"))
m.train()
opt = torch.optim.Adam(m.parameters(), lr=3e-4)
decay = torch.optim.lr_scheduler.CosineAnnealingLR(opt, STEPS)
rng, parts_seen, start = np.random.default_rng(1), [], time.perf_counter()
for i in range(STEPS):
    s = samples[int(rng.integers(5))]
    loss, parts = action_loss(m, s.image, sample_label(s, m, hm), hm)
    opt.zero_grad()
    loss.backward()
    opt.step()
    decay.step()
    parts_seen.append(list(parts.values()))
    if i % 50 == 49:  # step, mean (pick, place, regress) loss of the last 50 steps, seconds
        print(i + 1, np.round(np.mean(parts_seen[-50:], 0), 4),
              round(time.perf_counter() - start), flush=True)
m.eval()
save_transporter(Path("runs/tn/block-id-5-overfit-ft.pt"), m, ck["seeds"], ck["datasets"],
                 ck["training"], ck["metrics"])
