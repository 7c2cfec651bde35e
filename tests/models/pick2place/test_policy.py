"""The policy's ranking: the map's peak becomes the placement, constraints pick the next."""

import numpy as np
import pytest
import torch
import trimesh

from p2p_data.camera import Intrinsics, look_at
from p2p_data.sim.gripper import insertion_rotation
from p2p_models.object.conversion import object_rotation, place_from_pixel, tsdf_rotation
from p2p_models.object.grasps import GraspConfig, sample_grasps
from p2p_models.object.shell import render_shell
from p2p_models.object.tsdf import rotate_tsdf, shell_tsdf
from p2p_models.pick2place.affordance import AffordanceConfig, AffordanceModel
from p2p_models.pick2place.policy import (
    best_feasible,
    grasp_tsdfs,
    parabola_peak,
    rank_placements,
    refined_pixel,
    score_maps,
)
from p2p_models.scene.views import insertion_directions, view_pose

INTR = Intrinsics.from_fov(40, 30, 60.0)


class PeakModel(AffordanceModel):
    """Scores with known peaks: map (view 1, grasp 2) is highest at (u, v) = (30, 10), and
    map (view 0, grasp 0) second at (5, 20); full-resolution maps only (ranked with
    ``refine_peak=False``: :func:`test_a_bilinear_peak_is_refined_within_its_cell` checks
    the refinement)."""

    offset = 0  # index of the first view passed, when views come in chunks

    def scores(self, depth, tsdfs=None, kernels=None):
        n = (kernels if kernels is not None else tsdfs).shape[0]
        s = torch.zeros(depth.shape[0], n, *depth.shape[1:])
        for v, g, y, x, val in ((1, 2, 10, 30, 5.0), (0, 0, 20, 5, 4.0)):
            if 0 <= v - self.offset < depth.shape[0]:
                s[v - self.offset, g, y, x] = val
        self.offset = (self.offset + depth.shape[0]) % 3
        return s


def _episode():
    box = trimesh.creation.box((0.05, 0.04, 0.08)).apply_transform(
        np.array([[1, 0, 0, 0.5], [0, 1, 0, 0.0], [0, 0, 1, 0.04], [0, 0, 0, 1.0]]))
    cam = look_at((0.5, -0.15, 0.37), (0.5, 0.0, 0.04))
    shell = render_shell(box, Intrinsics.from_fov(160, 120, 55.0), cam)
    grasps = sample_grasps(shell, 0.0, np.random.default_rng(0), GraspConfig(k=4))
    dirs = insertion_directions((0.0, 1.0, 0.0), 30.0, 3, max_z=0.0)
    views = np.stack([view_pose((0.0, 0.3, 0.5), d, 0.6) for d in dirs])
    depths = np.full((3, 30, 40), 0.6, np.float32)
    return shell_tsdf(shell), grasps, cam, views, depths


def test_the_top_placement_is_the_maps_peak_converted():
    tsdf, grasps, cam, views, depths = _episode()
    ranked = rank_placements(PeakModel(), depths, views, INTR, grasps, tsdf, cam, top=5,
                             refine_peak=False)
    best = ranked[0]
    assert (best.view, best.grasp, best.uv) == (1, 2, (30, 10))
    assert np.allclose(best.T_pick, grasps[2].T_world_G)
    assert np.allclose(best.T_place[:3, :3], insertion_rotation(best.a_insert))
    assert np.allclose(best.a_insert, views[1][:3, 2])
    assert np.allclose(best.R_object, object_rotation(best.T_pick[:3, :3],
                                                      best.T_place[:3, :3]))
    assert [p.score for p in ranked] == sorted((p.score for p in ranked), reverse=True)


def test_constraints_take_the_best_feasible_placement():
    tsdf, grasps, cam, views, depths = _episode()
    ranked = rank_placements(PeakModel(), depths, views, INTR, grasps, tsdf, cam, top=5,
                             refine_peak=False)
    chosen = best_feasible(ranked, lambda p: p.view != 1)
    assert (chosen.view, chosen.grasp, chosen.uv) == (0, 0, (5, 20))
    assert best_feasible(ranked, lambda p: False) is None


