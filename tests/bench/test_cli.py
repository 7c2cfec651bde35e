"""Console scripts: help, defaults, one-line errors, benchmark smoke runs."""

import re
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from p2p_bench.cli.main import main as bench_main
from p2p_data.assets.object_sets import split_of
from p2p_data.cli.gen import build_parser, config_from_args
from p2p_data.cli.gen import main as gen_main

BIN = Path(sys.executable).parent


@pytest.mark.parametrize("script,expected", [
    ("p2p-gen", ["--task", "--n", "--split", "--setting", "--seed", "--out", "--workers",
                 "--resume", "--overwrite", "--views", "--width", "--height"]),
    ("p2p-data", ["info", "verify"]),
    ("p2p-bench", ["render", "perf"]),
])
def test_installed_scripts_have_real_help(script, expected):
    exe = BIN / script
    assert exe.exists(), f"{script} is not installed in the venv; run scripts/setup.sh"
    out = subprocess.run([str(exe), "--help"], capture_output=True, text=True, check=True).stdout
    for flag in expected:
        assert flag in out
    parser_help = build_parser().format_help()
    assert "episode" in parser_help and "(default:" in parser_help


def test_cli_defaults_map_to_the_config():
    args = build_parser().parse_args(["--task", "block-insertion", "--setting", "ood",
                                      "--split", "test", "--renderer", "tiny"])
    cfg, opts = config_from_args(args)
    assert opts.out == Path("datasets/block-insertion-ood-test")
    assert (cfg.views, cfg.width, cfg.height) == (24, 160, 120)
    assert cfg.setting == "ood" and cfg.attempts == 1 and cfg.renderer == "tiny"
    assert opts.workers >= 1 and not opts.resume and not opts.overwrite


