"""``p2p-bench report --figures``: success against demos, training curves, affordance maps.

* ``success_vs_demos.png``: Table I's cells, success % against the number of demos (log
  axis) per method, ID solid and OOD dashed, 95% Wilson intervals as error bars; the paper's
  values as hollow markers. Cells without rows are not drawn.
* ``affordance_<table>.png``: like the paper's qualitative figures. For a few test episodes
  (the first of the test split) of a Pick2Place checkpoint in the runs folder (the shelf:
  the checkpoint and shell UNet its fully accessible row was evaluated with, as that row's
  JSON names them: :func:`row_checkpoint`), one row each:
  the first capture, the same camera once the chosen attempt has run (the episode rebuilt
  from its seed and the attempt executed again: the placed object where it came to rest),
  then four insertion views (the chosen one first, framed red), each the
  rendered depth with the best affordance over all grasps (sigmoid of the max logit, colours
  scaled to the episode's range) laid over it, the chosen pixel marked and, on the chosen
  view, the object as the agent placed it (its TSDF's inside voxels at the seated pose,
  white dots); the titles give the outcome.
* ``training_curves.png``: every training cell's loss per optimiser step, from the loss log
  beside its checkpoint (``checkpoints/<table>/<cell>.losses.csv``), one panel per table and
  method (each method's loss on its own scale).

Headless (matplotlib's Agg backend).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import torch

from p2p_bench.methods.pick2place import trained_candidates
from p2p_bench.methods.rollout import Rollout, model_decider, rollout
from p2p_bench.methods.trainer import read_heldout_log, read_loss_log
from p2p_bench.tables.paper import (
    METHOD_LABELS,
    METHOD_ORDER,
    PAPER_TABLES,
)
from p2p_bench.tables.report import Cell
from p2p_data.assets.object_library import ObjectLibrary
from p2p_data.camera import world_to_pixels
from p2p_data.generation.config import GenConfig
from p2p_data.geometry import transform_points
from p2p_data.seeding import episode_seed
from p2p_data.sim.world import SimEnv
from p2p_data.tasks import TaskConfig, attempt_view, build_scene
from p2p_models.checkpoints import load_placer
from p2p_models.object.shell import ShellPredictor
from p2p_models.object.shell_net import LearnedShell
from p2p_models.pick2place.candidates import CandidateConfig
from p2p_models.pick2place.ensemble import PlaceModel


@dataclass(frozen=True)
class Curve:
    """One method and setting of Table I: our success % against demos (computed cells only,
    with their Wilson intervals) and the paper's values at the same counts."""

    method: str
    setting: str
    demos: list[int]
    success: list[float]
    low: list[float]
    high: list[float]
    paper_demos: list[int]
    paper: list[float]


def demo_curves(cells: list[Cell]) -> list[Curve]:
    """The curves of Table I's cells, methods in the paper's order, ID before OOD."""
    table = PAPER_TABLES["block-insertion"]
    by = {(c.method, c.column): c for c in cells if c.table == table.task}
    out = []
    for method in METHOD_ORDER:
        for setting in table.settings:
            pts = [(n, by[(method, table.column(setting, n))]) for n in table.demos
                   if (method, table.column(setting, n)) in by]
            ours = [(n, c) for n, c in pts if c.success_pct is not None]
            out.append(Curve(method, setting, [n for n, _ in ours],
                             [c.success_pct for _, c in ours],  # type: ignore[misc]
                             [c.interval_pct[0] for _, c in ours],  # type: ignore[index]
                             [c.interval_pct[1] for _, c in ours],  # type: ignore[index]
                             [n for n, _ in pts], [c.paper_pct for _, c in pts]))
    return out


