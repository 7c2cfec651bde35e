"""Execute a Pick2Place checkpoint's best few distinct placements in each shelf scene, with
what the agent's own perception says of each: ``python scripts/topk_study.py --checkpoint
results/cpu/trials/shelf/round-10/pick2place.pt --shell-checkpoint
results/cpu/checkpoints/shell_unet-fill70.pt --split train --seed 1000 --episodes 32 --top 10
--out study.jsonl``.

Per scene: the candidates as evaluation makes them (learned shell); the model's placements
ranked over the pixels evaluation ranks (:func:`p2p_bench.methods.rollout.ranked_pixels`:
the target region's, on its floor; ``--anywhere``: all the region's), kept where still in
the region once seated and at least ``--apart-px`` from a better one of the same view and
grasp (as the trials' greedy attempts); the first ``--top`` executed from the scene's saved
state. Each row: scene, rank, logit, outcome, its details, and the placement's clearances
from the perceived scene (the fused TSDF's zero-level mesh) measured on the object as
modelled (its TSDF's inside voxels): ``clear_end`` at the seated pose, ``clear_path`` along
the insertion path (every 1 cm of the 0.15 m back-off), each also over the points more than
1 cm above the target region's floor (``*_above``), and ``lift``, the modelled object's
lowest point above that floor. A scene without any placement gets one row of rank -1. A
rerun appends only the scenes not yet in ``--out``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from p2p_bench.methods.rollout import (
    POLICY_STREAM,
    REGION_TOP,
    admissible,
    in_region,
    ranked_pixels,
)
from p2p_bench.methods.trials import ranked_distinct
from p2p_data.generation.config import GenConfig
from p2p_data.geometry import transform_points
from p2p_data.seeding import episode_seed
from p2p_data.sim.attempt import Attempt
from p2p_data.sim.world import SimEnv
from p2p_data.tasks import build_scene, run_attempt
from p2p_data.tasks.agent_input import from_scene
from p2p_models.checkpoints import load_affordance
from p2p_models.object.shell_net import LearnedShell
from p2p_models.pick2place.candidates import CandidateConfig, Candidates, make_candidates
from p2p_models.pick2place.labels import CLEARANCE
from p2p_models.pick2place.policy import Placement
from p2p_models.pick2place.seating import seat


def clearances(c: Candidates, p: Placement, floor_z: float, backoff: float = 0.15
               ) -> dict[str, float]:
    """The placement's clearances (m) from the perceived scene (module docstring)."""
    import open3d.core as o3c

    pts = transform_points(p.T_world_O, c.tsdf.inside_points())
    if len(pts) > 3000:
        pts = pts[np.linspace(0, len(pts) - 1, 3000).astype(int)]
    above = pts[:, 2] > floor_z + 0.01
    rays = c.scene._rays

    def dist(q: np.ndarray) -> np.ndarray:
        return rays.compute_distance(o3c.Tensor(q.astype(np.float32))).numpy()

    end = dist(pts)
    path = np.min([dist(pts - s * p.a_insert) for s in np.arange(0.01, backoff + 1e-9, 0.01)],
                  axis=0)
    return {"clear_end": float(end.min()), "clear_path": float(path.min()),
            "clear_end_above": float(end[above].min()) if above.any() else float("inf"),
            "clear_path_above": float(path[above].min()) if above.any() else float("inf"),
            "lift": float(pts[:, 2].min() - floor_z)}


