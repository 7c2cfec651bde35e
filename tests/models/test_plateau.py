"""Stopping on a held-out plateau: when it stops, which weights it keeps."""

import pytest
import torch
from torch import nn

from p2p_data.config import ConfigError
from p2p_models.plateau import Plateau, PlateauConfig


def _run(losses, **cfg):
    """Feed ``losses`` (one per evaluation, 10 steps apart) to a Plateau; the model's one
    weight is set to the evaluation's index first, so the kept weight says which one won."""
    model = nn.Linear(1, 1, bias=False)
    watch = Plateau(PlateauConfig(eval_every=10, **cfg))
    for k, loss in enumerate(losses):
        with torch.no_grad():
            model.weight.fill_(k)
        if watch.update(10 * k, loss, model):
            break
    watch.restore(model)
    return watch, int(model.weight.item())


def test_it_stops_after_patience_evaluations_without_progress_and_keeps_the_best():
    watch, kept = _run([5.0, 4.0, 3.0, 3.1, 3.2, 2.99, 3.3, 3.0, 1.0], patience=3, smooth=1)
    # 3.0 at evaluation 2 is the best; 3.1, 3.2 and 2.99 (under 1% better) make 3 stale ones
    assert [s for s, _ in watch.curve] == [0, 10, 20, 30, 40, 50]
    assert watch.best_step == 50 and kept == 5  # 2.99 is the lowest, though not progress
    assert watch.summary(50)["stopped"] == "plateau"


def test_a_falling_loss_never_stops():
    watch, kept = _run([10.0 - k for k in range(9)], patience=2, smooth=1)
    assert len(watch.curve) == 9 and kept == 8
    assert watch.summary(80)["stopped"] == "max_steps"


def test_smoothing_compares_averages_of_the_latest_evaluations():
    noisy = [6.0, 5.0, 1.0, 5.0, 5.0, 5.0, 5.0]  # one dip to 1.0 among fives
    _, kept_raw = _run(noisy, patience=3, smooth=1)
    smooth, kept_smooth = _run(noisy, patience=3, smooth=3)
    assert kept_raw == 2  # unsmoothed, the dip wins
    # smoothed over 3, the averages are 6, 5.5, 4, 3.67, 3.67, 5, 5: the best is the
    # average that holds the dip for longest before the fives outweigh it
    assert smooth.best_loss == pytest.approx(11 / 3) and kept_smooth == 3


def test_bad_settings_are_refused():
    with pytest.raises(ConfigError, match="smooth must be >= 1"):
        PlateauConfig(smooth=0)
    with pytest.raises(ConfigError, match="min_delta"):
        PlateauConfig(min_delta=1.0)
