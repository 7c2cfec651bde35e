"""Trial and error on the shelf: attempts from Pick2Place's own candidates, stored as
datasets whose provenance they record, and rounds that retrain on them."""

import csv
import json
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from p2p_bench.methods.rollout import (
    REGION_TOL,
    SIDE_LOOK,
    _first_seated,
    admissible,
    admitted_half,
    decide,
    floor_pixels,
    pixel_tiers,
    placement_at,
    random_placement,
    ranked_pixels,
    region_pixels,
    settles,
    shift_range,
    stands_placed,
)
from p2p_bench.methods.trials import (
    CHOSEN,
    ROUND_COLUMNS,
    PolicyAttempts,
    TrialsConfig,
    _data_settings,
    _row,
    _saved,
    in_region,
    ranked_distinct,
    region_placement,
    round_seed,
    run_trials,
    store_counts,
    upward_pixels,
)
from p2p_data.errors import UserError
from p2p_data.generation.config import GenConfig
from p2p_data.generation.generate import RunOptions, generate
from p2p_data.geometry import transform_points
from p2p_data.seeding import episode_seed
from p2p_data.sim.world import SimEnv
from p2p_data.store.episodes import committed_episodes, open_store, read_arrays
from p2p_data.tasks import build_scene, get_task
from p2p_data.tasks.agent_input import from_scene
from p2p_models.pick2place.affordance import AffordanceConfig, AffordanceModel
from p2p_models.pick2place.candidates import CandidateConfig, make_candidates, side_margin
from p2p_models.pick2place.labels import CLEARANCE
from p2p_models.pick2place.policy import rank_placements
from p2p_models.pick2place.seating import seat
from p2p_models.plateau import PlateauConfig

SEED = episode_seed(round_seed(0, 0), "shelf", "train", 0)
COMMITTED_SHELL = (Path(__file__).resolve().parents[3] / "results" / "cpu" / "checkpoints" /
                   "shell_unet-fill70.pt")


@pytest.fixture(scope="module")
def shelf_candidates():
    """A training scene's agent input, candidates (true shell) and workspace check."""
    cfg = GenConfig(task="shelf", n=1, split="train").task_config()
    with SimEnv(cfg.sim) as env:
        scene = build_scene(env, cfg, SEED)
        inp = from_scene(scene, "shelf")
        c = make_candidates(inp, CandidateConfig.for_task("shelf"), np.random.default_rng(0))
        return inp, c, admissible(scene.workspace), scene.workspace


@pytest.fixture(scope="module")
def shelf_candidates_every_grasp():
    """As :func:`shelf_candidates`, the grasps chosen without the standing filter (which
    leaves this scene 5): places with several grasps to rank."""
    cfg = GenConfig(task="shelf", n=1, split="train").task_config()
    with SimEnv(cfg.sim) as env:
        scene = build_scene(env, cfg, SEED)
        inp = from_scene(scene, "shelf")
        cand = replace(CandidateConfig.for_task("shelf"), placed_support=None)
        c = make_candidates(inp, cand, np.random.default_rng(0))
        return inp, c, admissible(scene.workspace), scene.workspace


def test_candidates_without_picks_are_the_same_views_and_object(shelf_candidates):
    inp, c, _, _ = shelf_candidates  # labelling stored attempts needs no grasps
    bare = make_candidates(inp, CandidateConfig.for_task("shelf"), np.random.default_rng(0),
                           with_picks=False)
    assert len(c.grasps) > 0 and bare.grasps == [] and bare.grasp_volumes.shape[0] == 0
    assert np.array_equal(bare.depths, c.depths) and np.array_equal(bare.views, c.views)
    assert np.array_equal(bare.tsdf.values, c.tsdf.values)


def test_a_learned_shell_asks_the_shelf_s_wider_side_margin(shelf_candidates):
    inp, c, _, _ = shelf_candidates  # the true shell: one voxel beside the object
    learned = replace(CandidateConfig.for_task("shelf"), shell="learned",
                      shell_checkpoint=str(COMMITTED_SHELL))
    on_learned = make_candidates(inp, learned, np.random.default_rng(0), with_picks=False)
    spec = get_task("shelf")
    assert c.side_margin == spec.side_margin == pytest.approx(0.008)
    assert on_learned.side_margin == pytest.approx(0.016)
    assert not np.array_equal(on_learned.tsdf.values, c.tsdf.values)  # another model
    # block insertion's slot asks no gap on either shell
    assert side_margin("block-insertion", "learned") == side_margin("block-insertion",
                                                                    "oracle") == 0.0