def test_pixels_without_depth_are_never_placements():
    tsdf, grasps, cam, views, depths = _episode()
    depths[1, 10, 30] = 0.0  # the peak's pixel sees nothing
    ranked = rank_placements(PeakModel(), depths, views, INTR, grasps, tsdf, cam, top=3,
                             refine_peak=False)
    assert (ranked[0].view, ranked[0].uv) == (0, (5, 20))


def test_each_grasp_rotates_the_tsdf_by_its_own_rotation():
    tsdf, grasps, cam, _, _ = _episode()
    rotated = grasp_tsdfs(tsdf, grasps, cam[:3, :3])
    assert rotated.shape == (len(grasps), 32, 32, 32)
    values = torch.from_numpy(tsdf.values)
    for k, g in enumerate(grasps):
        R = torch.from_numpy(tsdf_rotation(g.T_world_G[:3, :3], cam[:3, :3])[None]).float()
        assert torch.allclose(rotated[k], rotate_tsdf(values, R)[0], atol=1e-6), k
    # distinct grasps, distinct volumes: one rotation for all would fail above and here
    assert all(not torch.allclose(rotated[0], rotated[k], atol=1e-3)
               for k in range(1, len(grasps)))


def test_scoring_views_in_chunks_ranks_as_all_at_once():
    tsdf, grasps, cam, views, depths = _episode()
    whole = rank_placements(PeakModel(), depths, views, INTR, grasps, tsdf, cam, top=2,
                             refine_peak=False)
    chunked = rank_placements(PeakModel(), depths, views, INTR, grasps, tsdf, cam, top=2,
                              refine_peak=False, chunk=1)
    assert [(p.view, p.grasp, p.uv, p.score) for p in whole] == \
        [(p.view, p.grasp, p.uv, p.score) for p in chunked]


def test_precomputed_maps_rank_as_scoring_them_inside():
    """A decision that ranks several pixel sets scores the views once (``score_maps``): the
    same placements, scores and order, per pixel set and for distinct places; a model's
    grids are not in them, so the sub-pixel refinement refuses them."""
    tsdf, grasps, cam, views, depths = _episode()
    model = PeakModel()
    kernels = model.object(grasp_tsdfs(tsdf, grasps, cam[:3, :3]))
    maps = score_maps(model, depths, kernels, chunk=1)
    assert maps.shape == (len(depths), len(grasps), *depths.shape[1:])
    rng = np.random.default_rng(0)
    for pixels, distinct in ((None, False), (rng.random(depths.shape) < 0.5, False),
                             (rng.random(depths.shape) < 0.5, True)):
        kw = dict(top=4, refine_peak=False, pixels=pixels, one_grasp_per_pixel=distinct)
        inside = rank_placements(model, depths, views, INTR, grasps, tsdf, cam, **kw)
        given = rank_placements(model, depths, views, INTR, grasps, tsdf, cam, maps=maps,
                                **kw)
        assert [(p.view, p.grasp, p.uv, p.score) for p in inside] == \
            [(p.view, p.grasp, p.uv, p.score) for p in given]
        assert np.allclose([p.T_place for p in inside], [p.T_place for p in given])
    with pytest.raises(ValueError, match="without refine_peak"):
        rank_placements(model, depths, views, INTR, grasps, tsdf, cam, maps=maps)


class QuadraticGridModel(AffordanceModel):
    """A decoder grid (30 x 40) that is a paraboloid peaking at row 5.3, column 7.8."""

    def scores(self, depth, tsdfs=None, kernels=None, upsample=True):
        i, j = np.meshgrid(np.arange(30), np.arange(40), indexing="ij")
        g = torch.from_numpy(-((i - 5.3) ** 2) - 2.0 * (j - 7.8) ** 2).float()
        return g[None, None]


def test_a_bilinear_peak_is_refined_within_its_cell():
    """Node (5, 8) is the grid's best; its argmax pixel (33, 21) moves to the paraboloid's
    peak: u = (7.8 + 0.5) * 4 - 0.5, v = (5.3 + 0.5) * 4 - 0.5."""
    model = QuadraticGridModel(AffordanceConfig())
    u, v = refined_pixel(model, torch.zeros(120, 160), torch.zeros(1), (33, 21))
    assert (u, v) == pytest.approx((32.7, 22.7), abs=1e-4)
    sub = QuadraticGridModel(AffordanceConfig(subpixel=True))
    assert refined_pixel(sub, torch.zeros(120, 160), torch.zeros(1), (33, 21)) == (33.0, 21.0)


