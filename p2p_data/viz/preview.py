"""Pictures of captures: a contact sheet of RGB and depth views (headless, matplotlib Agg)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from p2p_data.sim.captures import CaptureSet


def save_capture_sheet(cap: CaptureSet, path: Path, title: str = "", max_views: int = 8,
                       dpi: int = 100) -> Path:
    """Save up to ``max_views`` views as RGB (top row) over depth (bottom row, metres) to PNG."""
    n = min(max_views, len(cap.rgb))
    valid = cap.depth[:n][cap.depth[:n] > 0]
    vmin, vmax = (float(valid.min()), float(valid.max())) if valid.size else (0.0, 1.0)
    fig, axes = plt.subplots(2, n, figsize=(1.8 * n + 0.8, 3.6), squeeze=False)
    image = None
    for i in range(n):
        axes[0, i].imshow(cap.rgb[i])
        axes[0, i].set_title(f"view {i}", fontsize=8)
        depth = np.where(cap.depth[i] > 0, cap.depth[i], np.nan)
        image = axes[1, i].imshow(depth, cmap="viridis", vmin=vmin, vmax=vmax)
        for ax in axes[:, i]:
            ax.set_axis_off()
    if image is not None:
        bar = fig.colorbar(image, ax=axes[1, :].tolist(), fraction=0.02, pad=0.01)
        bar.set_label("depth (m)", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return Path(path)