def test_exploration_puts_the_modelled_object_in_the_target_region(shelf_candidates):
    inp, c, _, _ = shelf_candidates
    assert inp.target_region is not None  # the shelf's instruction
    inside, region, rng = c.tsdf.inside_points(), inp.target_region, np.random.default_rng(1)
    ok = in_region(c, region)
    drawn = [region_placement(c, region, rng) for _ in range(10)]
    assert all(p is not None and ok(p) for p in drawn)
    for p in drawn:
        assert region.contains(transform_points(p.T_world_O, inside), margin=-0.005).all()
        assert np.allclose(p.a_insert, c.views[p.view][:3, 2])
    # a plain random candidate often does not: the check is what keeps them in
    plain = [random_placement(c, rng) for _ in range(40)]
    assert sum(ok(p) for p in plain if p is not None) < 20
    assert in_region(c, None)(plain[0])  # no region: anything


def test_the_region_admits_the_modelled_object_grown_by_one_voxel(shelf_candidates):
    """A placement slid along the region's depth axis: admitted while the inside-voxel
    centres keep one voxel edge, less the tolerance, inside the region's face; refused
    half a voxel further out, where the old test (the centres within the tolerance)
    admitted it; the pixel masks give the same answer."""
    inp, c, _, _ = shelf_candidates
    region, ok = inp.target_region, in_region(c, inp.target_region)
    voxel = c.tsdf.config.voxel_size
    assert np.allclose(admitted_half(c, region), region.half_extents + REGION_TOL - voxel)
    p = region_placement(c, region, np.random.default_rng(5))
    axis, inside = region.T_world_box[:3, 1], c.tsdf.inside_points()

    def moved(shift: float):  # along the region's depth axis
        T = p.T_world_O.copy()
        T[:3, 3] += shift * axis
        return replace(p, T_world_O=T)

    def excess(q) -> float:  # how far the centres pass the region's face at -y (m)
        local = transform_points(np.linalg.inv(region.T_world_box) @ q.T_world_O, inside)
        return float(-local[:, 1].min() - region.half_extents[1])
    now = excess(p)
    for target, admitted in ((REGION_TOL - voxel - 0.001, True),
                             (REGION_TOL - voxel / 2, False)):
        q = moved(now - target)  # a shift s along +y lowers the excess by s
        assert np.isclose(excess(q), target)
        assert region.contains(transform_points(q.T_world_O, inside), margin=-REGION_TOL).all()
        assert ok(q) is admitted, target


def test_region_pixels_are_the_placements_that_put_the_object_in_the_region(
        shelf_candidates):
    inp, c, _, workspace = shelf_candidates
    px = region_pixels(c, inp.target_region)
    assert px.shape == (len(c.views), len(c.grasps), *c.depths.shape[1:])
    assert 0 < px.sum() < 0.5 * (c.depths > 0).sum() * len(c.grasps)
    ok, rng = in_region(c, inp.target_region), np.random.default_rng(3)
    seen = np.argwhere(c.depths > 0)  # (N, 3): view, v, u
    tried = [(int(v), int(rng.integers(len(c.grasps))), int(u), int(y))
             for v, y, u in seen[rng.choice(len(seen), 150)]]
    admitted = np.argwhere(px)
    tried += [(int(v), int(g), int(u), int(y))
              for v, g, y, u in admitted[rng.choice(len(admitted), 50)]]
    for v, g, u, y in tried:  # the same answer as the check of one placement
        assert px[v, g, y, u] == ok(placement_at(c, v, g, (u, y))), (v, g, u, y)
    assert region_pixels(c, None) is None
    torch.manual_seed(0)
    model = AffordanceModel(AffordanceConfig(object_stride=2,
                                             tsdf_resolution=c.tsdf.values.shape[0]))
    ranked = rank_placements(model, c.depths, c.views, c.intrinsics, c.grasps, c.tsdf,
                             c.T_world_C, top=100, clearance=CLEARANCE,
                             volumes=c.grasp_volumes, refine_peak=False, pixels=px,
                             one_grasp_per_pixel=True)
    assert len(ranked) == 100 and all(ok(p) for p in ranked)  # only admitted pixels ranked
    assert len({(p.view, p.uv) for p in ranked}) == 100  # each place with its best grasp
    greedy = ranked_distinct(model, c, ok, 100, 6, px)  # at whole pixels: all still admitted
    assert greedy and all(ok(p) for p in greedy) and all(p.uv in {q.uv for q in ranked}
                                                         for p in greedy)
    # evaluation's choice too: with the region, one that it admits once seated (an
    # untrained model's best can all lie where seating slides the object out: then none)
    chosen, explored, _ = decide(model, c, workspace, np.random.default_rng(0),
                                 region=inp.target_region)
    assert not explored
    assert chosen is None or ok(seat(chosen, c, CLEARANCE, c.press))
    # the seated check itself, over admitted placements in a random order: the first
    # that stays in the region once seated and settles, else a fallback that stays (the
    # first that stands, else the first), and None where none stays
    order = [placement_at(c, int(v), int(g), (int(u), int(y)))
             for v, g, y, u in admitted[rng.choice(len(admitted), 60)]]
    stays = [ok(seat(p, c, CLEARANCE, c.press)) for p in order]
    assert 0 < sum(stays) < len(stays)
    prefer = settles(c, inp.target_region)
    liked = [i for i, s in enumerate(stays) if s and prefer(seat(order[i], c, CLEARANCE,
                                                                 c.press))]
    got, settled = _first_seated(order, c, ok, prefer)
    assert settled == bool(liked) or len([s for s in stays if s]) > SIDE_LOOK
    if settled:
        assert got is order[liked[0]]
    else:
        upright = [i for i, s in enumerate(stays) if s and stands_placed(order[i], c)]
        assert got is order[(upright or [stays.index(True)])[0]]
    assert _first_seated(order, c, ok) == (order[stays.index(True)], True)
    assert _first_seated([p for p, s in zip(order, stays, strict=True) if not s], c,
                         ok) == (None, False)


