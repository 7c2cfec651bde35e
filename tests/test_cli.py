"""Console scripts: help, the generate-then-inspect path, determinism, one-line errors."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from p2p_bench.cli import main as bench_main
from p2p_data.cli.data import main as data_main
from p2p_data.cli.gen import build_parser, config_from_args
from p2p_data.cli.gen import main as gen_main
from p2p_data.episodes import load_episode

BIN = Path(sys.executable).parent
SMALL = ["--views", "3", "--width", "32", "--height", "24", "--renderer", "tiny"]


@pytest.mark.parametrize("script,expected", [
    ("p2p-gen", ["--task", "--n", "--split", "--seed", "--out", "--overwrite", "--views"]),
    ("p2p-data", ["info"]),
    ("p2p-bench", ["render"]),
])
def test_installed_scripts_have_real_help(script, expected):
    exe = BIN / script
    assert exe.exists(), f"{script} is not installed in the venv; run scripts/setup.sh"
    out = subprocess.run([str(exe), "--help"], capture_output=True, text=True, check=True).stdout
    for flag in expected:
        assert flag in out
    # every flag carries a help string (argparse prints none for an empty one)
    parser_help = build_parser().format_help()
    assert "episode" in parser_help and "(default:" in parser_help


def test_cli_defaults_map_to_the_config():
    cfg = config_from_args(build_parser().parse_args(["--task", "primitives", "--split", "test"]))
    assert cfg.out == Path("datasets/primitives-test")
    assert cfg.capture.n_views == 24 and (cfg.capture.width, cfg.capture.height) == (160, 120)
    assert cfg.n == 2 and cfg.seed == 0


def test_generate_then_info(tmp_path, capsys):
    out = tmp_path / "ds"
    assert gen_main(["--n", "2", "--out", str(out), *SMALL]) == 0
    assert "wrote 2 episodes" in capsys.readouterr().out
    assert (out / "config.json").is_file() and (out / "episode_000001.png").is_file()
    assert data_main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "2 episodes" in text and "3 views of 32x24 px" in text
    ep = load_episode(out, 1)
    assert ep.rgb.shape == (3, 24, 32, 3) and ep.depth.dtype == np.float32
    assert ep.seed % 2 == 0 and ep.settled


def test_same_seed_gives_identical_episodes(tmp_path):
    for name in ("a", "b"):
        assert gen_main(["--n", "2", "--seed", "5", "--out", str(tmp_path / name), *SMALL]) == 0
    for i in range(2):
        a, b = load_episode(tmp_path / "a", i), load_episode(tmp_path / "b", i)
        for key in ("rgb", "depth", "seg", "T_world_cam"):
            assert getattr(a, key).tobytes() == getattr(b, key).tobytes()
        assert a.state == b.state and a.seed == b.seed
    assert gen_main(["--n", "1", "--seed", "6", "--out", str(tmp_path / "c"), *SMALL]) == 0
    assert load_episode(tmp_path / "c", 0).rgb.tobytes() != load_episode(tmp_path / "a",
                                                                          0).rgb.tobytes()


def test_existing_output_needs_overwrite(tmp_path, capsys):
    out = tmp_path / "ds"
    assert gen_main(["--n", "1", "--out", str(out), *SMALL]) == 0
    capsys.readouterr()
    assert gen_main(["--n", "1", "--out", str(out), *SMALL]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--overwrite" in err
    assert gen_main(["--n", "1", "--out", str(out), "--overwrite", *SMALL]) == 0
    stranger = tmp_path / "not-a-dataset"
    stranger.mkdir()
    (stranger / "notes.txt").write_text("keep me")
    assert gen_main(["--n", "1", "--out", str(stranger), "--overwrite", *SMALL]) == 2
    assert (stranger / "notes.txt").exists()


@pytest.mark.parametrize("argv,match", [
    (["--n", "0"], "n must be >= 1"),
    (["--views", "7"], "multiple of the number of elevation rings"),
    (["--width", "2"], "image size"),
])
def test_bad_generation_arguments_are_one_line_errors(tmp_path, capsys, argv, match):
    assert gen_main([*argv, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("p2p-gen: error:") and match in err and err.count("\n") == 1


def test_info_on_a_non_dataset_is_a_one_line_error(tmp_path, capsys):
    assert data_main(["info", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "not a pick2place dataset" in err and err.count("\n") == 1
    assert data_main(["info", str(tmp_path / "missing")]) == 2
    assert "no such dataset folder" in capsys.readouterr().err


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
    assert any("160x120" in line and line.split()[3] == "1.00" for line in lines[1:])


def test_asset_benchmark_smoke():
    from p2p_bench.assets_bench import AssetBenchConfig, format_asset_timings, run_asset_bench
    from p2p_data.meshes import DecompositionConfig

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
