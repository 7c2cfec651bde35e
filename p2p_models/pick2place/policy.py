"""The Pick2Place policy: score every (grasp, insertion direction) pair, rank the placements.

For an episode: K grasps on the object's shell (:mod:`p2p_models.object.grasps`), the object's TSDF
(:mod:`p2p_models.object.tsdf`, in the object view's camera axes) and V insertion views (depth
rendered along each direction ``d``, :mod:`p2p_models.scene.views`). Each grasp fixes how the
object looks in every insertion view (:func:`p2p_models.object.conversion.tsdf_rotation`), so
the
TSDF is rotated and encoded once per grasp and each view once; the model scores all V x K
pairs at once, and every pixel of every map is a candidate placement ``(u, v, R_object,
a_insert)``.

:func:`rank_placements` returns the ``top`` best candidates as full placements (T_pick,
a_insert, T_place, the placed object pose), best first;
a model whose map is its decoder's grid upsampled bilinearly (no ``subpixel``) peaks only
next to a grid node, 4 pixels apart (15 mm at block insertion's views), so each
placement's position is refined within the cell by a parabola through the grid's logits
at the peak and its neighbours along each axis (:func:`refined_pixel`; the placement keeps
the map's pixel as ``uv``); :func:`best_feasible` takes the
first that a constraint accepts (the limited-workspace ball, reachability): the diversity of
solutions is the paper's point.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch

from p2p_data.camera import Intrinsics
from p2p_models.object.conversion import (
    M_GV,
    object_rotation,
    place_from_pixel,
    tsdf_rotation,
)
from p2p_models.object.grasps import Grasp
from p2p_models.object.tsdf import ObjectTSDF, rotate_tsdf
from p2p_models.pick2place.affordance import SCALE, AffordanceModel


@dataclass(frozen=True, eq=False)
class Placement:
    """One candidate: its logit, which view and grasp, the pixel (u, v), and the action."""

    score: float
    view: int
    grasp: int
    uv: tuple[int, int]
    """The map's pixel (the position placed at may lie within its grid cell:
    :func:`refined_pixel`)."""
    a_insert: np.ndarray
    R_object: np.ndarray
    T_pick: np.ndarray
    T_place: np.ndarray
    T_world_O: np.ndarray
    """The object's volume frame (:mod:`p2p_models.object.tsdf`) once placed."""


def grasp_tsdfs(tsdf: ObjectTSDF, grasps: Sequence[Grasp], R_world_C: np.ndarray
                ) -> torch.Tensor:
    """(K, R, R, R): the TSDF as each grasp makes it look in any insertion view."""
    rots = np.stack([tsdf_rotation(g.T_world_G[:3, :3], R_world_C) for g in grasps])
    return rotate_tsdf(torch.from_numpy(tsdf.values),
                       torch.from_numpy(rots).float())


Grids = dict[tuple[int, int], np.ndarray]
"""The decoder grid (h, w) of each (view, grasp) map that a top pixel lies on."""


def _chunk_maps(model: AffordanceModel, d: torch.Tensor, kernels: torch.Tensor,
                with_grid: bool) -> tuple[torch.Tensor, torch.Tensor | None]:
    """(V, K, H, W) maps of views ``d`` (V, H, W) and, ``with_grid`` (a model without
    ``subpixel``), the (V, K, h, w) grids they are upsampled from (each view encoded once
    for both)."""
    if not with_grid:
        return model.scores(d, kernels=kernels), None
    grid = model.scores(d, kernels=kernels, upsample=False)
    return model.upsample(grid, tuple(d.shape[-2:])), grid


@torch.no_grad()
def score_maps(model: AffordanceModel, depths: np.ndarray, kernels: torch.Tensor,
               chunk: int = 16) -> torch.Tensor:
    """(V, K, H, W) logits of every view ``depths`` (V, H, W) (m) with every encoded volume
    ``kernels``, ``chunk`` views at a time: what :func:`rank_placements` scores, made once
    for a decision that ranks several pixel sets (``maps``)."""
    return torch.cat([model.scores(torch.as_tensor(depths[v0:v0 + chunk], dtype=torch.float32),
                                   kernels=kernels)
                      for v0 in range(0, len(depths), chunk)])