def test_shift_range_is_the_interval_of_shifts_that_fit_the_box():
    half = np.ones(3)
    point = np.array([0.0, 0.0, 2.0])  # one point 1 m over the box's top face
    low, high = shift_range(point, point, np.array([0.0, 0.0, 1.0]), half)
    assert (low, high) == (-3.0, -1.0)  # back along +z by 1 to 3 m
    low, high = shift_range(point, point, np.array([0.0, 0.0, -1.0]), half)
    assert (low, high) == (1.0, 3.0)
    assert np.subtract(*shift_range(point, point, np.array([1.0, 0.0, 0.0]), half)) > 0
    d = np.array([0.0, 0.6, 0.8])  # y bounds t to [1.5, 2.5] / 0.6, z to [2, 3.5] / 0.8
    lo, hi = np.array([-0.5, -2.5, -3.0]), np.array([0.5, -1.5, -2.5])
    low, high = shift_range(lo, hi, d, half)
    assert np.isclose(low, 1.5 / 0.6) and np.isclose(high, 2.5 / 0.6)
    lo_t, hi_t = shift_range(np.stack([lo, lo]), np.stack([hi, hi + 9]), d, half)
    assert lo_t.shape == (2,) and hi_t[1] < lo_t[1]  # a set too tall never fits


def test_swept_region_pixels_hold_every_placement_seating_puts_in_the_region(
        shelf_candidates):
    """The pre-seating test of the decision: every pixel whose placement is in the region
    before seating or once seated (seating moves it along the view's direction only); the
    same answer as the one-placement test; a swept-admitted placement moved by a shift in
    its range lies in the region."""
    inp, c, _, _ = shelf_candidates
    region = inp.target_region
    strict, swept = region_pixels(c, region), region_pixels(c, region, swept=True)
    assert (swept >= strict).all() and swept.sum() > strict.sum()
    ok, could = in_region(c, region), in_region(c, region, swept=True)
    rng = np.random.default_rng(11)
    seen = np.argwhere(c.depths > 0)  # (N, 3): view, v, u
    seated_in = 0
    for v, y, u in seen[rng.choice(len(seen), 300)]:
        g = int(rng.integers(len(c.grasps)))
        p = placement_at(c, int(v), g, (int(u), int(y)))
        assert swept[v, g, y, u] == could(p)
        if ok(seat(p, c, CLEARANCE, c.press)):
            seated_in += 1
            assert swept[v, g, y, u]
    assert seated_in > 0
    T_box_world = np.linalg.inv(region.T_world_box)
    inside = c.tsdf.inside_points()
    for v, g, y, u in np.argwhere(swept)[rng.choice(int(swept.sum()), 20)]:
        p = placement_at(c, int(v), int(g), (int(u), int(y)))
        local = transform_points(T_box_world @ p.T_world_O, inside)
        low, high = shift_range(local.min(axis=0), local.max(axis=0),
                                T_box_world[:3, :3] @ p.a_insert,
                                region.half_extents + 0.005)
        T = p.T_world_O.copy()
        T[:3, 3] += 0.5 * (low + high) * p.a_insert
        assert region.contains(transform_points(T, inside), margin=-0.005 - 1e-9).all()


