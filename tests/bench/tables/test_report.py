"""``p2p-bench report`` on a hand-made runs folder: every cell, interval and paper value."""

import csv
import json

import pytest

from p2p_bench.cli.main import main as bench_main
from p2p_bench.methods.evaluation import COLUMNS
from p2p_bench.tables.paper import PAPER
from p2p_bench.tables.report import LONG_COLUMNS, report
from p2p_data.errors import UserError


def _rows(method, table, setting, n_demos, seed, successes, episodes, first_seed=1000):
    return [{"method": method, "table": table, "setting": setting, "n_demos": n_demos,
             "train_seed": seed, "episode": i, "episode_seed": first_seed + i,
             "success": int(i < successes), "reason": "success" if i < successes else "x",
             "decision_s": 0.5, "ravens_success": ""} for i in range(episodes)]


def _write(path, rows):
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)


B, S = "block-insertion", "shelf"


@pytest.fixture
def runs(tmp_path):
    r = tmp_path / "runs" / "rows"
    _write(r / B / "p2p" / "a.csv", _rows("pick2place", B, "id", 10, 0, 2, 10))
    _write(r / B / "p2p" / "b.csv", _rows("pick2place", B, "id", 10, 1, 1, 10))  # pooled: 3/20
    _write(r / B / "p2p" / "c.csv", _rows("pick2place", B, "ood", 10, 0, 0, 20))
    _write(r / B / "tn.csv", _rows("transporter", B, "id", 1, 0, 10, 20))
    _write(r / B / "gt.csv", _rows("gt-state", B, "id", 100, 0, 20, 20))
    _write(r / S / "tn.csv", _rows("transporter", S, "full", 3, 0, 1, 1))
    _write(r / S / "p2p.csv", _rows("pick2place", S, "limited", 3, 0, 0, 1))
    _write(r / B / "oracle.csv", _rows("oracle", B, "id", "", "", 2, 20))
    _write(r / B / "tn5.csv", _rows("transporter", B, "id", 5, 0, 3, 5))
    (r / S / "gt-state").mkdir(parents=True)
    (r / S / "gt-state" / "fully_accessible.skip.json").write_text(json.dumps(
        {"table": S, "method": "gt-state", "column": "fully_accessible",
         "reason": "training failed: no successful attempt to learn from"}))
    return tmp_path / "runs"


# (table, method, column): (success %, low, high, successes, episodes, seeds, paper, diff);
# the intervals are the published Wilson values for these counts
EXPECTED = {
    (B, "pick2place", "ID_10"): ("15.0", "5.2", "36.0", 3, 20, "0;1", "85.0", "-70.0"),
    (B, "pick2place", "OOD_10"): ("0.0", "0.0", "16.1", 0, 20, "0", "72.0", "-72.0"),
    (B, "transporter", "ID_1"): ("50.0", "29.9", "70.1", 10, 20, "0", "28.0", "22.0"),
    (B, "gt-state", "ID_100"): ("100.0", "83.9", "100.0", 20, 20, "0", "1.0", "99.0"),
    (S, "transporter", "fully_accessible"): ("100.0", "20.7", "100.0", 1, 1, "0", "80.0",
                                             "20.0"),
    (S, "pick2place", "limited_workspace"): ("0.0", "0.0", "79.3", 0, 1, "0", "78.0",
                                             "-78.0"),
}
# the ladder's rows count in every demo column of their setting, with no paper value
EXPECTED.update({(B, "oracle", col): ("10.0", "2.8", "30.1", 2, 20, "", "", "")
                 for col in ("ID_1", "ID_10", "ID_100")})


def test_every_cell_interval_and_paper_value(runs, tmp_path):
    _, files, left_out = report(runs, tmp_path / "out")
    assert [f.name for f in files] == ["table1_block_insertion.csv", "table2_shelf.csv",
                                       "results_long.csv"]
    long = list(csv.DictReader(open(tmp_path / "out" / "results_long.csv")))
    # 2 rungs, 3 methods and 1 ablation, in 6 + 2 columns
    assert tuple(long[0]) == LONG_COLUMNS and len(long) == 6 * 6 + 6 * 2
    for row in long:
        key = (row["table"], row["method"], row["column"])
        paper = PAPER[key[0]].get(key[1], {}).get(key[2])
        assert row["paper_pct"] == ("" if paper is None else f"{paper:.1f}")
        if key in EXPECTED:
            got = tuple(row[k] for k in ("success_pct", "ci_low_pct", "ci_high_pct"))
            got += (int(row["successes"]), int(row["episodes"]), row["train_seeds"],
                    row["paper_pct"], row["diff_pct"])
            assert got == EXPECTED[key], key
            assert row["note"] == ""
        else:
            assert (row["success_pct"], row["ci_low_pct"], row["episodes"], row["diff_pct"]) \
                == ("", "", "0", ""), key
            want = ("training failed: no successful attempt to learn from"
                    if key == (S, "gt-state", "fully_accessible")
                    else "no result rows for this cell in the runs folder")
            assert row["note"] == want, key
    assert left_out == {"transporter block-insertion id (5 demos)": 5}


