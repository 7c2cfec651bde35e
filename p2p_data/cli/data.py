"""``p2p-data``: inspect, verify, export and show episode stores."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from p2p_data.cli.common import run
from p2p_data.config import from_dict
from p2p_data.errors import UserError
from p2p_data.generation.config import GenConfig
from p2p_data.sim.captures import CaptureSet
from p2p_data.store.episodes import committed_episodes, open_store
from p2p_data.store.inspection import format_info, store_info, verify_store
from p2p_data.viz.episode_sheet import episode_sheet, grid_sheet

PROG = "p2p-data"


STORE_HELP = "store written by p2p-gen: a folder or an fsspec URL (s3://bucket/prefix)"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="Inspect pick2place episode stores.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    info = sub.add_parser("info", help="task, split, schema, episodes, sizes, arrays",
                          description="Print what a store holds: task, split, schema version, "
                                      "committed episodes, size on disk, and per array its "
                                      "shape, dtype and stored bytes.")
    info.add_argument("path", help=STORE_HELP)
    info.add_argument("--json", action="store_true", help="one JSON object instead of text")
    verify = sub.add_parser("verify", help="decode every committed episode, check checksums",
                            description="Decode every committed episode and compare each "
                                        "array's CRC-32 with its commit marker. Exit 0 when "
                                        "sound, 1 naming each bad episode otherwise.")
    verify.add_argument("path", help=STORE_HELP)
    export = sub.add_parser("export", help="write an episode's captures as transforms.json",
                            description="Write one episode's captures as a nerfstudio / "
                                        "instant-ngp transforms.json folder (RGB PNGs, depth "
                                        "PNGs in mm, OpenGL camera-to-world poses).")
    export.add_argument("path", help=STORE_HELP)
    export.add_argument("--episode", type=int, default=0, help="committed episode number")
    export.add_argument("--out", type=Path, required=True, help="output folder")
    show = sub.add_parser("show", help="an episode as one picture (PNG), or a grid of episodes",
                          description="Draw one episode's captures (RGB and depth), its "
                                      "object view, and one capture with the target box and "
                                      "the stored placements projected into it; or, with "
                                      "--grid N, the first capture of N episodes. Headless.")
    show.add_argument("path", help=STORE_HELP)
    show.add_argument("--episode", type=int, default=0, help="committed episode index")
    show.add_argument("--grid", type=int, metavar="N",
                      help="instead: the first capture of the first N committed episodes")
    show.add_argument("--out", type=Path, help="PNG to write (default: <store>-episode-I.png "
                      "or <store>-grid-N.png in the current folder)")
    return p


def index_ranges(indices: list[int]) -> str:
    """Sorted indices as compact ranges: ``[2, 3, 4, 9]`` -> ``"2-4, 9"``."""
    runs: list[list[int]] = []
    for i in sorted(indices):
        if runs and i == runs[-1][1] + 1:
            runs[-1][1] = i
        else:
            runs.append([i, i])
    return ", ".join(str(a) if a == b else f"{a}-{b}" for a, b in runs)


def _verify(path: Path) -> int:
    report = verify_store(path)
    for index, problems in sorted(report.bad.items()):
        print(f"episode {index}: BAD: {'; '.join(problems)}")
    for marker in report.damaged_markers:
        print(f"damaged commit marker {marker} (its shard counts as uncommitted)")
    tail = (f"; {len(report.uncommitted)} episodes not committed: "
            f"{index_ranges(report.uncommitted)} (finish with p2p-gen ... --resume)"
            if report.uncommitted else "")
    verdict = "OK" if report.ok else f"{len(report.bad)} bad episodes"
    print(f"{path}: {report.checked} committed episodes checked, {verdict}{tail}")
    return 0 if report.ok else 1


def _export(path: Path, episode: int, out: Path) -> int:
    from p2p_data.interop.transforms_json import export_captures
    from p2p_data.store.dataset import EpisodeDataset  # torch: only for this command

    ds = EpisodeDataset(path, keys=["captures/rgb", "captures/depth", "captures/T_world_cam"])
    if not 0 <= episode < len(ds):
        raise UserError(f"{path}: episode {episode} out of range ({len(ds)} committed)")
    item = ds[episode]
    cap = from_dict(GenConfig, ds.config).capture
    captures = CaptureSet(rgb=item["captures/rgb"].numpy(), depth=item["captures/depth"].numpy(),
                          seg=np.zeros(item["captures/depth"].shape, np.int32),
                          intrinsics=cap.intrinsics, T_world_cam=item["captures/T_world_cam"]
                          .numpy(), near=cap.near, far=cap.far, renderer=ds.attrs["renderer"])
    print(f"wrote {export_captures(captures, out)}")
    return 0


def _show(args: argparse.Namespace) -> int:
    store = open_store(args.path, mode="r")
    episodes = committed_episodes(store)
    if not episodes:
        raise UserError(f"{store.path} has no committed episode to show")
    if args.grid is not None:
        if args.grid < 1:
            raise UserError(f"--grid must be >= 1, got {args.grid}")
        out = args.out or Path(f"{store.path.name}-grid-{args.grid}.png")
        path = grid_sheet(store, sorted(episodes)[:args.grid], out)
    else:
        if args.episode not in episodes:
            raise UserError(f"episode {args.episode} is not committed in {store.path} "
                            f"(committed: {index_ranges(list(episodes))})")
        out = args.out or Path(f"{store.path.name}-episode-{args.episode}.png")
        path = episode_sheet(store, args.episode, episodes[args.episode], out)
    print(f"wrote {path}")
    return 0


def _handle(args: argparse.Namespace) -> int:
    if args.command == "show":
        return _show(args)
    if args.command == "export":
        return _export(args.path, args.episode, args.out)
    if args.command == "info":
        info = store_info(args.path)
        print(json.dumps(info, indent=2) if args.json else format_info(info))
        return 0
    return _verify(args.path)


def main(argv: Sequence[str] | None = None) -> int:
    return run(PROG, build_parser(), _handle, argv)


if __name__ == "__main__":
    sys.exit(main())