def test_shelf_placements_are_ranked_on_the_region_floor_only(shelf_candidates):
    inp, c, _, _ = shelf_candidates
    region = inp.target_region
    assert c.places_on_floor and c.distinct_places  # the shelf's defaults
    assert not CandidateConfig.for_task("block-insertion").places_on_floor
    floor, px = floor_pixels(c, region), region_pixels(c, region)
    assert floor.shape == c.depths.shape and floor.any()
    swept = region_pixels(c, region, swept=True)
    assert np.array_equal(ranked_pixels(c, region), px & floor[:, None])
    assert np.array_equal(ranked_pixels(replace(c, places_on_floor=False), region), px)
    tiers = pixel_tiers(c, region)  # then what seating may admit, then the whole region
    for got, want in zip(tiers, [px & floor[:, None], swept & floor[:, None], px, swept],
                         strict=True):
        assert np.array_equal(got, want)
    assert pixel_tiers(c, None) == [None]
    assert ranked_pixels(c, None) is None
    # set down at a floor pixel, the object (as modelled) ends near the board once seated
    # (its lowest point's median over random grasps); at the region's other pixels (the
    # clutter's tops, the walls) far higher
    floor_z, rng = float(region.corners()[:, 2].min()), np.random.default_rng(5)
    inside = c.tsdf.inside_points()

    def lift(where: np.ndarray) -> float:
        picks = where[rng.choice(len(where), 30)]
        return float(np.median([
            transform_points(seat(placement_at(c, int(v), int(g), (int(u), int(y))), c,
                                  CLEARANCE, c.press).T_world_O, inside)[:, 2].min()
            - floor_z for v, g, y, u in picks]))
    on_floor = lift(np.argwhere(px & floor[:, None]))
    elsewhere = lift(np.argwhere(px & ~floor[:, None]))
    assert 0.0 < on_floor < 0.03 and elsewhere > 3 * on_floor  # 21 and 131 mm here



def test_where_no_floor_placement_is_admissible_the_whole_region_is_ranked(
        shelf_candidates, monkeypatch):
    inp, c, _, workspace = shelf_candidates
    region, ok = inp.target_region, in_region(c, inp.target_region)
    torch.manual_seed(0)
    model = AffordanceModel(AffordanceConfig(object_stride=2,
                                             tsdf_resolution=c.tsdf.values.shape[0]))
    on_floor = decide(model, c, workspace, np.random.default_rng(0), region=region)[0]
    floor = floor_pixels(c, region)
    assert on_floor is not None and floor[on_floor.view, on_floor.uv[1], on_floor.uv[0]]
    # a scene whose views see no floor: the region's other pixels, as before the floor
    monkeypatch.setattr("p2p_bench.methods.rollout.floor_pixels",
                        lambda c, region: np.zeros(c.depths.shape, bool))
    assert not ranked_pixels(c, region).any()
    anywhere = decide(model, c, workspace, np.random.default_rng(0), region=region)[0]
    assert anywhere is not None and ok(anywhere)
    assert not floor[anywhere.view, anywhere.uv[1], anywhere.uv[0]]


class TwoPlacesModel(AffordanceModel):
    """Scores one place (view, v, u) ``a`` highest with every grasp, grasp ``gb`` at place
    ``b`` next, and every other placement far below."""

    def __init__(self, a: tuple[int, int, int], b: tuple[int, int, int], gb: int,
                 resolution: int) -> None:
        super().__init__(AffordanceConfig(object_stride=2, tsdf_resolution=resolution))
        self.a, self.b, self.gb = a, b, gb

    def scores(self, depth, tsdfs=None, kernels=None, upsample=True):
        s = torch.full((depth.shape[0], kernels.shape[0], *depth.shape[1:]), -100.0)
        s[self.a[0], :, self.a[1], self.a[2]] = 10.0
        s[self.b[0], self.gb, self.b[1], self.b[2]] = 5.0
        return s


