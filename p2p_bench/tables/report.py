"""``p2p-bench report``: the paper's two tables from a runs directory's per-episode rows.

Input: every CSV of per-episode rows (:data:`p2p_bench.methods.evaluation.COLUMNS`) under
``RUNS/rows/``, and every ``*.skip.json`` there (a cell the harness could not compute, with
its reason). Rows outside the tables' cells (5 demos, a parallel-jaw setting) are counted and
left out. Above the paper's three methods sit the ladder's rungs, ``oracle`` (the task's
demonstrator) and ``oracle-choice`` (ground truth over Pick2Place's candidates): they train
on nothing, so a row of theirs counts in every demo column of its setting, and they have no
paper value. Below them sits the ablation ``pick2place-oracle-shell`` (Pick2Place's
checkpoints on the true shell instead of the learned one), also without a paper value.

A cell is (table, method, column). Block insertion's column is the test setting and the
number of demonstrations (``ID_10``); the shelf's is its setting (``fully_accessible``).
A cell pools every test episode of every training seed: success % is successes / episodes,
its 95% Wilson interval is on the pooled counts, and the paper's value and the difference
(ours - paper, percentage points) sit beside it. A cell without rows is empty, and
``note`` says why: the harness's reason where it recorded one, otherwise that no rows exist.

Outputs (in ``--out``): ``table1_block_insertion.csv`` and ``table2_shelf.csv`` (rows: the
rungs, the three methods and the ablation; columns as the paper's; success %, one decimal,
empty where not computed) and ``results_long.csv`` (one row per cell,
:data:`LONG_COLUMNS`). Rows are pooled with a pandas ``groupby`` and the tables written
from the long frame with ``pivot``.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from p2p_bench.methods.evaluation import COLUMNS as ROW_COLUMNS
from p2p_bench.methods.evaluation import LEGACY_COLUMNS, wilson
from p2p_bench.tables.paper import (
    COLUMNS,
    LADDER,
    METHOD_LABELS,
    PAPER,
    PAPER_TABLES,
    REPORT_ORDER,
    TABLE_FILES,
    TABLES,
)
from p2p_data.errors import UserError

CSV_LINE_END = "\r\n"
"""The csv module's line ending, which the committed tables were first written with."""
LONG_COLUMNS = ("table", "method", "column", "success_pct", "ci_low_pct", "ci_high_pct",
                "successes", "episodes", "train_seeds", "n_demos", "paper_pct", "diff_pct",
                "note")
ROWS_DIR = "rows"


@dataclass(frozen=True)
class Cell:
    """One table cell's pooled result; ``episodes == 0`` when nothing was computed."""

    table: str
    method: str
    column: str
    successes: int
    episodes: int
    train_seeds: tuple[str, ...]
    n_demos: tuple[str, ...]
    note: str

    @property
    def success_pct(self) -> float | None:
        return None if self.episodes == 0 else round(100 * self.successes / self.episodes, 1)

    @property
    def interval_pct(self) -> tuple[float, float] | None:
        if self.episodes == 0:
            return None
        lo, hi = wilson(self.successes, self.episodes)
        return round(100 * lo, 1), round(100 * hi, 1)

    @property
    def paper_pct(self) -> float | None:
        """The paper's value; None for a rung of the ladder (the paper has none)."""
        value = PAPER[self.table].get(self.method, {}).get(self.column)
        return None if value is None else float(value)


def columns_of(row: dict[str, str]) -> list[str]:
    """The table columns a result row belongs to (module docstring): one for a method's
    row, every demo column of its setting for a ladder row, none for a row outside the
    tables (another method, setting or number of demos)."""
    table = PAPER_TABLES.get(row["table"])
    if table is None or row["method"] not in REPORT_ORDER:
        return []
    if row["method"] in LADDER:
        found = [table.column(row["setting"], n) for n in (table.demos or (0,))]
    else:
        n = int(row["n_demos"]) if row["n_demos"].isdigit() else -1
        found = [table.column(row["setting"], n)]
    return [c for c in found if c is not None]


def left_out(rows: list[dict[str, str]]) -> dict[str, int]:
    """Rows outside the paper's cells, counted by method, table, setting and demos."""
    out: dict[str, int] = {}
    for r in rows:
        if not columns_of(r):
            k = f"{r['method']} {r['table']} {r['setting']} ({r['n_demos'] or '-'} demos)"
            out[k] = out.get(k, 0) + 1
    return out


def read_rows(runs: Path) -> tuple[list[dict[str, str]], dict[tuple[str, str, str], str]]:
    """Every result row under ``runs/rows`` and every recorded skip reason by cell."""
    root = Path(runs) / ROWS_DIR
    if not root.is_dir():
        raise UserError(f"{runs} holds no {ROWS_DIR}/ folder of result rows; give the --runs "
                        f"folder of p2p-bench run")
    rows, seen = [], {}
    for path in sorted(root.rglob("*.csv")):
        with open(path, newline="") as f:
            reader = csv.DictReader(f, restval="")
            if tuple(reader.fieldnames or ()) not in (ROW_COLUMNS, *LEGACY_COLUMNS):
                raise UserError(f"{path} is not a file of result rows: its header is "
                                f"{reader.fieldnames}, expected {list(ROW_COLUMNS)}")
            for row in reader:
                row.setdefault("strict_success", "")
                row.setdefault("detail", "")
                key = tuple(row[k] for k in ("method", "table", "setting", "n_demos",
                                              "train_seed", "episode_seed"))
                if key in seen:
                    raise UserError(f"episode {row['episode_seed']} of {row['method']} "
                                    f"({row['setting']}, {row['n_demos']} demos, seed "
                                    f"{row['train_seed']}) is in both {seen[key]} and {path}; "
                                    f"remove one")
                seen[key] = path
                rows.append(row)
    skips = {}
    for path in sorted(root.rglob("*.skip.json")):
        s = json.loads(path.read_text())
        skips[(s["table"], s["method"], s["column"])] = s["reason"]
    return rows, skips