def _top_pixels(model: AffordanceModel, depths: np.ndarray, kernels: torch.Tensor, top: int,
                chunk: int, with_grids: bool, pixels: np.ndarray | None = None,
                one_grasp_per_pixel: bool = False, maps: torch.Tensor | None = None
                ) -> tuple[list[tuple[float, int, int, int, int]], Grids]:
    """The ``top`` best (logit, view, grasp, u, v) over all maps, ``chunk`` views at a
    time, and, ``with_grids``, the grids of their maps (:func:`_chunk_maps`); only pixels
    that see something and, given ``pixels`` (V, H, W) or (V, K, H, W) bool (per view, or
    per view and grasp), that it admits; ``one_grasp_per_pixel``: each (view, pixel) only
    with its best-scoring grasp, so the ``top`` are as many places; ``maps`` the views'
    logits if already made (:func:`score_maps`; not with ``with_grids``)."""
    if maps is not None and with_grids:
        raise ValueError("precomputed maps carry no grids: rank them without refine_peak")
    best: list[tuple[float, int, int, int, int]] = []
    grids: Grids = {}
    for v0 in range(0, len(depths), chunk):
        d = torch.as_tensor(depths[v0:v0 + chunk], dtype=torch.float32)
        scores, grid = ((maps[v0:v0 + chunk], None) if maps is not None
                        else _chunk_maps(model, d, kernels, with_grids))
        valid = (d > 0)[:, None]
        if pixels is not None:
            mask = torch.from_numpy(np.asarray(pixels[v0:v0 + chunk], bool))
            valid = valid & (mask[:, None] if mask.dim() == 3 else mask)
        scores = torch.where(valid, scores, torch.full_like(scores, -torch.inf))
        _, k_n, h, w = scores.shape
        if one_grasp_per_pixel:
            scores, which = scores.max(dim=1)  # (V, H, W) each
            vals, idx = torch.topk(scores.flatten(), min(top, scores.numel()))
            picks = [(i // (h * w), int(which.flatten()[i]), i % (h * w))
                     for i in idx.tolist()]
        else:
            vals, idx = torch.topk(scores.flatten(), min(top, scores.numel()))
            picks = [(i // (k_n * h * w), *divmod(i % (k_n * h * w), h * w))
                     for i in idx.tolist()]
        for val, (vi, gi, pix) in zip(vals.tolist(), picks, strict=True):
            if not np.isfinite(val):
                break
            y, x = divmod(pix, w)
            best.append((val, v0 + vi, gi, x, y))
            if grid is not None:
                grids.setdefault((v0 + vi, gi), grid[vi, gi].numpy())
    best = sorted(best, key=lambda t: -t[0])[:top]
    return best, {k: g for k, g in grids.items() if any(k == (b[1], b[2]) for b in best)}


def parabola_peak(left: float, mid: float, right: float) -> float:
    """Where the parabola through (-1, left), (0, mid), (1, right) peaks, within [-0.5,
    0.5]; 0 where it has no maximum (``mid`` not above both neighbours' mean)."""
    curve = left - 2.0 * mid + right
    if not curve < 0:
        return 0.0
    return float(np.clip(0.5 * (left - right) / curve, -0.5, 0.5))


def refined_pixel(model: AffordanceModel, depth: torch.Tensor, kernel: torch.Tensor,
                  uv: tuple[int, int], grid: np.ndarray | None = None) -> tuple[float, float]:
    """The (u, v) (px, fractional) where the map of view ``depth`` (H, W) (m) and one
    encoded volume ``kernel`` (1, M, C, k, k) peaks near its argmax pixel ``uv``: the grid
    node next to ``uv`` moved by :func:`parabola_peak` along each axis, the grid's logits
    (``grid`` (h, w) if already computed) read at the node and its neighbours (module
    docstring); ``uv`` itself for a ``subpixel`` model, which gives every pixel its own
    logit."""
    if model.cfg.subpixel:
        return float(uv[0]), float(uv[1])
    g = grid if grid is not None else model_grid(model, depth, kernel)
    h, w = g.shape
    i = int(np.clip(np.rint((uv[1] + 0.5) / SCALE - 0.5), 0, h - 1))
    j = int(np.clip(np.rint((uv[0] + 0.5) / SCALE - 0.5), 0, w - 1))
    di = parabola_peak(g[i - 1, j], g[i, j], g[i + 1, j]) if 0 < i < h - 1 else 0.0
    dj = parabola_peak(g[i, j - 1], g[i, j], g[i, j + 1]) if 0 < j < w - 1 else 0.0
    return (j + dj + 0.5) * SCALE - 0.5, (i + di + 0.5) * SCALE - 0.5


def model_grid(model: AffordanceModel, depth: torch.Tensor, kernel: torch.Tensor
               ) -> np.ndarray:
    """(h, w): the decoder grid's logits of view ``depth`` (H, W) with one encoded volume."""
    return model.scores(depth[None], kernels=kernel, upsample=False)[0, 0].numpy()


@torch.no_grad()
def rank_placements(model: AffordanceModel, depths: np.ndarray, views: np.ndarray,
                    intr: Intrinsics, grasps: Sequence[Grasp], tsdf: ObjectTSDF,
                    T_world_C: np.ndarray, top: int = 100, clearance: float = 0.005,
                    volumes: torch.Tensor | None = None, chunk: int = 16,
                    kernels: torch.Tensor | None = None, refine_peak: bool = True,
                    pixels: np.ndarray | None = None, one_grasp_per_pixel: bool = False,
                    maps: torch.Tensor | None = None) -> list[Placement]:
    """The ``top`` best placements over ``depths`` (V, H, W) (m) rendered from ``views``
    (V, 4, 4) ``T_world_V``, for ``grasps`` on the object whose TSDF is ``tsdf``, captured by
    the object view at ``T_world_C``; ``volumes`` the grasps' rotated TSDFs and ``kernels``
    their encodings, if already made; with ``refine_peak``, each position refined within
    its grid cell (:func:`refined_pixel`); ``pixels`` (V, H, W) or (V, K, H, W) bool: only
    those ranked (None: every pixel that sees something); ``one_grasp_per_pixel``: each
    (view, pixel) ranked with its best grasp only, so that the ``top`` are as many distinct
    places (the best few hundred of all (view, grasp, pixel) triples can be a few pixels
    with every grasp: the round-10 shelf checkpoint's best 2000 on a test scene were 31
    pixels, each with all 72 grasps); ``maps`` (V, K, H, W) the logits of every view and
    grasp if already made (:func:`score_maps`, without ``refine_peak``): nothing is scored
    again.
    Each grasp's TSDF is encoded once; views are scored ``chunk`` at a time, each encoded
    once (its maps' grids kept for the refinement)."""
    if not grasps:
        return []
    if kernels is None:
        vols = volumes if volumes is not None else grasp_tsdfs(tsdf, grasps,
                                                               T_world_C[:3, :3])
        kernels = model.object(vols)
    T_world_O0 = T_world_C @ tsdf.T_cam_O
    inside = tsdf.inside_points()
    out = []
    refine = refine_peak and not model.cfg.subpixel
    best, grids = _top_pixels(model, depths, kernels, top, chunk, refine, pixels,
                              one_grasp_per_pixel, maps)
    for val, vi, gi, x, y in best:
        T_pick = grasps[gi].T_world_G
        at: tuple[float, float] = (x, y)
        if refine:
            d = torch.as_tensor(depths[vi], dtype=torch.float32)
            at = refined_pixel(model, d, kernels[gi:gi + 1], (x, y), grids[vi, gi])
        T_place, T_world_O = place_from_pixel(at, float(depths[vi, y, x]), intr, views[vi],
                                              T_pick, T_world_O0, inside, clearance)
        R_insert = views[vi][:3, :3] @ M_GV.T
        out.append(Placement(val, vi, gi, (x, y), views[vi][:3, 2].copy(),
                             object_rotation(T_pick[:3, :3], R_insert), T_pick, T_place,
                             T_world_O))
    return out


def best_feasible(placements: Sequence[Placement],
                  feasible: Callable[[Placement], bool]) -> Placement | None:
    """The highest-scoring placement that ``feasible`` accepts, or None."""
    return next((p for p in placements if feasible(p)), None)