def test_where_no_ranked_placement_stays_in_the_region_distinct_places_are_ranked(
        shelf_candidates_every_grasp, monkeypatch):
    inp, c, _, workspace = shelf_candidates_every_grasp
    region = inp.target_region
    # over the whole region: the floor's 34 places here (admitted with the object grown by
    # a voxel) have no place whose grasps all slide out once seated
    monkeypatch.setattr("p2p_bench.methods.rollout.floor_pixels",
                        lambda c, region: np.zeros(c.depths.shape, bool))
    ok, px = in_region(c, region), region_pixels(c, region)  # the first tier with pixels

    def stays(v: int, g: int, y: int, u: int) -> bool:
        return ok(seat(placement_at(c, v, g, (u, y)), c, CLEARANCE, c.press))
    places = np.argwhere(px.any(axis=1))  # (N, 3): view, v, u
    rng = np.random.default_rng(7)
    a = b = None
    for v, y, u in places[rng.permutation(len(places))[:60]]:
        fits = [stays(v, g, y, u) for g in np.flatnonzero(px[v, :, y, u])]
        if a is None and len(fits) >= 2 and not any(fits):
            a = (int(v), int(y), int(u))
        elif b is None and fits[0]:
            b, gb = (int(v), int(y), int(u)), int(np.flatnonzero(px[v, :, y, u])[0])
        if a is not None and b is not None:
            break
    assert a is not None and b is not None
    model = TwoPlacesModel(a, b, gb, c.tsdf.values.shape[0])
    # the best REGION_TOP (>= 2) are place a's grasps, none in the region once seated
    monkeypatch.setattr("p2p_bench.methods.rollout.REGION_TOP", int(px[a[0], :, a[1],
                                                                         a[2]].sum()))
    args = (model, c, workspace, np.random.default_rng(0))
    chosen = decide(*args, region=region)[0]  # another place, with its best grasp
    assert (chosen.view, chosen.grasp, chosen.uv) == (b[0], gb, (b[2], b[1]))
    assert decide(model, replace(c, distinct_places=False), workspace,
                  np.random.default_rng(0), region=region)[0] is None


def test_greedy_placements_are_ranked_admissible_and_apart(shelf_candidates):
    _, c, ok, _ = shelf_candidates
    model = AffordanceModel(AffordanceConfig(object_stride=2,
                                             tsdf_resolution=c.tsdf.values.shape[0]))
    kept = ranked_distinct(model, c, ok, top=200, apart_px=6)
    assert kept and all(ok(p) for p in kept)
    assert [p.score for p in kept] == sorted((p.score for p in kept), reverse=True)
    for i, p in enumerate(kept):
        for q in kept[:i]:
            if (q.view, q.grasp) == (p.view, p.grasp):
                assert max(abs(q.uv[0] - p.uv[0]), abs(q.uv[1] - p.uv[1])) > 6


def test_a_policy_store_records_its_source_and_counts_its_successes(tmp_path):
    source = PolicyAttempts("shelf", epsilon=1.0)
    cfg = GenConfig(task="shelf", n=1, split="train", seed=round_seed(0, 0), attempts=3)
    out = tmp_path / "store"
    generate(cfg, RunOptions(out, progress=False), source)
    store = open_store(out, mode="r")
    assert store.attrs["attempts_by"] == source.name == \
        "pick2place untrained (random candidates), oracle shell"
    a = read_arrays(store, 0, ["attempts/reward", "attempts/reason"])
    details = committed_episodes(store)[0]["meta"]["attempts"]
    assert (a["attempts/reason"] >= 0).sum() == len(details) == 3
    counts = store_counts(out)
    assert counts["attempts"] == 3 and counts["successes"] == int(a["attempts/reward"].sum())
    assert counts["strict_successes"] <= counts["successes"]
    assert counts["solved_scenes"] == int(a["attempts/reward"].max() == 1)  # its one scene
    assert all(d["details"][CHOSEN] == "explore" for d in details)  # no model: random
    assert (counts["greedy_attempts"], counts["greedy_scenes"], counts["first_choice"]) == \
        (0, 0, 0)
    with pytest.raises(UserError, match="holds attempts by pick2place untrained"):
        generate(cfg, RunOptions(out, resume=True, progress=False))  # the explorer


def test_a_trials_run_refuses_to_drop_rounds_or_mix_configs(tmp_path):
    """The refusals of :func:`run_trials`, before any round runs (the rounds themselves:
    the slow test below, and the harness's shelf smoke run)."""
    cfg = TrialsConfig(rounds=2, scenes=1, attempts=2, plateau=PlateauConfig(max_steps=2))
    out = tmp_path / "t"
    out.mkdir()
    (out / "trials.json").write_text(json.dumps(_saved(cfg)))
    with pytest.raises(UserError, match="holds 2 rounds; --rounds 1 would drop some"):
        run_trials(replace(cfg, rounds=1), out, progress=False)
    with pytest.raises(UserError, match="another trials config"):
        run_trials(replace(cfg, attempts=3), out, progress=False)
    assert not list(out.glob("round-*"))  # refused before any work


