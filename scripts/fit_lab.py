"""Train Pick2Place on stored demonstrations and score its choices, without simulation.

The loop of ``p2p-bench train`` without the held-out plateau (``train_affordance`` with
hard-negative mining every ``mine_every`` steps, on every labelled map of the first
``--train`` episodes), stopping at each of ``--evals`` step counts to decide the training
episodes and ``--proxy`` further episodes of the same store (never trained on) and compare
each choice with the demonstration's goal (``scripts/choice_errors.py``'s measure). A
quick check that a change to the model or its training moves the "own training scenes"
rung, before a full ``p2p-bench train`` / ``evaluate``::

    python scripts/fit_lab.py /tmp/block-train --evals 300 --model '{"focal_px": 103.923}'

(``--model``: AffordanceConfig fields as JSON; the object volume's resolution is the
task's; ``--candidates``: CandidateConfig fields changed from the task's, JSON, e.g.
``'{"view_on_content": true}'``; ``--optim``: AffordanceTrainConfig fields, e.g.
``'{"lr": 0.001}'``.)
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).parent))
from choice_errors import TASK, _Anywhere, errors

from p2p_bench.methods.pick2place import DATA_STREAM, TrainRunConfig, _demo_samples
from p2p_bench.methods.rollout import decide
from p2p_bench.methods.trainer import open_training_data, seeded
from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.geometry import invert_transform
from p2p_data.store.episodes import read_arrays
from p2p_data.tasks.agent_input import from_store
from p2p_models.pick2place import training as T
from p2p_models.pick2place.affordance import AffordanceConfig, AffordanceModel
from p2p_models.pick2place.candidates import CandidateConfig, make_candidates

CANDIDATES: dict = {}
"""CandidateConfig fields changed from the task's (``--candidates``)."""


def candidates() -> CandidateConfig:
    return CandidateConfig.for_task(TASK, **CANDIDATES)


def load(store, idxs, cfg):
    """Each episode's candidates, labelled samples, goal (volume frame) and demo direction."""
    lib, out = ObjectLibrary("hull"), []
    for i in idxs:
        inp = from_store(store, i, lib)
        c = make_candidates(inp, candidates(), np.random.default_rng([inp.seed, DATA_STREAM]))
        a = read_arrays(store, i, [k for k in store.arrays if k.startswith("attempts/")])
        T0 = inp.truth.T_world_object0
        samples = _demo_samples(c, a, T0, cfg, np.random.default_rng([cfg.seed, i, DATA_STREAM]))
        T_placed = a["attempts/T_place"][0] @ invert_transform(a["attempts/T_pick"][0]) @ T0
        goal = T_placed @ invert_transform(T0) @ c.T_world_C @ c.tsdf.T_cam_O
        out.append({"i": i, "c": c, "samples": samples or [], "goal": goal,
                    "d": a["attempts/a_insert"][0]})
    return out


def score(model, episodes, cfg, tag):
    errs = []
    for e in episodes:
        p, _, _ = decide(model, e["c"], _Anywhere(), np.random.default_rng(0),
                         refine_cfg=candidates().refine)
        errs.append(errors(p, e["goal"], e["d"]) if p else {"dir": 180, "rot": 180, "lat": 1e3})
    ok = sum(r["rot"] <= 4 and r["lat"] <= 3 for r in errs)
    med = {k: float(np.median([r[k] for r in errs])) for k in ("dir", "rot", "lat")}
    print(f"[{tag}] {ok}/{len(errs)} within 4 degrees and 3 mm; median direction "
          f"{med['dir']:.1f} deg, orientation {med['rot']:.1f} deg, lateral {med['lat']:.1f} mm",
          flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("store")
    ap.add_argument("--train", type=int, default=10)
    ap.add_argument("--proxy", default="50:60", help="a:b, episodes not trained on")
    ap.add_argument("--ood", default="", help="a store of other demonstrations to score too "
                    "(e.g. OOD test episodes: p2p-gen --setting ood --split test)")
    ap.add_argument("--ood-episodes", default="0:10", help="a:b, the --ood store's episodes")
    ap.add_argument("--evals", default="300", help="comma-separated step counts")
    ap.add_argument("--save", default="", help="write the model's state dict here at the end")
    ap.add_argument("--model", default="{}", help="AffordanceConfig fields, JSON")
    ap.add_argument("--candidates", default="{}", help="CandidateConfig fields, JSON")
    ap.add_argument("--optim", default="{}", help="AffordanceTrainConfig fields, JSON")
    args = ap.parse_args()
    CANDIDATES.update(json.loads(args.candidates))
    cfg = TrainRunConfig(task=TASK, data=(args.store,))
    store = open_training_data([args.store], TASK, -1).stores[0]
    a, b = (int(x) for x in args.proxy.split(":"))
    train, proxy = load(store, range(args.train), cfg), load(store, range(a, b), cfg)
    samples = [s for e in train for s in e["samples"]]
    other = []
    if args.ood:
        a, b = (int(x) for x in args.ood_episodes.split(":"))
        other = load(open_training_data([args.ood], TASK, -1).stores[0], range(a, b), cfg)
    mcfg = replace(AffordanceConfig(**json.loads(args.model)),
                   tsdf_resolution=cfg.candidates().tsdf.resolution)
    model = seeded(0, lambda: AffordanceModel(mcfg))
    ocfg = T.AffordanceTrainConfig(**json.loads(args.optim))
    rng, done, start = np.random.default_rng(0), 0, time.time()
    mine = T.mining(model, samples, ocfg.mine_every)
    for upto in (int(x) for x in args.evals.split(",")):
        base = done
        losses = T.train_affordance(model, samples, replace(ocfg, steps=upto - done), rng,
                                    stop=lambda k, base=base: mine(base + k))
        done = upto
        means = [f"{np.mean(losses[i:i + 50]):.2f}" for i in range(0, len(losses), 50)]
        print(f"step {done}: loss {np.mean(losses[-50:]):.3f} (50-step means since step "
              f"{base}: {' '.join(means)}), {done / (time.time() - start):.2f} steps/s",
              flush=True)
        score(model, train, cfg, f"train@{done}")
        score(model, proxy, cfg, f"proxy@{done}")
        if other:
            score(model, other, cfg, f"ood@{done}")
    if args.save:
        torch.save({"config": mcfg, "state": model.state_dict()}, args.save)


if __name__ == "__main__":
    main()
