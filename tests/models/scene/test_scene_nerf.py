"""The DS-NeRF backend: a short fit on a tiny scene cuts its depth error at least tenfold
(measured: 47.9 mm untrained, 2.2 mm after 60 steps of 256 rays, about 5 s on 2 cores)."""

import numpy as np
import pytest

from p2p_data.geometry import make_transform
from p2p_data.sim.captures import CaptureConfig, capture
from p2p_data.sim.world import SimConfig, SimEnv
from p2p_models.scene.nerf import NeRFConfig, NeRFScene
from p2p_models.scene.representation import OracleScene
from p2p_models.scene.views import view_pose

CENTRE = (0.0, 0.0, 0.03)


@pytest.fixture(scope="module")
def tiny():
    with SimEnv(SimConfig(renderer="tiny")) as env:
        env.add_plane(0.0)
        env.add_box((0.05, 0.04, 0.03), make_transform(translation=(0.0, 0.0, 0.03)))
        caps = capture(env, CENTRE, CaptureConfig(n_views=6, width=48, height=36))
        snap = env.snapshot()
    return caps, snap


def _error(scene, caps, snap):
    """Median |depth - truth| (m) over the oracle's valid pixels of a held-out view; an
    empty render pixel counts its whole true depth."""
    T = view_pose(CENTRE, (0.2, 0.3, -0.93), 0.7)
    truth = OracleScene(snap).render_depth(caps.intrinsics, T)
    depth = scene.render_depth(caps.intrinsics, T)
    valid = (truth > 0) & (truth < 2.0)
    return float(np.median(np.abs(depth[valid] - truth[valid])))


def test_a_short_fit_cuts_the_depth_error_tenfold(tiny):
    caps, snap = tiny
    before = NeRFScene(NeRFConfig(steps=1, batch=256, downsample=1))
    before.fit(caps)
    after = NeRFScene(NeRFConfig(steps=60, batch=256, downsample=1))
    after.fit(caps)
    e0, e1 = _error(before, caps, snap), _error(after, caps, snap)
    assert e1 < 0.01 and e1 * 10 < e0, (e0, e1)
    assert after.history[-1] < after.history[0]


def test_render_before_fit_is_an_error():
    with pytest.raises(RuntimeError, match="before fit"):
        NeRFScene().render_depth(None, np.eye(4))


def test_fitting_shows_its_steps_with_a_rate(tiny, capsys):
    caps, _ = tiny
    scene = NeRFScene(NeRFConfig(steps=4, batch=64, downsample=1), progress=True)
    scene.fit(caps)
    err = capsys.readouterr().err
    assert "NeRF fit" in err and "4/4" in err and ("step/s" in err or "s/step" in err)
    assert len(scene.history) == 4