def _fake_prior(folder: Path, rounds: int) -> None:
    """A prior run's folder: its trials.json, each round's store (empty) and checkpoint."""
    folder.mkdir()
    (folder / "trials.json").write_text(json.dumps(_saved(TrialsConfig(rounds=rounds))))
    for r in range(rounds):
        (folder / f"round-{r}" / "store").mkdir(parents=True)
        (folder / f"round-{r}" / "pick2place.pt").write_bytes(b"ckpt")


def test_a_run_from_a_prior_one_numbers_its_rounds_after_it_and_trains_on_all(
        tmp_path, monkeypatch):
    import p2p_bench.methods.trials as trials

    prior, policy = tmp_path / "prior", tmp_path / "ens.pt"
    _fake_prior(prior, 2)
    policy.write_bytes(b"ensemble")
    collected, trained = [], []

    def collect(cfg, r, pol, out, progress):
        collected.append((r, pol.checkpoint, pol.epsilon))
        return out / f"round-{r}" / "store"

    def train(cfg, r, stores, out, progress):
        trained.append((r, [s.relative_to(tmp_path).as_posix() for s in stores]))
        (tmp_path / f"ckpt-{r}.pt").write_bytes(b"round's model")
        return str(tmp_path / f"ckpt-{r}.pt"), ""

    counts = dict.fromkeys(("scenes", "attempts", "successes", "strict_successes",
                            "solved_scenes", "greedy_attempts", "greedy_successes",
                            "first_choice", "greedy_scenes"), 1)
    monkeypatch.setattr(trials, "_collect", collect)
    monkeypatch.setattr(trials, "_train", train)
    monkeypatch.setattr(trials, "store_counts", lambda path: counts)
    cfg = TrialsConfig(rounds=2, prior=str(prior), policy=str(policy))
    rows = run_trials(cfg, tmp_path / "next", progress=False)
    assert [r["round"] for r in rows] == [2, 3]  # numbered after the prior's: new seeds
    assert collected == [(2, str(policy), 0.3), (3, str(tmp_path / "ckpt-2.pt"), 0.3)]
    assert trained == [(2, ["prior/round-0/store", "prior/round-1/store",
                            "next/round-2/store"]),
                       (3, ["prior/round-0/store", "prior/round-1/store",
                            "next/round-2/store", "next/round-3/store"])]
    assert [r["total_successes"] for r in rows] == [1, 2]  # this run's rounds
    collected.clear()
    run_trials(replace(cfg, policy=""), tmp_path / "other", progress=False)
    assert collected[0][1] == str(prior / "round-1" / "pick2place.pt")  # the prior's last
    with pytest.raises(UserError, match="another trials config"):  # another first policy
        policy.write_bytes(b"another ensemble")
        run_trials(cfg, tmp_path / "next", progress=False)


def test_a_run_from_a_prior_one_refuses_what_it_cannot_go_on_from(tmp_path):
    with pytest.raises(UserError, match="not a trials run's folder"):
        TrialsConfig(prior=str(tmp_path))
    with pytest.raises(UserError, match="give --from DIR too"):
        TrialsConfig(policy=str(tmp_path / "x.pt"))
    prior = tmp_path / "prior"
    _fake_prior(prior, 3)
    with pytest.raises(UserError, match=r"--policy .*: no such checkpoint"):
        TrialsConfig(prior=str(prior), policy=str(tmp_path / "x.pt"))
    (prior / "round-1" / "store").rmdir()
    with pytest.raises(UserError, match="1 of its 3 rounds' stores are missing"):
        run_trials(TrialsConfig(prior=str(prior)), tmp_path / "next", progress=False)
    assert not (tmp_path / "next" / "trials.json").exists()  # refused before any work