def _pooled(rows: list[dict[str, str]]) -> pd.DataFrame:
    """Rows of the paper's cells pooled per (table, method, column): successes, episodes,
    and the training seeds and demo counts they came from."""
    df = pd.DataFrame(rows, columns=list(ROW_COLUMNS), dtype=str)
    df["column"] = [columns_of(r) for r in rows]
    df = df.explode("column").dropna(subset=["column"]).astype({"success": int})
    return df.groupby(["table", "method", "column"]).agg(
        successes=("success", "sum"), episodes=("success", "size"),
        train_seeds=("train_seed", lambda s: tuple(sorted(set(s)))),
        n_demos=("n_demos", lambda s: tuple(sorted(set(s)))))


def cells(rows: list[dict[str, str]], skips: dict[tuple[str, str, str], str]) -> list[Cell]:
    """Every cell of both tables, in the paper's order, pooled from ``rows``."""
    pooled = _pooled(rows)
    out = []
    for table in TABLES:
        for method in REPORT_ORDER:
            for column in COLUMNS[table]:
                key = (table, method, column)
                if key in pooled.index:
                    p = pooled.loc[key]
                    out.append(Cell(table, method, column, int(p.successes), int(p.episodes),
                                    p.train_seeds, p.n_demos, ""))
                else:
                    note = skips.get(key, "no result rows for this cell in the runs folder")
                    out.append(Cell(table, method, column, 0, 0, (), (), note))
    return out


def _fmt(x: float | None) -> str:
    return "" if x is None else f"{x:.1f}"


def long_row(c: Cell) -> dict[str, Any]:
    ci, pct = c.interval_pct, c.success_pct
    return {"table": c.table, "method": c.method, "column": c.column,
            "success_pct": _fmt(pct), "ci_low_pct": _fmt(ci and ci[0]),
            "ci_high_pct": _fmt(ci and ci[1]), "successes": c.successes,
            "episodes": c.episodes, "train_seeds": ";".join(c.train_seeds),
            "n_demos": ";".join(c.n_demos), "paper_pct": _fmt(c.paper_pct),
            "diff_pct": ("" if pct is None or c.paper_pct is None
                         else _fmt(round(pct - c.paper_pct, 1))),
            "note": c.note}


def write_tables(all_cells: list[Cell], out: Path) -> list[Path]:
    """The two tables and the long CSV (module docstring); returns the files written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    long = pd.DataFrame([long_row(c) for c in all_cells], columns=list(LONG_COLUMNS))
    written = []
    for table in TABLES:
        wide = (long[long["table"] == table]
                .pivot(index="method", columns="column", values="success_pct")
                .reindex(index=list(REPORT_ORDER), columns=list(COLUMNS[table])))
        wide.index = pd.Index([METHOD_LABELS[m] for m in wide.index], name="method")
        wide.columns.name = None
        path = out / TABLE_FILES[table]
        wide.to_csv(path, lineterminator=CSV_LINE_END)
        written.append(path)
    path = out / "results_long.csv"
    long.to_csv(path, index=False, lineterminator=CSV_LINE_END)
    return [*written, path]


def markdown(all_cells: list[Cell]) -> str:
    """Both tables as markdown: ours [95% interval] (paper), empty cells footnoted."""
    parts, notes = [], []
    for table in TABLES:
        cols = COLUMNS[table]
        lines = [f"**{TABLE_FILES[table]}**: success % [95% Wilson] (paper)", "",
                 "| method | " + " | ".join(cols) + " |",
                 "|---|" + "---|" * len(cols)]
        for method in REPORT_ORDER:
            by_col = {c.column: c for c in all_cells if c.table == table and c.method == method}
            cells_md = []
            for col in cols:
                c = by_col[col]
                if c.success_pct is None:
                    if c.note not in notes:
                        notes.append(c.note)
                    cells_md.append(f"n/a[{notes.index(c.note) + 1}]{_paper(c)}")
                else:
                    lo, hi = c.interval_pct  # type: ignore[misc]
                    cells_md.append(f"{c.success_pct:.1f} [{lo:.1f}-{hi:.1f}]{_paper(c)}")
            lines.append(f"| {METHOD_LABELS[method]} | " + " | ".join(cells_md) + " |")
        parts.append("\n".join(lines))
    text = "\n\n".join(parts)
    if notes:
        text += "\n\n" + "\n".join(f"[{i + 1}] {n}" for i, n in enumerate(notes))
    return text


def _paper(c: Cell) -> str:
    return "" if c.paper_pct is None else f" ({c.paper_pct:.0f})"


def report(runs: Path, out: Path) -> tuple[list[Cell], list[Path], dict[str, int]]:
    """Read ``runs``, write the tables to ``out``; returns the cells, the files written and
    the rows left out (:func:`left_out`)."""
    rows, skips = read_rows(runs)
    all_cells = cells(rows, skips)
    return all_cells, write_tables(all_cells, out), left_out(rows)