def success_vs_demos(cells: list[Cell], path: Path) -> Path:
    """Draw Table I's cells (:func:`demo_curves`) to ``path``."""
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    colours = {m: f"C{k}" for k, m in enumerate(METHOD_ORDER)}
    first = next(iter(PAPER_TABLES["block-insertion"].settings))
    for c in demo_curves(cells):
        style = "-" if c.setting == first else "--"
        if c.demos:
            ax.errorbar(c.demos, c.success, yerr=[np.subtract(c.success, c.low),
                                                  np.subtract(c.high, c.success)],
                        color=colours[c.method], linestyle=style, marker="o", capsize=3,
                        label=f"{METHOD_LABELS[c.method]} {c.setting.upper()}")
        ax.plot(c.paper_demos, c.paper, color=colours[c.method], linestyle="none", marker="s",
                markerfacecolor="none", alpha=0.6)
    ax.plot([], [], "ks", markerfacecolor="none", label="paper")
    demos = list(PAPER_TABLES["block-insertion"].demos)
    ax.set(xscale="log", xticks=demos, xticklabels=[str(n) for n in demos],
           xlabel="demonstrations", ylabel="success (%)", ylim=(-3, 103),
           title="Block insertion: success against demos")
    ax.legend(fontsize=6, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)


@torch.no_grad()
def _best_map(model: PlaceModel, r: Rollout, view: int) -> np.ndarray:
    c = r.choice.candidates
    assert c is not None
    depth = torch.as_tensor(c.depths[view:view + 1], dtype=torch.float32)
    s = torch.sigmoid(model.scores(depth, kernels=model.object(c.grasp_volumes)))[0]
    return np.where(c.depths[view] > 0, s.amax(0).numpy(), np.nan)


def _views(r: Rollout, n: int) -> list[int]:
    c, p = r.choice.candidates, r.choice.placement
    first = p.view if p is not None else 0
    total = len(c.depths)  # type: ignore[union-attr]
    rest = [v for v in np.linspace(0, total, n, endpoint=False).astype(int) if v != first]
    return [first, *rest][:n]


@dataclass(frozen=True, eq=False)
class AffordanceRow:
    """One test episode of the affordance sheet: its rollout, the views drawn (the chosen
    one first) and their best-over-grasps maps (sigmoid, NaN where the view sees nothing)."""

    rollout: Rollout
    views: list[int]
    maps: list[np.ndarray]
    after: np.ndarray | None = None
    """(H, W, 3) uint8: the first capture's camera once the attempt has run; None: no
    attempt."""
    after_reason: str = ""
    """The outcome of that execution (the rollout's, the world being deterministic)."""


def affordance_rows(model: PlaceModel, task: str, setting: str, episodes: int,
                    n_views: int = 4, candidates: CandidateConfig | None = None,
                    shell_predictor: ShellPredictor | None = None) -> list[AffordanceRow]:
    """The first ``episodes`` test episodes decided by ``model`` with ``candidates``
    (default: the task's) on ``shell_predictor``'s shell (default: the candidates'), with
    their maps."""
    task_cfg = GenConfig(task=task, n=1, split="test", setting=setting).task_config()
    cand = candidates or CandidateConfig.for_task(task)
    decider = model_decider(model, cand, shell_predictor=shell_predictor)
    lib = ObjectLibrary("hull")
    rows = []
    for e in range(episodes):
        seed = episode_seed(0, task, "test", e)
        r = rollout(decider, task, task_cfg, seed, lib)
        c = r.choice.candidates
        views = _views(r, n_views) if c is not None and len(c.grasp_volumes) else []
        after, reason = placed_view(r, task_cfg, lib)
        rows.append(AffordanceRow(r, views, [_best_map(model, r, v) for v in views], after,
                                  reason))
    return rows


def placed_view(r: Rollout, task_cfg: TaskConfig, lib: ObjectLibrary
                ) -> tuple[np.ndarray | None, str]:
    """``(rgb (H, W, 3) uint8, reason)``: the rollout's episode rebuilt from its seed and
    its attempt executed again, seen by the first capture's camera at the end; ``(None,
    reason)`` where there was no attempt."""
    if r.choice.attempt is None:
        return None, r.reason
    with SimEnv(task_cfg.sim) as env:
        scene = build_scene(env, task_cfg, r.seed, lib)
        outcome, rgb = attempt_view(scene, r.choice.attempt, r.agent_input.captures.camera(0))
    return rgb, outcome.reason


