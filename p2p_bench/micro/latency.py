"""Benchmark: Pick2Place decision latency, scoring every (view, orientation) pair at once.

Random inputs of the real sizes (16 views of 120 x 160 px, 72 rotated 32^3 TSDFs) through
the untrained :class:`p2p_models.pick2place.affordance.AffordanceModel` (weights do not change the
cost), under ``torch.no_grad`` on the CPU: total time of ``scores`` (best of ``repeats``),
the split into its stages, and the process's peak resident memory.
"""

from __future__ import annotations

import resource
from dataclasses import dataclass

import torch

from p2p_bench.micro.timing import best_of
from p2p_models.pick2place.affordance import AffordanceModel, view_inputs


@dataclass(frozen=True)
class LatencyResult:
    views: int
    orientations: int
    seconds: float
    stages: dict[str, float]
    peak_rss_mib: float


@torch.no_grad()
def run_latency_bench(views: int = 16, orientations: int = 72, height: int = 120,
                      width: int = 160, repeats: int = 3, seed: int = 0) -> LatencyResult:
    gen = torch.Generator().manual_seed(seed)
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        model = AffordanceModel().eval()
    depth = torch.rand(views, height, width, generator=gen) + 0.5
    tsdfs = torch.rand(orientations, 32, 32, 32, generator=gen) * 2 - 1
    model.scores(depth[:1], tsdfs[:1])  # warm-up
    total, _ = best_of(lambda: model.scores(depth, tsdfs), repeats)
    t_view, feats = best_of(lambda: model.view(view_inputs(depth, model.cfg.depth_unit)), repeats)
    t_obj, kernels = best_of(lambda: model.object(tsdfs), repeats)
    t_corr, corr = best_of(lambda: model.correlate(feats, kernels), repeats)
    m = corr.shape[2]
    t_dec, _ = best_of(lambda: model.decoder(corr.reshape(-1, m, *corr.shape[-2:])), repeats)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return LatencyResult(views, orientations, total, {"view encoder": t_view,
                         "object encoder": t_obj, "correlation": t_corr,
                         "decoder (before upsampling)": t_dec}, peak)


def format_latency(r: LatencyResult) -> str:
    lines = [f"scoring {r.views} views x {r.orientations} orientations "
             f"({r.views * r.orientations} maps): {r.seconds:.3f} s "
             f"(target <= 1 s on 2 cores), peak RSS {r.peak_rss_mib:.0f} MiB"]
    lines += [f"  {name:<28} {s:.3f} s" for name, s in r.stages.items()]
    return "\n".join(lines)