def study_scene(model, predictor, shell_path: Path, gen: GenConfig, task_cfg, lib,
                seed: int, top: int, apart_px: int, floor: bool = True,
                seat_margin: float = 0.0) -> list[dict]:
    rng = np.random.default_rng([seed, POLICY_STREAM])
    rows = []
    with SimEnv(task_cfg.sim) as env:
        scene = build_scene(env, task_cfg, seed, lib)
        inp = from_scene(scene, gen.task)
        cand = CandidateConfig.for_task(gen.task, shell="learned",
                                        shell_checkpoint=str(shell_path))
        c = make_candidates(inp, cand, rng, predictor)
        c = dataclasses.replace(c, seat_gap=c.seat_gap + seat_margin,
                                places_on_floor=c.places_on_floor and floor)
        region = inp.target_region
        ws, inside = admissible(scene.workspace), in_region(c, region)
        floor_z = float(region.corners()[:, 2].min())
        ranked = ranked_distinct(model, c, in_region(c, region, swept=True), REGION_TOP,
                                 apart_px, ranked_pixels(c, region))
        for p in ranked:
            if len(rows) == top:
                break
            s = seat(p, c, CLEARANCE, c.press)
            if not (ws(s) and inside(s)):
                continue
            o = run_attempt(scene, Attempt(s.T_pick, s.a_insert, s.T_place))
            rows.append({"seed": seed, "rank": len(rows), "logit": p.score, "view": p.view,
                         "grasp": p.grasp, "uv": list(p.uv), "success": int(o.reward),
                         "reason": o.reason,
                         "details": {k: (v if isinstance(v, (int, float, str, bool)) else
                                         str(v)) for k, v in o.details.items()},
                         **clearances(c, s, floor_z)})
    return rows


def summary(rows: list[dict]) -> str:
    """One line per measure over a study's rows: scenes, attempts and their successes, the
    scenes whose best 1, 3, 5 and 10 held a success (1: the model's own choice), and the
    attempts' outcomes."""
    by: dict[int, list[dict]] = {}
    for r in rows:
        by.setdefault(r["episode"], []).append(r)
    tried = [r for r in rows if r["rank"] >= 0]
    within = {k: sum(any(r["success"] for r in s if 0 <= r["rank"] < k) for s in by.values())
              for k in (1, 3, 5, 10)}
    reasons: dict[str, int] = {}
    for r in tried:
        reasons[r["reason"]] = reasons.get(r["reason"], 0) + 1
    return (f"{len(by)} scenes, {len(tried)} attempts, {sum(r['success'] for r in tried)} "
            f"succeeded\nscenes with a success within the best k: "
            + ", ".join(f"k={k}: {n}/{len(by)}" for k, n in within.items())
            + "\noutcomes: " + ", ".join(f"{k} {v}" for k, v in
                                         sorted(reasons.items(), key=lambda kv: (-kv[1], kv[0]))))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", type=Path)
    ap.add_argument("--shell-checkpoint", type=Path)
    ap.add_argument("--split", default="train")
    ap.add_argument("--seed", type=int, default=1000)
    ap.add_argument("--episodes", type=int, default=32)
    ap.add_argument("--top", type=int, default=10)
    ap.add_argument("--apart-px", type=int, default=6)
    ap.add_argument("--anywhere", action="store_true",
                    help="rank every region pixel, not only the floor's (places_on_floor)")
    ap.add_argument("--seat-margin", type=float, default=0.0,
                    help="extra gap (m) seating leaves short of the expected contact")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--summary", action="store_true",
                    help="print the summary of --out's rows and run nothing")
    a = ap.parse_args()
    if a.summary:
        print(summary([json.loads(line) for line in a.out.read_text().splitlines() if line]))
        return
    if a.checkpoint is None or a.shell_checkpoint is None:
        ap.error("--checkpoint and --shell-checkpoint are needed to run a study")
    model = load_affordance(a.checkpoint)[0]  # only now: --summary needs no checkpoint
    predictor = LearnedShell.from_checkpoint(a.shell_checkpoint)
    gen = GenConfig(task="shelf", n=a.episodes, split=a.split, setting="full", seed=a.seed)
    task_cfg = gen.task_config()
    lib = gen.task_spec.library(task_cfg)
    done = set()
    if a.out.exists():
        done = {json.loads(line)["seed"] for line in a.out.read_text().splitlines() if line}
    for i in range(a.episodes):
        seed = episode_seed(a.seed, "shelf", a.split, i)
        if seed in done:
            continue
        rows = study_scene(model, predictor, a.shell_checkpoint, gen, task_cfg, lib, seed,
                           a.top, a.apart_px, not a.anywhere,
                           a.seat_margin)
        with a.out.open("a") as f:
            for r in rows or [{"seed": seed, "rank": -1}]:  # -1: nothing to try
                f.write(json.dumps({"episode": i, **r}) + "\n")
        wins = sum(r["success"] for r in rows)
        print(f"episode {i}: {len(rows)} tried, {wins} succeeded; first "
              f"{rows[0]['reason'] if rows else 'none'}", flush=True)


if __name__ == "__main__":
    main()