def placed_pixels(r: Rollout) -> np.ndarray:
    """(N, 2) pixels (u, v) of the chosen view where the agent's model of the object lies
    once placed: its TSDF's inside voxel centres at the seated pose, projected; (0, 2)
    without a placement."""
    c, p = r.choice.candidates, r.choice.placement
    if c is None or p is None:
        return np.zeros((0, 2))
    uv, z = world_to_pixels(transform_points(p.T_world_O, c.tsdf.inside_points()),
                            c.intrinsics, c.views[p.view])
    return uv[z > 0]


def _draw_row(axes: np.ndarray, e: int, row: AffordanceRow) -> None:
    r = row.rollout
    axes[0].imshow(r.agent_input.captures.rgb[0])
    axes[0].set_title(f"test {e}: {r.reason}", fontsize=7,
                      color="green" if r.success else "red")
    if row.after is not None:
        axes[1].imshow(row.after)
    axes[1].set_title(f"after: {row.after_reason}", fontsize=7)
    c, p = r.choice.candidates, r.choice.placement
    if c is not None and not row.views:
        axes[2].set_title("no grasp candidate: no map", fontsize=7)
    lo, hi = (np.nanmin(row.maps), np.nanmax(row.maps)) if row.maps else (0.0, 1.0)
    for j, (v, m) in enumerate(zip(row.views, row.maps, strict=True)):
        ax = axes[2 + j]
        ax.imshow(np.where(c.depths[v] > 0, c.depths[v], np.nan), cmap="gray")
        ax.imshow(m, cmap="jet", alpha=0.55, vmin=lo, vmax=max(hi, lo + 1e-6))
        ax.set_title(f"view {v}", fontsize=7)
        if p is not None and v == p.view:
            uv = placed_pixels(r)
            ax.plot(uv[:, 0], uv[:, 1], "w.", markersize=1, alpha=0.5)
            ax.plot(*p.uv, "w+", markersize=10, mew=2)
            ax.set(xlim=(-0.5, c.depths.shape[2] - 0.5), ylim=(c.depths.shape[1] - 0.5, -0.5))
            for side in ax.spines.values():
                side.set(edgecolor="red", linewidth=3, visible=True)
    for ax in axes:
        ax.set_xticks([])
        ax.set_yticks([])