@pytest.mark.slow  # 56 s: two rounds, resumed, extended to a third
def test_two_rounds_collect_then_train_on_every_store(tmp_path, capsys):
    cfg = TrialsConfig(rounds=2, scenes=1, attempts=2, plateau=PlateauConfig(max_steps=2))
    rows = run_trials(cfg, tmp_path / "t", progress=False)
    assert [r["round"] for r in rows] == [0, 1]
    assert rows[0]["policy"].startswith("pick2place untrained")
    assert rows[1]["policy"].startswith("pick2place ") and "epsilon 0.3" in rows[1]["policy"]
    assert rows[1]["total_successes"] == rows[0]["successes"] + rows[1]["successes"]
    assert rows[0]["greedy_attempts"] == 0 and rows[0]["first_choice"] == "0/0"
    first, scenes = map(int, rows[1]["first_choice"].split("/"))
    assert first <= scenes <= 1 and scenes == int(rows[1]["greedy_attempts"] > 0)
    assert rows[1]["greedy_successes"] <= min(rows[1]["greedy_attempts"], rows[1]["successes"])
    written = list(csv.DictReader(open(tmp_path / "t" / "rounds.csv")))
    assert [int(r["attempts"]) for r in written] == [r["attempts"] for r in rows]
    for r in range(2):
        assert (tmp_path / "t" / f"round-{r}" / "pick2place.pt").is_file()
        assert store_counts(tmp_path / "t" / f"round-{r}" / "store")["scenes"] == 1
    again = run_trials(cfg, tmp_path / "t", progress=False)  # resumes: nothing new
    assert again == rows
    more = run_trials(replace(cfg, workers=2), tmp_path / "t", progress=False)
    assert more == rows  # processes change no data: the rounds are kept
    with pytest.raises(UserError, match="holds 2 rounds"):
        run_trials(replace(cfg, rounds=1), tmp_path / "t", progress=False)
    longer = run_trials(replace(cfg, rounds=3), tmp_path / "t", progress=False)
    assert longer[:2] == rows and longer[2]["round"] == 2  # more rounds extend the run
    assert longer[2]["total_successes"] == rows[1]["total_successes"] + longer[2]["successes"]
    with pytest.raises(UserError, match="another trials config"):
        run_trials(TrialsConfig(rounds=3, scenes=1, attempts=2), tmp_path / "t")


def test_a_trials_run_is_the_same_wherever_its_shell_unet_lies_but_not_with_another(
        tmp_path):
    a, b, other = tmp_path / "a.pt", tmp_path / "b.pt", tmp_path / "c.pt"
    a.write_bytes(b"unet")
    b.write_bytes(b"unet")
    other.write_bytes(b"another unet")
    saved = _saved(TrialsConfig(shell_checkpoint=str(a)))
    old = {k: v for k, v in saved.items() if k != "shell_sha256"}  # saved before the digest
    moved = TrialsConfig(shell_checkpoint=str(b), workers=2, rounds=9)
    assert _data_settings(saved) == _data_settings(_saved(moved)) == _data_settings(old)
    assert _data_settings(saved) != _data_settings(_saved(TrialsConfig(
        shell_checkpoint=str(other))))
    assert _data_settings(saved) != _data_settings(_saved(TrialsConfig(shell_checkpoint=str(a),
                                                                       epsilon=0.5)))


def test_a_round_row_leaves_blank_what_its_store_did_not_record():
    counts = {"scenes": 2, "attempts": 10, "successes": 3, "strict_successes": 2,
              "solved_scenes": 1, "greedy_attempts": None, "greedy_successes": None,
              "first_choice": None, "greedy_scenes": None}
    row = _row(1, counts, 5, "p", "c")
    assert row["first_choice"] == "" and row["greedy_attempts"] is None
    assert row["positive_rate"] == 0.3 and set(row) == set(ROUND_COLUMNS)
    counts.update(greedy_attempts=6, greedy_successes=2, first_choice=1, greedy_scenes=2)
    assert _row(1, counts, 5, "p", "c")["first_choice"] == "1/2"


def _plane_depth(intr, T_world_V, normal, point):
    """(H, W) z-depth of the plane (``normal``, ``point``) seen from ``T_world_V``."""
    u, v = np.meshgrid(np.arange(intr.width), np.arange(intr.height))
    rays = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones_like(u, float)],
                    axis=-1)  # camera frame, z = 1
    world = rays @ T_world_V[:3, :3].T
    t = ((np.asarray(point) - T_world_V[:3, 3]) @ normal) / (world @ normal)
    return np.where(t > 0, t, 0.0).astype(np.float32)


def test_upward_pixels_are_the_floor_not_the_wall():
    from types import SimpleNamespace

    from p2p_data.camera import Intrinsics
    from p2p_models.scene.views import view_pose

    intr = Intrinsics.from_fov(160, 120, 60.0)
    down = np.array([0.0, np.cos(np.radians(30)), -np.sin(np.radians(30))])
    views = np.stack([view_pose((0, 0, 0), down, 0.8), view_pose((0, 0, 0), (0, 1.0, 0), 0.8)])
    floor = _plane_depth(intr, views[0], np.array([0, 0, 1.0]), (0, 0, 0))  # seen from above
    wall = _plane_depth(intr, views[1], np.array([0, -1.0, 0]), (0, 0.3, 0))  # seen face on
    c = SimpleNamespace(depths=np.stack([floor, wall]), intrinsics=intr, views=views)
    up = upward_pixels(c)
    assert len(up[0]) > 0.9 * (floor > 0).sum() and len(up[1]) == 0
    u, v = up[0][0]
    assert floor[v, u] > 0