def test_tables_are_in_the_papers_layout(runs, tmp_path):
    report(runs, tmp_path / "out")
    t1 = list(csv.reader(open(tmp_path / "out" / "table1_block_insertion.csv")))
    assert t1 == [["method", "ID_1", "ID_10", "ID_100", "OOD_1", "OOD_10", "OOD_100"],
                  ["Oracle (demonstrator)", "10.0", "10.0", "10.0", "", "", ""],
                  ["Oracle-choice (ground truth over Pick2Place's candidates)", "", "", "",
                   "", "", ""],
                  ["GT-State MLP", "", "", "100.0", "", "", ""],
                  ["TransporterNet-SE(3)", "50.0", "", "", "", "", ""],
                  ["Pick2Place", "", "15.0", "", "", "0.0", ""],
                  ["Pick2Place, oracle shell (ablation)", "", "", "", "", "", ""]]
    t2 = list(csv.reader(open(tmp_path / "out" / "table2_shelf.csv")))
    assert t2 == [["method", "fully_accessible", "limited_workspace"],
                  ["Oracle (demonstrator)", "", ""],
                  ["Oracle-choice (ground truth over Pick2Place's candidates)", "", ""],
                  ["GT-State MLP", "", ""],
                  ["TransporterNet-SE(3)", "100.0", ""],
                  ["Pick2Place", "", "0.0"],
                  ["Pick2Place, oracle shell (ablation)", "", ""]]


def test_report_command_prints_markdown_with_reasons(runs, tmp_path, capsys):
    assert bench_main(["report", "--runs", str(runs), "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "| Pick2Place | n/a[1] (1) | 15.0 [5.2-36.0] (85) |" in out
    assert "[1] no result rows for this cell in the runs folder" in out
    assert "[2] training failed: no successful attempt to learn from" in out
    assert "| Oracle (demonstrator) | 10.0 [2.8-30.1] | 10.0 [2.8-30.1] |" in out
    assert "transporter block-insertion id (5 demos): 5" in out
    assert (tmp_path / "o" / "table2_shelf.csv").exists()


def test_the_same_episode_twice_is_refused(runs):
    _write(runs / "rows" / B / "again.csv", _rows("pick2place", B, "ood", 10, 0, 0, 1))
    with pytest.raises(UserError, match=r"episode 1000 of pick2place .* is in both"):
        report(runs, runs / "out")


@pytest.mark.parametrize("make,match", [
    (lambda d: None, "holds no rows/ folder"),
    (lambda d: (d / "rows").mkdir() or (d / "rows" / "x.csv").write_text("a,b\n1,2\n"),
     "is not a file of result rows"),
])
def test_bad_runs_folders_are_one_line_errors(tmp_path, capsys, make, match):
    d = tmp_path / "r"
    d.mkdir()
    make(d)
    assert bench_main(["report", "--runs", str(d)]) == 2
    err = capsys.readouterr().err
    assert match in err and "Traceback" not in err


def test_the_committed_tables_are_what_the_committed_rows_give(tmp_path):
    """results/cpu's (and the superseded parallel-jaw run's) CSVs are regenerated, byte for
    byte, by ``p2p-bench report`` from the rows committed beside them (so a table cell never
    drifts from its rows)."""
    from pathlib import Path

    for name in ("cpu", "cpu-parallel-jaw"):
        runs = Path(__file__).resolve().parents[3] / "results" / name
        cells, files, _ = report(runs, tmp_path / name)
        assert len(cells) == 48
        for f in files:
            assert f.read_bytes() == (runs / f.name).read_bytes(), (name, f.name)


def test_committed_rows_name_the_committed_checkpoint_they_were_decided_with():
    """Where a committed rows file records its checkpoint's SHA-256 (since 2026-12-20), the
    checkpoint committed for that cell in results/cpu/checkpoints is that file, byte for
    byte, and so is the shell UNet: ``evaluate`` re-makes the cell from what is committed."""
    from pathlib import Path

    from p2p_models.checkpoints import file_sha256

    runs = Path(__file__).resolve().parents[3] / "results" / "cpu"
    checked = set()
    for rows in sorted((runs / "rows" / "block-insertion").glob("*/*.json")):
        saved = json.loads(rows.read_text())
        if not saved.get("checkpoint_sha256"):
            continue
        cell = rows.stem.split("-", 1)[1].replace("pick2place-oracle-shell", "pick2place")
        ckpt = runs / "checkpoints" / "block-insertion" / f"{cell}.pt"
        assert file_sha256(ckpt) == saved["checkpoint_sha256"], rows.name
        if saved.get("shell_sha256"):
            assert file_sha256(runs / "checkpoints" / "shell_unet.pt") == \
                saved["shell_sha256"], rows.name
        checked.add(rows.name)
    # the 100-demo cells (an ensemble since 2026-12-21) were decided with one recorded
    assert {f"{s}-{m}-n100-s0.json" for s in ("id", "ood")
            for m in ("pick2place", "pick2place-oracle-shell")} <= checked


def test_rows_written_before_strict_success_are_read_with_it_empty(tmp_path):
    from p2p_bench.methods.evaluation import LEGACY_COLUMNS
    from p2p_bench.tables.report import read_rows

    path = tmp_path / "runs" / "rows" / B / "old.csv"
    path.parent.mkdir(parents=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=LEGACY_COLUMNS[0], extrasaction="ignore")
        w.writeheader()
        w.writerows(_rows("pick2place", B, "id", 10, 0, 2, 3))
    rows, _ = read_rows(tmp_path / "runs")
    assert [r["strict_success"] for r in rows] == ["", "", ""]
    assert [r["detail"] for r in rows] == ["", "", ""]
    assert [r["success"] for r in rows] == ["1", "1", "0"]
