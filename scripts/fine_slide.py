"""How deep the true L-block slides along the demonstration's insertion direction at its
goal pose, and at lateral offsets from it, on reconstructions of three resolutions (block
insertion, live test scenes; no policy).

Per episode, the block's surface (its true mesh, 30,000 points) at the demonstrator's goal
pose, moved across ``a_insert`` by each offset of a (2k+1)^2 grid 1 mm apart, slides along
it to its first contact on a narrow patch rendered from: ``sim``, the simulator itself (the
block moved away); ``fine1.5`` and ``fine2``, the 24 capture poses at 640 x 480 fused at 1.5
and 2 mm voxels (:attr:`p2p_data.tasks.base.Task.seat_capture_scale`); ``coarse4``, the
task's 160 x 120 captures at 4 mm (what the model's views come from). Printed: the stop at
the goal (mm past the true seat; negative: short of it), the deepest stop over the grid and
its offset, the shallowest within 1 mm of the goal, and the deepest on the grid's border.
A reconstruction that resolves the slot lets some offset near the goal reach the seat::

    python scripts/fine_slide.py --setting id --episodes 2
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from p2p_data.camera import Camera, Intrinsics
from p2p_data.geometry import invert_transform
from p2p_data.seeding import episode_seed
from p2p_data.sim.captures import CaptureConfig, capture
from p2p_data.sim.world import SimConfig, SimEnv
from p2p_data.tasks import build_scene, get_task
from p2p_data.tasks.agent_input import from_scene
from p2p_models.object.conversion import contact_depth
from p2p_models.scene.representation import TSDFScene, TSDFSceneConfig
from p2p_models.scene.views import view_pose

TASK, DISTANCE = "block-insertion", 1.5


def slide_grid(depth_fn, pts: np.ndarray, centre: np.ndarray, d: np.ndarray, half: int,
               size: float = 0.12, pixels: int = 480) -> np.ndarray:
    """(2 half + 1)^2 stops (mm past the goal) of ``pts`` (N, 3, world, at the goal) slid
    along ``d`` on ``depth_fn(intrinsics, T_world_cam)``'s patch, offsets 1 mm apart."""
    T = view_pose(centre, d, DISTANCE)
    intr = Intrinsics.from_fov(pixels, pixels,
                               float(np.degrees(2 * np.arctan(size / 2 / DISTANCE))))
    patch = depth_fn(intr, T)
    q = (pts - centre) @ T[:3, :3]
    ray, offs = np.array([0.0, 0, 1]), np.arange(-half, half + 1) / 1000.0
    return 1000 * (np.array([[contact_depth(ray, q + np.array([dx, dy, 0]), patch, intr, 0.0)
                              for dx in offs] for dy in offs]) - DISTANCE)


def report(name: str, g: np.ndarray, half: int, fit_s: float | None) -> str:
    am = np.unravel_index(np.argmax(g), g.shape)
    border = np.r_[g[0], g[-1], g[:, 0], g[:, -1]]
    fit = f"  fit {fit_s:.1f} s" if fit_s is not None else ""
    return (f"  {name:8s} goal {g[half, half]:+6.1f}  deepest {g.max():+6.1f} at "
            f"({am[1] - half:+d},{am[0] - half:+d}) mm  within 1 mm: shallowest "
            f"{g[half - 1:half + 2, half - 1:half + 2].min():+6.1f}  border deepest "
            f"{border.max():+6.1f}{fit}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--setting", default="id", choices=("id", "ood"))
    ap.add_argument("--episodes", type=int, default=2, help="the first N test episodes")
    ap.add_argument("--half", type=int, default=4, help="offsets -half..half mm")
    args = ap.parse_args()
    spec = get_task(TASK)
    cfg = spec.config(args.setting, spec.capture(), SimConfig())
    for i in range(args.episodes):
        with SimEnv(cfg.sim) as env:
            scene = build_scene(env, cfg, episode_seed(0, TASK, "test", i))
            inp = from_scene(scene, TASK)
            env.client.restoreState(scene.saved)
            fine = capture(env, scene.capture_centre, CaptureConfig(width=640, height=480))
            env.client.restoreState(scene.saved)
            att = inp.truth.demonstration()
            pts0 = inp.truth.mesh_world.sample(30000)
            T = att.T_place @ invert_transform(att.T_pick)
            pts = pts0 @ T[:3, :3].T + T[:3, 3]
            centre, d = pts.mean(0), np.asarray(att.a_insert, float)
            env.client.resetBasePositionAndOrientation(scene.target, [5, 5, 5], [0, 0, 0, 1])
            rows = [report("sim", slide_grid(
                lambda intr, Tc: env.render(Camera(intr, Tc, 0.05, 5.0)).depth,
                pts, centre, d, args.half), args.half, None)]
        for name, cap, voxel in (("fine1.5", fine, 0.0015), ("fine2", fine, 0.002),
                                 ("coarse4", inp.captures, 0.004)):
            s, t = TSDFScene(TSDFSceneConfig(voxel_size=voxel, block_count=400000)), time.time()
            s.fit(cap)
            rows.append(report(name, slide_grid(s.render_depth, pts, centre, d, args.half),
                               args.half, time.time() - t))
        print(f"{args.setting} episode {i}: slot normal "
              f"{np.degrees(np.arccos(-d[2])):.0f} degrees from vertical", flush=True)
        print("\n".join(rows), flush=True)


if __name__ == "__main__":
    main()