def test_parabola_peak_of_known_triples():
    assert parabola_peak(1.0, 2.0, 1.0) == 0.0
    assert parabola_peak(0.0, 1.0, 1.0) == pytest.approx(0.5)
    assert parabola_peak(-1.0, 0.0, -3.0) == pytest.approx(-0.25)
    assert parabola_peak(1.0, 1.0, 1.0) == 0.0  # flat: no peak, stay
    assert parabola_peak(0.0, 0.0, 5.0) == 0.0  # no maximum at the node: stay



def test_refined_positions_use_the_grids_the_ranking_scored():
    """A real (untrained) model: each grid upsamples to its map, and each placement is
    made at the position :func:`refined_pixel` gives from a fresh encoding of its view."""
    torch.manual_seed(0)
    model = AffordanceModel(AffordanceConfig(tsdf_resolution=16, view_channels=4,
                                             kernels=2)).eval()
    tsdf, grasps, cam, views, _ = _episode()
    depths = (0.5 + 0.1 * np.random.default_rng(0).random((3, 32, 40))).astype(np.float32)
    with torch.no_grad():
        kernels = model.object(torch.rand(len(grasps), 16, 16, 16) * 2 - 1)
        d = torch.from_numpy(depths)
        grid = model.scores(d, kernels=kernels, upsample=False)
        assert torch.equal(model.upsample(grid, (32, 40)), model.scores(d, kernels=kernels))
        ranked = rank_placements(model, depths, views, INTR, grasps, tsdf, cam, top=6,
                                 kernels=kernels, chunk=2)
        plain = rank_placements(model, depths, views, INTR, grasps, tsdf, cam, top=6,
                                kernels=kernels, chunk=2, refine_peak=False)
        assert [(p.view, p.grasp, p.uv) for p in ranked] == \
            [(p.view, p.grasp, p.uv) for p in plain]
        for p in ranked:
            at = refined_pixel(model, d[p.view], kernels[p.grasp:p.grasp + 1], p.uv)
            T_place, _ = place_from_pixel(at, float(depths[p.view, p.uv[1], p.uv[0]]), INTR,
                                          views[p.view], p.T_pick, cam @ tsdf.T_cam_O,
                                          tsdf.inside_points(), 0.005)
            assert np.allclose(T_place, p.T_place, atol=1e-9)
    moved = [not np.allclose(a.T_place, b.T_place) for a, b in zip(ranked, plain, strict=True)]
    assert any(moved)  # the refinement did move some of them


class EveryGraspPeakModel(AffordanceModel):
    """Every grasp's map peaks at view 1's (30, 10), grasp 3 highest (5 + 0.1 g), and at
    view 0's (5, 20) lower (4 - 0.1 g: grasp 0 highest); zero elsewhere."""

    def scores(self, depth, tsdfs=None, kernels=None):
        n = (kernels if kernels is not None else tsdfs).shape[0]
        s = torch.zeros(depth.shape[0], n, *depth.shape[1:])
        for g in range(n):
            s[1, g, 10, 30] = 5.0 + 0.1 * g
            s[0, g, 20, 5] = 4.0 - 0.1 * g
        return s


def test_one_grasp_per_pixel_ranks_distinct_places_each_with_its_best_grasp():
    tsdf, grasps, cam, views, depths = _episode()
    assert len(grasps) == 4
    every = rank_placements(EveryGraspPeakModel(), depths, views, INTR, grasps, tsdf, cam,
                            top=3, refine_peak=False)
    assert [(p.view, p.grasp, p.uv) for p in every] == [(1, 3, (30, 10)), (1, 2, (30, 10)),
                                                        (1, 1, (30, 10))]
    distinct = rank_placements(EveryGraspPeakModel(), depths, views, INTR, grasps, tsdf, cam,
                               top=3, refine_peak=False, one_grasp_per_pixel=True)
    assert [(p.view, p.grasp, p.uv) for p in distinct[:2]] == [(1, 3, (30, 10)),
                                                               (0, 0, (5, 20))]
    assert distinct[0].score == pytest.approx(5.3) and distinct[1].score == pytest.approx(4.0)
    assert len({(p.view, p.uv) for p in distinct}) == len(distinct)
