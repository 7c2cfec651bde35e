"""``p2p-bench run``: the smoke profile end to end into ``report``, caching and resuming."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from p2p_bench.cli.main import main as bench_main
from p2p_bench.methods.evaluation import journal_path
from p2p_bench.methods.trainer import loss_log_path, read_loss_log
from p2p_bench.tables.harness import (
    TrainCell,
    checkpoint_path,
    claim_runs,
    plan,
    rows_path,
    run_table,
    shell_path,
    skip_unplanned,
    write_skip,
)
from p2p_bench.tables.paper import METHOD_ORDER
from p2p_bench.tables.profiles import PROFILES, Profile
from p2p_data.errors import ConfigError, UserError
from p2p_data.seeding import episode_seed
from p2p_models.checkpoints import file_sha256


def test_plan_orders_cells_and_names_them():
    cells = plan("block-insertion", PROFILES["cpu"], METHOD_ORDER, (0, 1))
    assert len(cells) == 4 * 3 * 2  # 3 methods and the ablation, 3 demo counts, 2 seeds
    assert cells[0] == TrainCell("block-insertion", "gt-state", 1, 0)
    assert [c.n_demos for c in cells] == sorted(c.n_demos for c in cells)
    assert cells[-1].name == "pick2place-oracle-shell-n100-s1"
    assert cells[-1].column("ood") == "OOD_100"
    # the ablation's cell shares Pick2Place's checkpoint; its rows are its own
    assert checkpoint_path(Path("r"), cells[-1]) == checkpoint_path(Path("r"), cells[-3])
    assert cells[-3].name == "pick2place-n100-s1"
    assert rows_path(Path("r"), cells[-1], "id").name == "id-pick2place-oracle-shell-n100-s1.csv"
    shelf = plan("shelf", PROFILES["cpu"], ("transporter",), (3,))
    assert shelf == [TrainCell("shelf", "transporter", 0, 3)]
    assert shelf[0].name == "transporter-s3"
    assert shelf[0].column("limited") == "limited_workspace"


def test_profiles_are_validated():
    with pytest.raises(ConfigError, match="test_episodes"):
        Profile("x", test_episodes=0)
    with pytest.raises(ConfigError, match="demos"):
        Profile("x", demos=())


def test_a_runs_folder_keeps_its_profile(tmp_path):
    claim_runs(tmp_path / "r", PROFILES["smoke"])
    claim_runs(tmp_path / "r", PROFILES["smoke"])
    with pytest.raises(UserError, match="holds runs of profile 'smoke'"):
        claim_runs(tmp_path / "r", PROFILES["cpu"])


def test_bad_run_arguments_are_one_line_errors(tmp_path, capsys):
    assert bench_main(["run", "--table", "shelf", "--hours", "0", "--runs",
                       str(tmp_path)]) == 2
    assert "--hours must be > 0" in capsys.readouterr().err
    with pytest.raises(UserError, match="methods must be among"):
        run_table("shelf", PROFILES["smoke"], tmp_path / "r", methods=("ravens",))


def _csv(path):
    return list(csv.reader(open(path)))


@pytest.fixture(scope="module")
def block_runs(tmp_path_factory):
    runs = tmp_path_factory.mktemp("runs") / "smoke"
    assert bench_main(["run", "--table", "block-insertion", "--profile", "smoke", "--runs",
                       str(runs), "--no-progress"]) == 0
    return runs


def test_block_smoke_run_writes_every_cell_and_report_fills_table1(block_runs, tmp_path):
    for cell in plan("block-insertion", PROFILES["smoke"], METHOD_ORDER, (0,)):
        assert checkpoint_path(block_runs, cell).exists()
        # the loss of every optimiser step, beside the checkpoint, matching its metrics
        losses = read_loss_log(loss_log_path(checkpoint_path(block_runs, cell)))
        steps = PROFILES["smoke"].train_request(cell.method, "block-insertion", "", 1, 0).steps
        ckpt = torch.load(checkpoint_path(block_runs, cell), weights_only=True)
        assert len(losses) == steps, cell
        assert float(np.mean(losses[-50:])) == pytest.approx(ckpt["metrics"]["final_loss"])
        for setting in ("id", "ood"):
            rows = list(csv.DictReader(open(rows_path(block_runs, cell, setting))))
            assert len(rows) == 1
            r = rows[0]
            assert (r["method"], r["setting"], r["n_demos"], r["train_seed"]) == \
                (cell.method, setting, "1", "0")
            assert int(r["episode_seed"]) == episode_seed(0, "block-insertion", "test", 0)
    # Pick2Place decides on the runs folder's learned shell; its ablation, on the same
    # checkpoint, on the true shell
    learned, oracle = (json.loads(rows_path(block_runs, TrainCell("block-insertion", m, 1, 0),
                                            "id").with_suffix(".json").read_text())
                       for m in ("pick2place", "pick2place-oracle-shell"))
    assert learned["checkpoint"] == oracle["checkpoint"]
    shell = shell_path(block_runs, "block-insertion")
    assert learned["candidates"]["shell_checkpoint"] == str(shell)
    assert (learned["candidates"]["shell"], oracle["candidates"]["shell"]) == ("learned",
                                                                               "oracle")
    assert shell.exists() and shell.name == "shell_unet.pt"  # block insertion: unframed
    assert bench_main(["report", "--runs", str(block_runs), "--out", str(tmp_path)]) == 0
    t1 = _csv(tmp_path / "table1_block_insertion.csv")
    for row in t1[1:3]:  # the ladder: no demos, so every demo column holds its rows
        assert [x in ("0.0", "100.0") for x in row[1:]] == [True] * 6, row
    for row in t1[3:]:
        assert row[1] in ("0.0", "100.0") and row[4] in ("0.0", "100.0")  # ID_1, OOD_1
        assert row[2:4] == ["", ""] and row[5:] == ["", ""]
    oracle = list(csv.DictReader(open(block_runs / "rows" / "block-insertion" / "oracle"
                                      / "id-oracle.csv")))
    assert [r["success"] for r in oracle] == ["1"]  # the demonstrator
    long = list(csv.DictReader(open(tmp_path / "results_long.csv")))
    assert {r["note"] for r in long if r["table"] == "block-insertion"} == \
        {"", "not run: profile smoke trains on 1 demos only"}
    assert {r["note"] for r in long if r["table"] == "shelf"} == \
        {"no result rows for this cell in the runs folder"}


def test_a_rerun_keeps_finished_stages_and_resumes_a_missing_one(block_runs, capsys):
    cell = TrainCell("block-insertion", "transporter", 1, 0)
    ckpt_time = checkpoint_path(block_runs, cell).stat().st_mtime_ns
    rows_path(block_runs, cell, "ood").unlink()  # as if killed during that evaluation
    assert bench_main(["run", "--table", "block-insertion", "--profile", "smoke", "--runs",
                       str(block_runs), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "1 evaluations run, 11 kept from earlier runs" in out  # 4 of them the ladder's
    assert "evaluate transporter-n1-s0 on block-insertion ood" in out
    assert "train transporter-n1-s0" not in out  # its checkpoint is kept
    assert checkpoint_path(block_runs, cell).stat().st_mtime_ns == ckpt_time
    assert rows_path(block_runs, cell, "ood").exists()
    assert bench_main(["run", "--table", "block-insertion", "--profile", "smoke", "--runs",
                       str(block_runs), "--no-progress"]) == 0
    assert "0 evaluations run, 12 kept" in capsys.readouterr().out


def test_an_hours_budget_leaves_stages_for_a_later_run(tmp_path):
    c = run_table("block-insertion", PROFILES["smoke"], tmp_path, methods=("gt-state",),
                  hours=1e-9, progress=False)
    assert c == {"run": 0, "cached": 0, "skipped": 0, "left": 2 + 4}  # + the ladder's
    assert not list((tmp_path / "rows").rglob("*.csv"))


def test_an_evaluation_cut_off_by_the_hours_resumes_in_the_next_run(tmp_path, monkeypatch):
    from dataclasses import replace
    from types import SimpleNamespace

    import p2p_bench.methods.evaluation as ev
    import p2p_bench.tables.harness as harness

    clock, seeds, real = [0.0], [], ev.rollout
    fake = SimpleNamespace(monotonic=lambda: clock[0], perf_counter=lambda: clock[0])
    monkeypatch.setattr(ev, "time", fake)
    monkeypatch.setattr(harness, "time", fake)

    def one_second_each(decider, task, task_cfg, seed, lib):
        clock[0] += 1
        seeds.append(seed)
        return real(decider, task, task_cfg, seed, lib)

    monkeypatch.setattr(ev, "rollout", one_second_each)
    profile, say = replace(PROFILES["smoke"], test_episodes=2), lambda line: None
    c = harness.run_ladder("block-insertion", profile, tmp_path, harness.TestObjects(), False, say,
                           stop_at=0.5)  # the first episode starts at 0, the second at 1
    assert c == {"run": 0, "cached": 0, "skipped": 0, "left": 4} and len(seeds) == 1
    out = harness.ladder_rows_path(tmp_path, "block-insertion", "oracle", "id")
    assert not out.exists() and len(journal_path(out.with_suffix(".part")).read_text()
                                     .splitlines()) == 2  # its run, its one finished row
    seeds.clear()
    c = harness.run_ladder("block-insertion", profile, tmp_path, harness.TestObjects(), False, say)
    assert c["run"] == 4 and len(seeds) == 1 + 3 * 2  # oracle id ran its second episode only
    assert seeds[0] == episode_seed(0, "block-insertion", "test", 1)
    assert json.loads(out.with_suffix(".json").read_text())["resumed_episodes"] == 1
    assert [r[5] for r in _csv(out)[1:]] == ["0", "1"]  # the episode column


def test_shelf_smoke_run_and_report_fills_table2(shelf_runs, capsys):
    runs = shelf_runs  # the committed framed UNet: the rounds make attempts to learn from
    assert bench_main(["run", "--table", "shelf", "--profile", "smoke", "--runs", str(runs),
                       "--no-progress"]) == 0
    assert bench_main(["report", "--runs", str(runs)]) == 0
    t2 = _csv(runs / "table2_shelf.csv")
    assert [r[0] for r in t2[1:]] == [
        "Oracle (demonstrator)", "Oracle-choice (ground truth over Pick2Place's candidates)",
        "GT-State MLP", "TransporterNet-SE(3)", "Pick2Place",
        "Pick2Place, oracle shell (ablation)"]
    # the shelf's object view is framed: its learned shell is a UNet trained for that framing
    shell = shell_path(runs, "shelf")
    assert shell.name == "shell_unet-fill70.pt" and shell.exists()
    assert not (runs / "checkpoints" / "shell_unet.pt").exists()
    rows = json.loads(rows_path(runs, TrainCell("shelf", "pick2place", 0, 0), "full")
                      .with_suffix(".json").read_text())
    assert rows["candidates"]["shell_checkpoint"] == str(shell)
    # every shelf cell learned from the trial-and-error rounds, chosen on that same shell
    rounds = list(csv.DictReader(open(runs / "trials" / "shelf" / "rounds.csv")))
    assert len(rounds) == PROFILES["smoke"].shelf_rounds
    saved = json.loads((runs / "trials" / "shelf" / "trials.json").read_text())
    assert saved["shell_sha256"] == file_sha256(str(shell))
    assert rounds[0]["policy"].endswith(f"learned shell {file_sha256(str(shell))[:12]}")
    long = {(r["method"], r["column"]): r
            for r in csv.DictReader(open(runs / "results_long.csv")) if r["table"] == "shelf"}
    for (method, _), r in long.items():
        # a baseline's cell is computed, or says that its training had nothing to learn from
        if method == "oracle-choice":  # ground truth among Pick2Place's placements
            assert r["episodes"] == "1" and r["note"] == "", r
            continue
        if method == "oracle":  # the ground-truth planner: every scene is solvable
            assert r["episodes"] == "1" and r["successes"] == "1", r
            continue
        assert r["episodes"] == "1" or (method != "pick2place" and r["note"].startswith(
            "training failed: no successful attempt to learn from")), r
    for cell in plan("shelf", PROFILES["smoke"], METHOD_ORDER, (0,)):
        skip = runs / "rows" / "shelf" / cell.method / "limited_workspace.skip.json"
        assert rows_path(runs, cell, "limited").exists() != skip.exists()
        if skip.exists():
            assert json.loads(skip.read_text())["column"] == "limited_workspace"


def test_a_reason_is_kept_only_for_cells_without_rows(tmp_path):
    rows = tmp_path / "rows" / "block-insertion"
    write_skip(tmp_path, "block-insertion", "gt-state", "ID_1", "training failed: earlier run")
    (rows / "gt-state" / "id-gt-state-n1-s0.csv").write_text("method\n")  # a later run's rows
    skip_unplanned(tmp_path, "block-insertion", PROFILES["smoke"], ("pick2place",))
    assert sorted(p.stem for p in (rows / "gt-state").glob("*.skip.json")) == \
        ["ID_10.skip", "ID_100.skip", "OOD_1.skip", "OOD_10.skip", "OOD_100.skip"]
    assert sorted(p.stem for p in (rows / "pick2place").glob("*.skip.json")) == \
        ["ID_10.skip", "ID_100.skip", "OOD_10.skip", "OOD_100.skip"]
    assert "left gt-state out" in (rows / "gt-state" / "OOD_1.skip.json").read_text()


def test_a_left_out_method_keeps_the_reason_recorded_for_it(tmp_path):
    why = "not run since the action space changed: to be retrained"
    write_skip(tmp_path, "block-insertion", "transporter", "ID_10", why)
    skip_unplanned(tmp_path, "block-insertion", PROFILES["smoke"], ("gt-state",))
    rows = tmp_path / "rows" / "block-insertion" / "transporter"
    assert json.loads((rows / "ID_10.skip.json").read_text())["reason"] == why
    assert "left transporter out" in (rows / "ID_1.skip.json").read_text()


def _rows_without_timing(runs):
    """Every rows file's rows, decision time left out (the one column a clock decides)."""
    out = {}
    for p in sorted((runs / "rows").rglob("*.csv")):
        rows = list(csv.DictReader(open(p)))
        out[str(p.relative_to(runs))] = [{k: v for k, v in r.items() if k != "decision_s"}
                                         for r in rows]
    return out


