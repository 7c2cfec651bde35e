"""Shared test helpers."""

import pytest

from p2p_data.sim.world import SimConfig, SimEnv


def egl_available() -> bool:
    """Whether pybullet's EGL plugin loads here (a GPU, or Mesa's software llvmpipe)."""
    try:
        with SimEnv(SimConfig(renderer="egl")):
            return True
    except RuntimeError:
        return False


RENDERERS = ["tiny", pytest.param("egl", marks=pytest.mark.skipif(
    not egl_available(), reason="pybullet's EGL plugin does not load on this machine"))]


@pytest.fixture(scope="session")
def block_store(tmp_path_factory):
    """A small block-insertion store: 4 episodes in 2 shards, 3 views of 32 x 24 px.
    Session-wide: tests that damage a store copy it first."""
    from helpers import block_args

    from p2p_data.cli.gen import main as gen_main

    out = tmp_path_factory.mktemp("stores") / "block"
    assert gen_main(block_args(out)) == 0
    return out


@pytest.fixture
def shelf_runs(tmp_path):
    """A runs folder holding the committed framed shell UNet, as ``p2p-bench run --table
    shelf`` would train it (the harness keeps a UNet it finds): the smoke profile's 2-step
    UNet sees no grasp, so its trial-and-error rounds would make no attempt to learn from."""
    import shutil
    from pathlib import Path

    runs = tmp_path / "runs"
    (runs / "checkpoints").mkdir(parents=True)
    shutil.copy(Path(__file__).resolve().parents[1] / "results" / "cpu" / "checkpoints" /
                "shell_unet-fill70.pt", runs / "checkpoints")
    return runs

