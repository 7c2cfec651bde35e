"""Whether a pick's placement stands: known answers on a flat plate, and the grasp filter."""

import numpy as np
import pytest
import trimesh

from p2p_data.geometry import make_transform
from p2p_data.sim.gripper import insertion_rotation
from p2p_models.object.grasps import GraspConfig, sample_grasps
from p2p_models.object.shell import render_shell
from p2p_models.pick2place.standing import centred_hull, placed_margins, stands
from tests.models.object.test_grasps import CAM, INTR

PLATE = np.array([0.2, 0.1, 0.006])
"""A plate lying flat (m): 20 cm along x, 10 along y, 6 mm thick."""
INTO_SHELF = np.array([[0.0, 1.0, 0.0]])
"""A level insertion direction (world +y)."""


def _plate_hull() -> np.ndarray:
    return centred_hull(trimesh.creation.box(PLATE).vertices + np.array([0.3, -0.1, 0.5]))


def test_the_hull_is_centred_on_its_centre_of_mass():
    hull = centred_hull(trimesh.creation.box((0.1, 0.2, 0.3)).vertices + np.array([1.0, 2.0, 3.0]))
    assert np.allclose(hull.mean(axis=0), 0.0, atol=1e-9)
    assert np.allclose(np.ptp(hull, axis=0), (0.1, 0.2, 0.3))


def test_a_side_pick_keeps_a_plate_flat_and_a_top_pick_stands_it_on_its_edge():
    hull = _plate_hull()
    side = insertion_rotation(INTO_SHELF[0])  # approach along +y, closing along x
    # the pick's frame is the place's: the plate lands as it lay, centre 5 cm inside its base
    assert placed_margins(hull, side, INTO_SHELF)[0] == pytest.approx(PLATE[1] / 2, abs=1e-6)
    top = np.column_stack([(0.0, 1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, -1.0)])  # z down
    # turned 90 degrees about the closing axis (x): on its 6 mm edge, 3 mm inside it
    assert placed_margins(hull, top, INTO_SHELF)[0] == pytest.approx(PLATE[2] / 2, abs=1e-6)
    assert stands(hull, INTO_SHELF, 0.01)(_grasp(side))
    assert not stands(hull, INTO_SHELF, 0.01)(_grasp(top))
    # along any of several directions: one that stands is enough
    assert stands(hull, np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]), 0.01)(_grasp(side))


def _grasp(R: np.ndarray):
    class G:
        T_world_G = make_transform(R, (0.3, -0.1, 0.5))
    return G


def test_the_grasp_sampler_chooses_only_grasps_the_filter_admits():
    mesh = trimesh.creation.box((0.06, 0.04, 0.1)).apply_transform(
        make_transform(translation=(0.1, 0.0, 0.05)))
    shell = render_shell(mesh, INTR, CAM)
    cfg = GraspConfig(k=12)
    every = sample_grasps(shell, 0.0, np.random.default_rng(0), cfg)
    assert sample_grasps(shell, 0.0, np.random.default_rng(0), cfg,
                         keep=lambda g: False) == []
    high = sample_grasps(shell, 0.0, np.random.default_rng(0), cfg,
                         keep=lambda g: g.T_world_G[2, 3] > 0.05)
    assert high and all(g.T_world_G[2, 3] > 0.05 for g in high)
    assert len(every) == cfg.k  # the box offers more grasps than are chosen


def test_a_task_whose_placements_stand_grasps_at_its_directions_tilts():
    """The shelf's prior points 0-36 degrees down: its grasps approach at 0, 5, ..., 35 too,
    with the task's own grasp settings; block insertion keeps the sampler's defaults. Every
    task's settings name the sampler's fields."""
    from dataclasses import fields

    from p2p_data.tasks import TASKS, get_task
    from p2p_models.pick2place.candidates import (
        DEFAULT_GRASPS,
        CandidateConfig,
        approach_tilts,
    )
    shelf = CandidateConfig.for_task("shelf")
    assert approach_tilts(shelf.directions) == tuple(float(e) for e in range(0, 40, 5))
    assert shelf.grasps.approach_elevations_deg == approach_tilts(shelf.directions)
    for name, value in get_task("shelf").grasp_settings:
        assert getattr(shelf.grasps, name) == value
    assert CandidateConfig.for_task("block-insertion").grasps == DEFAULT_GRASPS
    names = {f.name for f in fields(GraspConfig)}
    for task in TASKS:
        assert {n for n, _ in get_task(task).grasp_settings} <= names


def _turn_about(axis: np.ndarray, deg: float) -> np.ndarray:
    return trimesh.transformations.rotation_matrix(np.radians(deg), axis)[:3, :3]


@pytest.mark.parametrize("deg, margin", [(0.0, PLATE[1] / 2), (90.0, PLATE[2] / 2),
                                         (45.0, -np.inf), (-90.0, PLATE[2] / 2)])
def test_a_chosen_placement_stands_as_its_rotation_leaves_the_plate(deg, margin):
    """The (pick, place) pair itself: a place rotation equal to the pick's keeps the plate
    flat (5 cm inside its 10 cm width); the place turned 90 degrees about the closing
    axis stands it on its 6 mm edge (3 mm); 45 degrees balances it on an edge (no area)."""
    from types import SimpleNamespace

    from p2p_models.pick2place.candidates import Candidates
    from p2p_models.pick2place.standing import placement_margin
    hull = _plate_hull()
    side = insertion_rotation(INTO_SHELF[0])
    place = _turn_about(np.array([1.0, 0.0, 0.0]), deg) @ side
    assert placement_margin(hull, side, place) == pytest.approx(margin, abs=1e-6)
    c = SimpleNamespace(hull=hull)
    T_pick, T_place = make_transform(side, (0.3, -0.1, 0.5)), make_transform(place, (0, 0, 1))
    assert Candidates.placed_margin(c, T_pick, T_place) == pytest.approx(margin, abs=1e-6)


@pytest.mark.parametrize("margin, support, kept", [(0.004, 0.005, False),
                                                   (0.006, 0.005, True),
                                                   (-np.inf, None, True)])
def test_the_decision_prefers_only_placements_that_stand(monkeypatch, margin, support, kept):
    """:func:`settles` refuses a placement whose modelled object would stand less than the
    candidates' ``placed_support`` inside its base; without one it does not ask."""
    from types import SimpleNamespace

    import p2p_bench.methods.rollout as ro
    monkeypatch.setattr(ro, "side_clear", lambda p, c: True)
    c = SimpleNamespace(placed_support=support, places_on_floor=False,
                        placed_margin=lambda T_pick, T_place: margin)
    p = SimpleNamespace(T_pick=np.eye(4), T_place=np.eye(4))
    assert ro.settles(c, None)(p) is kept