def draw_affordance_sheet(rows: list[AffordanceRow], title: str, path: Path,
                          n_views: int = 4) -> plt.Figure:
    """Draw the rows (module docstring) to ``path``; the figure, closed."""
    fig, axes = plt.subplots(len(rows), 2 + n_views,
                             figsize=(2.2 * (2 + n_views), 2.0 * len(rows)), squeeze=False)
    for e, row in enumerate(rows):
        _draw_row(axes[e], e, row)
    fig.suptitle(f"Pick2Place affordance maps (best over grasps; blue low, red high, scaled "
                 f"per episode), {title}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return fig


def affordance_sheet(model: PlaceModel, task: str, setting: str, episodes: int,
                     path: Path, n_views: int = 4, candidates: CandidateConfig | None = None,
                     shell_predictor: ShellPredictor | None = None) -> Path:
    """Draw ``episodes`` test episodes' affordance maps (module docstring) to ``path``."""
    rows = affordance_rows(model, task, setting, episodes, n_views, candidates,
                           shell_predictor)
    draw_affordance_sheet(rows, f"{task} {setting} test episodes", path, n_views)
    return Path(path)


def pick2place_checkpoint(runs: Path, table: str) -> Path | None:
    """The runs folder's Pick2Place checkpoint for ``table`` with the most demos, if any."""
    found = sorted((runs / "checkpoints" / table).glob("pick2place*.pt"),
                   key=lambda p: (len(p.stem), p.stem))
    return found[-1] if found else None


def row_checkpoint(runs: Path, table: str, setting: str) -> tuple[Path, Path | None] | None:
    """``(checkpoint, shell UNet or None)`` that the runs folder's Pick2Place row of
    ``table``'s ``setting`` (``rows/<table>/pick2place/<setting>-pick2place-s0.json``) was
    evaluated with, paths as the JSON gives them; None without that row, or where its
    checkpoint or UNet is not there."""
    meta = Path(runs) / "rows" / table / "pick2place" / f"{setting}-pick2place-s0.json"
    if not meta.is_file():
        return None
    d = json.loads(meta.read_text())
    ckpt, shell = d.get("checkpoint"), d.get("eval", {}).get("shell_checkpoint") or None
    if not ckpt or not Path(ckpt).is_file() or (shell and not Path(shell).is_file()):
        return None
    return Path(ckpt), Path(shell) if shell else None


def loss_curves(runs: Path) -> dict[str, dict[str, list[float]]]:
    """Per table, each training cell's loss per step (its checkpoint's loss log,
    :func:`p2p_bench.methods.trainer.write_loss_log`), by cell name."""
    out: dict[str, dict[str, list[float]]] = {}
    for log in sorted((Path(runs) / "checkpoints").glob("*/*.losses.csv")):
        out.setdefault(log.parent.name, {})[log.name.removesuffix(".losses.csv")] = \
            read_loss_log(log)
    return out


def heldout_curves(runs: Path) -> dict[str, dict[str, list[tuple[int, float]]]]:
    """Per table, each cell's held-out losses ``(steps, loss)`` where it has any."""
    out: dict[str, dict[str, list[tuple[int, float]]]] = {}
    for log in sorted((Path(runs) / "checkpoints").glob("*/*.losses.csv")):
        points = read_heldout_log(log)
        if points:
            out.setdefault(log.parent.name, {})[log.name.removesuffix(".losses.csv")] = points
    return out


def cell_method(cell: str) -> str:
    """The method of a training cell's name (``pick2place-n10-s0`` -> ``pick2place``)."""
    return re.sub(r"(-n\d+)?-s\d+$", "", cell)


def training_curves(runs: Path, path: Path) -> plt.Figure | None:
    """Draw every cell's loss against steps, one panel per table and method (each method's
    loss has its own scale: a GT-State NLL goes negative; log scale where all of a panel's
    losses are positive), with held-out losses as markers; None when no checkpoint has a
    loss log."""
    curves, held = loss_curves(runs), heldout_curves(runs)
    panels: dict[tuple[str, str], dict[str, list[float]]] = {}
    for table, cells in curves.items():
        for name, losses in cells.items():
            panels.setdefault((table, cell_method(name)), {})[name] = losses
    if not panels:
        return None
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.4), squeeze=False)
    for ax, ((table, method), cells) in zip(axes[0], panels.items(), strict=True):
        for name, losses in cells.items():
            line, = ax.plot(np.arange(len(losses)), losses, label=name, linewidth=0.8)
            points = held.get(table, {}).get(name)
            if points:
                ax.plot(*zip(*points, strict=True), "o-", color=line.get_color(),
                        markersize=2.5, linewidth=0.6, label=f"{name} held-out")
        positive = all(x > 0 for losses in cells.values() for x in losses)
        ax.set(xlabel="optimiser step", ylabel="loss", title=f"{table}: {method}",
               yscale="log" if positive else "linear")
        ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return fig


def draw_figures(cells: list[Cell], runs: Path, out: Path, episodes: int = 2) -> list[Path]:
    """Every figure the runs folder allows (module docstring); the files written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = [success_vs_demos(cells, out / "success_vs_demos.png")]
    if training_curves(runs, out / "training_curves.png") is not None:
        files.append(out / "training_curves.png")
    for table, setting in (("block-insertion", "id"), ("shelf", "full")):
        ckpt, shell = pick2place_checkpoint(Path(runs), table), None
        if ckpt is None:
            ckpt, shell = row_checkpoint(Path(runs), table, setting) or (None, None)
        if ckpt is not None:
            model, meta = load_placer(ckpt)
            cand, predictor = trained_candidates(table, meta["training"]), None
            if shell is not None:
                cand = replace(cand, shell="learned", shell_checkpoint=str(shell))
                predictor = LearnedShell.from_checkpoint(shell)
            files.append(affordance_sheet(model, table, setting, episodes,
                                          out / f"affordance_{table}.png", candidates=cand,
                                          shell_predictor=predictor))
    return files