@pytest.mark.parametrize("argv,match", [
    (["--n", "0"], "n must be >= 1"),
    (["--views", "7"], "multiple of the number of elevation rings"),
    (["--width", "2"], "image size"),
    (["--task", "shelf", "--setting", "ood"], "is not one of shelf's"),
    (["--workers", "0"], "workers must be >= 1"),
])
def test_bad_generation_arguments_are_one_line_errors(tmp_path, capsys, argv, match):
    assert gen_main([*argv, "--renderer", "tiny", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("p2p-gen: error:") and match in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists()


def test_unknown_task_exits_non_zero_from_the_installed_script():
    proc = subprocess.run([str(BIN / "p2p-gen"), "--task", "nope"], capture_output=True,
                          text=True)
    assert proc.returncode == 2 and "invalid choice" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_render_benchmark_smoke(capsys):
    assert bench_main(["render", "--resolutions", "32x24", "160x120", "--views", "2",
                       "--renderers", "tiny", "--repeats", "1"]) == 0
    out = capsys.readouterr().out
    lines = out.strip().splitlines()
    assert lines[0].split()[:3] == ["renderer", "resolution", "ms/view"]
    rows = {line.split()[1]: line.split() for line in lines[1:] if line.startswith("tiny")}
    ref = float(rows["160x120"][2])
    small_ms, small_ratio = float(rows["32x24"][2]), float(rows["32x24"][3])
    # each row's ratio is its time over TinyRenderer's at 160x120 (to the printed rounding)
    assert rows["160x120"][3] == "1.00"
    assert small_ratio == pytest.approx(small_ms / ref, abs=0.01 + 0.005 * small_ms / ref)


def test_asset_benchmark_smoke():
    from p2p_bench.micro.assets import AssetBenchConfig, format_asset_timings, run_asset_bench
    from p2p_data.assets.meshes import DecompositionConfig

    cfg = AssetBenchConfig(n=1, families=("ycb-like",), decomposition=DecompositionConfig(
        max_convex_hull=2, preprocess_resolution=20))
    rows = run_asset_bench(cfg)
    assert rows[0].n == 1 and rows[0].parts >= 1 and rows[0].decompose_s > 0
    assert format_asset_timings(rows).splitlines()[1].startswith("ycb-like")


def test_bench_tasks_prints_the_phase_split(capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("P2P_CACHE_DIR", str(tmp_path))
    assert bench_main(["tasks", "--episodes", "1", "--attempts", "1"]) == 0
    out = capsys.readouterr().out
    assert "settle s" in out and "render s" in out and "attempts s" in out
    lines = {line.split()[0]: line.split() for line in out.splitlines()[1:]}
    assert set(lines) == {"shelf", "block-insertion"}
    assert lines["block-insertion"][-1] == "1/1"  # the oracle's attempt succeeds


def test_bench_perf_smoke(capsys):
    assert bench_main(["perf", "--task", "block-insertion", "--n", "2", "--epochs", "1",
                       "--loader-workers", "0"]) == 0
    out = capsys.readouterr().out
    assert "speed-up" in out and "per episode on disk" in out
    assert "EpisodeDataset, DataLoader(0 workers)" in out
    lines = out.splitlines()
    one = float(lines[2].split()[1])
    two, speed_up = (float(x) for x in lines[3].split()[1:3])
    # the ratio of the rates, to the rounding of the printed (2-decimal) figures
    assert speed_up == pytest.approx(two / one, abs=0.005 + two / one * (0.005 / two + 0.005 / one))
    def numbers(key: str) -> list[float]:
        line = next(x for x in lines if key in x).split(key, 1)[1]
        return [float(x) for x in re.findall(r"\d+\.\d+", line)]

    raw = numbers("1 process")[0]
    loader, vs_raw = numbers("DataLoader(0 workers)")[:2]
    assert vs_raw == pytest.approx(loader / raw, abs=0.005 + loader / raw * (0.05 / loader
                                                                            + 0.05 / raw))
    total = float(next(x for x in lines if "per episode on disk" in x).split()[1])
    groups = [float(x.split()[1]) for x in lines if x.startswith("  ") and x.endswith(" KiB")]
    assert len(groups) >= 4 and sum(groups) <= total + 0.1  # arrays fit in the files


def test_bench_shell_train_then_eval_smoke(capsys, tmp_path):
    ckpt = tmp_path / "shell.pt"
    assert bench_main(["train-shell", "--objects", "2", "--views", "1", "--steps", "3",
                       "--batch", "2", "--out", str(ckpt)]) == 0
    assert "trained on 2 shells of 2 synthetic objects" in capsys.readouterr().out
    assert bench_main(["eval-shell", "--checkpoint", str(ckpt), "--objects", "2",
                       "--views", "1"]) == 0
    rows = {line.split()[0] for line in capsys.readouterr().out.splitlines()[2:]}
    assert rows == {"unet", "entry", "mean-thickness"}
    assert bench_main(["eval-shell", "--checkpoint", str(tmp_path / "none.pt")]) == 2


def test_bench_shell_trains_on_the_named_set_s_training_items_only(capsys, tmp_path):
    ckpt = tmp_path / "shell.pt"
    assert bench_main(["train-shell", "--set", "ycb-like", "--objects", "3", "--views", "1",
                       "--steps", "2", "--batch", "2", "--out", str(ckpt)]) == 0
    assert "trained on 3 shells of 3 ycb-like objects" in capsys.readouterr().out
    saved = torch.load(ckpt, weights_only=False)
    assert saved["config"]["data"]["set_name"] == "ycb-like"
    names = saved["train_objects"]
    assert len(names) == 3 and all(split_of("ycb-like", n) == "train" for n in names)
    with pytest.raises(SystemExit):  # not a procedural set
        bench_main(["train-shell", "--set", "ycb", "--out", str(ckpt)])


def test_bench_grasps_smoke(capsys):
    assert bench_main(["grasps", "--objects", "1", "--per-object", "1"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0].split()[:3] == ["set", "objects", "trials"]
    rows = {r.split()[0]: r.split() for r in out.splitlines()[1:3]}
    assert set(rows) == {"synthetic", "ycb-like"}
    for name, r in rows.items():
        objects, trials, lifted, rate = int(r[1]), int(r[2]), int(r[3]), float(r[4][:-1])
        no_grasp = sum(f"{name}: no feasible grasp on" in x for x in out.splitlines())
        assert trials == objects - no_grasp  # one grasp tried on each object that has one
        assert lifted <= trials
        if trials:
            assert rate == pytest.approx(100 * lifted / trials, abs=0.05)


def test_the_scene_score_of_the_oracle_itself_is_zero(monkeypatch):
    from p2p_bench.micro import scenes
    from p2p_models.scene.representation import OracleScene

    holder = {}
    monkeypatch.setitem(scenes.BACKENDS, "oracle", lambda cfg: holder["oracle"])
    monkeypatch.setitem(scenes.DOWNSAMPLE, "oracle", 1)
    real_score = scenes.score_scene

    def score(scene, backends, cfg):
        cap = scene.config.capture
        holder["oracle"] = _Fitted(OracleScene(scene.snapshot, cap.near, cap.far))
        return real_score(scene, backends, cfg)

    monkeypatch.setattr(scenes, "score_scene", score)
    rows = scenes.run_scenes_bench(scenes.ScenesBenchConfig(episodes=1, backends=("oracle",)))
    assert {(r.task, r.median_mm, r.within_1cm) for r in rows} == {
        ("shelf", 0.0, 1.0), ("block-insertion", 0.0, 1.0)}


class _Fitted:
    """A scene representation that is already fitted (the oracle needs no captures)."""

    def __init__(self, rep):
        self.rep = rep

    def fit(self, captures):
        return self

    def render_depth(self, *args):
        return self.rep.render_depth(*args)


def test_bench_scenes_smoke(capsys):
    assert bench_main(["scenes", "--episodes", "1", "--backends", "tsdf"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:2] == ["task", "backend"]
    rows = {tuple(line.split()[:2]) for line in lines[1:] if line[:1].isalpha()}
    assert rows == {("shelf", "tsdf"), ("block-insertion", "tsdf")}


def test_bench_latency_smoke(capsys):
    assert bench_main(["latency", "--views", "2", "--orientations", "3"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("scoring 2 views x 3 orientations (6 maps)")
    assert "object encoder" in out and "peak RSS" in out
    stages = {x.rsplit(maxsplit=2)[0].strip(): float(x.split()[-2]) for x in out.splitlines()[1:]}
    assert set(stages) == {"view encoder", "object encoder", "correlation",
                           "decoder (before upsampling)"}
    total = float(out.split("maps): ")[1].split()[0])
    # times only, no bound between them: a test does not time (the 2-core CI machine once
    # gave the object encoder 0.288 s against a 0.021 s total, both best of 3)
    assert total > 0 and all(0 <= t for t in stages.values())


def test_the_scenes_benchmark_shows_progress_with_a_rate(capsys):
    from p2p_bench.micro.scenes import ScenesBenchConfig, run_scenes_bench

    rows = run_scenes_bench(ScenesBenchConfig(episodes=1, backends=("tsdf",)), progress=True)
    err = capsys.readouterr().err
    assert len(rows) == 2 and "scenes" in err and "2/2" in err
    assert "scene/s" in err or "s/scene" in err


def test_bench_train_step_smoke(capsys):
    assert bench_main(["train-step", "--volumes", "3", "--views", "2", "--resolution", "16"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("one training sample (3 volumes of 16^3, 2 views)")
    times = [float(x.split(":")[1].split()[0]) for x in lines[1:3]]
    ratio = float(lines[3].split(":")[1].strip().rstrip("x"))
    assert lines[1].startswith("  object stride 1") and lines[2].startswith("  object stride 2")
    assert min(times) > 0 and ratio > 0  # printed to 3 decimals: too coarse to compare here
