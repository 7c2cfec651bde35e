"""Shared test helpers."""

import pytest

from p2p_data.sim import SimConfig, SimEnv


def egl_available() -> bool:
    """Whether pybullet's EGL plugin loads here (a GPU, or Mesa's software llvmpipe)."""
    try:
        with SimEnv(SimConfig(renderer="egl")):
            return True
    except RuntimeError:
        return False


RENDERERS = ["tiny", pytest.param("egl", marks=pytest.mark.skipif(
    not egl_available(), reason="pybullet's EGL plugin does not load on this machine"))]
