"""Can the seat search bring a placement with known errors back onto the slot? (block
insertion, live test scenes, no policy)

Per episode, the demonstrator's own placement (its goal pose, 30 mm short along
``a_insert``) is perturbed by known errors (offsets across the direction in mm, a roll
about it and a tilt of the direction, in degrees), then
:func:`p2p_models.pick2place.seat_search.seat_search` runs on the episode's finer captures
with the modelled object of ``--shell`` (``oracle``: the true shell; ``learned``: the
UNet's) taken as ``--points`` (``swept``: what the object view saw, swept down to the table,
the default; ``shell``: the shell's front and back; ``front``: its front only). Printed per
perturbation: the error before -> after (lateral mm across the demonstrated direction /
rotation degrees), ``(kept)`` where the search left the placement as it was::

    python scripts/seat_recovery.py --setting ood --episodes 3 --shell learned
"""

from __future__ import annotations

import argparse

import numpy as np

from p2p_data.geometry import euler_to_matrix, invert_transform, make_transform
from p2p_data.seeding import episode_seed
from p2p_data.sim.world import SimConfig, SimEnv
from p2p_data.tasks import build_scene, get_task
from p2p_data.tasks.agent_input import from_scene
from p2p_models.object.grasps import thinned
from p2p_models.pick2place.candidates import CandidateConfig, make_candidates
from p2p_models.pick2place.policy import Placement
from p2p_models.pick2place.seat_search import seat_search
from p2p_models.scene.views import view_rotation

TASK = "block-insertion"
SHELL_UNET = "results/cpu/checkpoints/shell_unet.pt"
PERTURBATIONS = {  # offset x, y (mm), roll, tilt x, tilt y (degrees)
    "none": (0, 0, 0, 0, 0), "x3mm": (3, 0, 0, 0, 0), "y3mm": (0, 3, 0, 0, 0),
    "roll3": (0, 0, 3, 0, 0), "tilt3": (0, 0, 0, 3, 0), "mixed": (2, -2, 2, 2, 2)}


def error(T: np.ndarray, G: np.ndarray, d: np.ndarray) -> tuple[float, float]:
    """(mm across ``d``, degrees) from pose ``T`` to ``G`` (4, 4)."""
    e = view_rotation(d).T @ (T[:3, 3] - G[:3, 3])
    R = T[:3, :3] @ G[:3, :3].T
    return (float(np.hypot(e[0], e[1]) * 1000),
            float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))))


def perturbed(T_goal_O: np.ndarray, T_place: np.ndarray, T_pick: np.ndarray, d: np.ndarray,
              ox: float, oy: float, roll: float, tx: float, ty: float) -> Placement:
    R_P = view_rotation(d)
    Rz = euler_to_matrix((0.0, 0.0, np.radians(roll)))
    F = R_P @ euler_to_matrix(np.radians((tx, ty, 0.0)))
    T_O = make_transform(F @ Rz @ R_P.T @ T_goal_O[:3, :3],
                         T_goal_O[:3, 3] + R_P @ np.array([ox, oy, -30.0]) / 1000)
    return Placement(0.0, 0, 0, (0, 0), F[:, 2].copy(), np.eye(3), T_pick,
                     T_O @ invert_transform(T_goal_O) @ T_place, T_O)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--setting", default="ood", choices=("id", "ood"))
    ap.add_argument("--episodes", type=int, default=3, help="the first N test episodes")
    ap.add_argument("--shell", default="learned", choices=("oracle", "learned"))
    ap.add_argument("--shell-checkpoint", default=SHELL_UNET)
    ap.add_argument("--points", default="swept", choices=("swept", "shell", "front"))
    args = ap.parse_args()
    spec = get_task(TASK)
    cfg = spec.config(args.setting, spec.capture(), SimConfig())
    learned = {"shell": "learned", "shell_checkpoint": args.shell_checkpoint}
    cand = CandidateConfig.for_task(TASK, hide_support=True, view_on_content=True,
                                    **(learned if args.shell == "learned" else {}))
    for i in range(args.episodes):
        with SimEnv(cfg.sim) as env:
            inp = from_scene(build_scene(env, cfg, episode_seed(0, TASK, "test", i)), TASK)
            demo = inp.truth.demonstration()
        c = make_candidates(inp, cand, np.random.default_rng(0), with_picks=False)
        if args.points != "swept":
            front, back = c.shell.points("world")
            pts = front if args.points == "front" else np.concatenate([front, back])
            T = invert_transform(c.T_world_C @ c.tsdf.T_cam_O)
            c.__dict__["seat_points"] = thinned(pts @ T[:3, :3].T + T[:3, 3], 0.001)
        T_goal_O = demo.T_place @ invert_transform(demo.T_pick) @ c.T_world_C @ c.tsdf.T_cam_O
        d = np.asarray(demo.a_insert, float)
        out = []
        for name, pert in PERTURBATIONS.items():
            p = perturbed(T_goal_O, demo.T_place, demo.T_pick, d, *pert)
            q = seat_search(p, c, 0.005, c.press)
            (b0, b1), (a0, a1) = error(p.T_world_O, T_goal_O, d), error(q.T_world_O, T_goal_O, d)
            out.append(f"{name} {b0:.1f}/{b1:.1f}->{a0:.1f}/{a1:.1f}"
                       + (" (kept)" if q is p else ""))
        print(f"{args.setting} {args.shell} shell, {args.points} points, episode {i}: "
              + "  ".join(out), flush=True)


if __name__ == "__main__":
    main()