@pytest.mark.slow  # a whole smoke table again, on 2 workers: about 2 minutes
def test_a_table_on_a_dask_cluster_gives_the_local_run_s_rows(block_runs, tmp_path, capsys):
    import distributed

    runs = tmp_path / "dask"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None, silence_logs=40) as cluster:
        assert bench_main(["run", "--table", "block-insertion", "--profile", "smoke",
                           "--runs", str(runs), "--scheduler", cluster.scheduler_address,
                           "--no-progress"]) == 0
        out = capsys.readouterr().out
        assert "12 evaluations run, 0 kept" in out and "[3/3]" in out  # 3 checkpoints
        assert _rows_without_timing(runs) == _rows_without_timing(block_runs)
        for cell in plan("block-insertion", PROFILES["smoke"], METHOD_ORDER, (0,)):
            assert loss_log_path(checkpoint_path(runs, cell)).exists()
        # the same cache as a local run: everything is kept
        assert bench_main(["run", "--table", "block-insertion", "--profile", "smoke",
                           "--runs", str(runs), "--scheduler", cluster.scheduler_address,
                           "--no-progress"]) == 0
        assert "0 evaluations run, 12 kept" in capsys.readouterr().out


def test_hours_are_refused_on_a_cluster(tmp_path, capsys):
    assert bench_main(["run", "--table", "block-insertion", "--profile", "smoke", "--runs",
                       str(tmp_path / "r"), "--scheduler", "tcp://127.0.0.1:9", "--hours",
                       "1"]) == 2
    assert "--hours bounds a local run" in capsys.readouterr().err


def test_the_committed_cpu_rounds_are_the_cpu_profile_s():
    """``p2p-bench run --table shelf --profile cpu --runs results/cpu`` resumes the committed
    rounds (the same trials settings and shell UNet, as many rounds), never refuses them."""
    from p2p_bench.methods.trials import _data_settings, _saved

    root = Path(__file__).resolve().parents[3] / "results" / "cpu"
    saved = json.loads((root / "trials" / "shelf" / "trials.json").read_text())
    cfg = PROFILES["cpu"].trials_config("shelf", root / "checkpoints" / "shell_unet-fill70.pt")
    assert _data_settings(saved) == _data_settings(_saved(cfg))
    assert saved["rounds"] == cfg.rounds
    assert json.loads((root / "run.json").read_text())["profile"]["shelf_rounds"] == cfg.rounds