@pytest.mark.parametrize("liked, chosen", [({2}, (2, True)), (set(), (0, False)),
                                           ({0, 2}, (0, True))])
def test_the_choice_prefers_a_placement_that_settles(monkeypatch, liked, chosen):
    """Among admitted placements, the first that ``prefer`` accepts; none: the first."""
    import p2p_bench.methods.rollout as ro
    monkeypatch.setattr(ro, "seat", lambda p, *a: p)
    c = SimpleNamespace(press=0.0, placed_support=None)
    assert _first_seated([0, 1, 2, 3], c, lambda p: p != 1, lambda p: p in liked) == chosen
    assert _first_seated([1], c, lambda p: p != 1, lambda p: True) == (None, False)


def test_the_fallback_stands_and_tipping_placements_are_not_seated(monkeypatch):
    """With none settled, the first admitted placement that stands is the fallback; once
    there is a fallback, a placement that would tip over is passed by without seating."""
    import p2p_bench.methods.rollout as ro
    seated = []
    monkeypatch.setattr(ro, "seat", lambda p, *a: seated.append(p) or p)
    margins = {0: -1.0, 1: -1.0, 2: 0.02, 3: -1.0, 4: 0.03}
    c = SimpleNamespace(press=0.0, placed_support=0.005,
                        placed_margin=lambda T_pick, T_place: margins[T_pick])
    order = [SimpleNamespace(T_pick=i, T_place=None, i=i) for i in range(5)]
    got, settled = _first_seated(order, c, lambda p: True, lambda p: False)
    assert (got.i, settled) == (2, False)
    assert [p.i for p in seated] == [0, 2, 4]  # 1 and 3 tip: not seated
    got, settled = _first_seated(order[:2], c, lambda p: True, lambda p: False)
    assert (got.i, settled) == (0, False)  # none stands: the first admitted
    budget = ro.SeatBudget(1)  # 0 admitted arms it; one more seating, 2; 4 not reached
    seated.clear()
    assert _first_seated(order, c, lambda p: True, lambda p: p.i == 4, budget)[0].i == 2
    assert [p.i for p in seated] == [0, 2] and budget.left == 0 and budget.armed
    budget = ro.SeatBudget(1)  # nothing admitted: the budget is never armed nor spent
    assert _first_seated(order, c, lambda p: False, lambda p: True, budget) == (None, False)
    assert (budget.left, budget.armed) == (1, False)


def test_a_settled_placement_in_a_later_tier_beats_an_earlier_fallback(monkeypatch):
    """:func:`_region_choice` searches every pixel tier (and distinct places) for one that
    settles before it takes the first tier's fallback."""
    import p2p_bench.methods.rollout as ro
    monkeypatch.setattr(ro, "seat", lambda p, *a: p)
    monkeypatch.setattr(ro, "pixel_tiers", lambda c, region: ["a", "b"])
    c = SimpleNamespace(press=0.0, placed_support=None, distinct_places=True)
    lists = {("a", False): [1, 2], ("a", True): [3], ("b", False): [4, 5], ("b", True): [6]}

    def ranked(pixels, distinct):
        return lists[(pixels, distinct)]
    for liked, chosen in (({5}, 5), ({3, 5}, 3), (set(), 1)):
        monkeypatch.setattr(ro, "settles", lambda c, region, liked=liked: liked.__contains__)
        assert ro._region_choice(ranked, c, None, lambda p: True) == chosen
    monkeypatch.setattr(ro, "settles", lambda c, region: lambda p: False)
    assert ro._region_choice(ranked, c, None, lambda p: p > 3) == 4
    assert ro._region_choice(ranked, c, None, lambda p: False) is None
    monkeypatch.setattr(ro, "settles", lambda c, region: {5}.__contains__)
    monkeypatch.setattr(ro, "SEAT_BUDGET", 3)  # 1 admitted, then 2, 3, 4: ends before 5
    assert ro._region_choice(ranked, c, None, lambda p: True) == 1
    monkeypatch.setattr(ro, "SEAT_BUDGET", 4)
    assert ro._region_choice(ranked, c, None, lambda p: True) == 5
    monkeypatch.setattr(ro, "SEAT_BUDGET", 0)  # until one is admitted, no bound
    assert ro._region_choice(ranked, c, None, lambda p: p == 4) == 4
