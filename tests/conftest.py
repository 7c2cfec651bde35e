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
