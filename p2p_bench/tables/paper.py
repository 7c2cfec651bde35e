"""The paper's two result tables, in its layout: what ``p2p-bench report`` compares against.

Values are task success rates in percent, copied from the paper's LaTeX source (Table I,
``tab:block-insertion result``; Table II, ``tab:shelf result``). Table I's columns are the
test setting (``ID``, ``OOD``) and the number of training demonstrations (1, 10, 100);
Table II's are the shelf's two settings. Methods are named as this package's ``--method``
values; :data:`METHOD_LABELS` gives the paper's row names.
"""

from __future__ import annotations

from dataclasses import dataclass

METHOD_ORDER = ("gt-state", "transporter", "pick2place", "pick2place-oracle-shell")
"""The paper's methods in its order (Pick2Place on the learned shell, as the paper), then
the ablation of Pick2Place's shell (the same checkpoints on the true shell; no paper
value): the rows the harness trains and evaluates."""
LADDER = ("oracle", "oracle-choice")
"""The rungs above the methods (:mod:`p2p_bench.methods.oracle`): no training, no demo count;
a row of theirs counts in every demo column of its setting."""
REPORT_ORDER = (*LADDER, *METHOD_ORDER)
METHOD_LABELS = {"gt-state": "GT-State MLP", "transporter": "TransporterNet-SE(3)",
                 "pick2place": "Pick2Place",
                 "pick2place-oracle-shell": "Pick2Place, oracle shell (ablation)",
                 "oracle": "Oracle (demonstrator)",
                 "oracle-choice": "Oracle-choice (ground truth over Pick2Place's candidates)"}

BLOCK_DEMOS = (1, 10, 100)
BLOCK_SETTINGS = {"id": "ID", "ood": "OOD"}
SHELF_SETTINGS = {"full": "fully_accessible", "limited": "limited_workspace"}


def block_column(setting: str, n_demos: int) -> str:
    """Table I's column name for a test setting and demo count, e.g. ``ID_10``."""
    return f"{BLOCK_SETTINGS[setting]}_{n_demos}"


@dataclass(frozen=True)
class PaperTable:
    """One of the paper's tables: its task, CSV file, test settings (setting -> column
    label) and, where its columns also count demonstrations, those counts."""

    task: str
    file: str
    settings: dict[str, str]
    demos: tuple[int, ...] = ()

    @property
    def columns(self) -> tuple[str, ...]:
        if not self.demos:
            return tuple(self.settings.values())
        return tuple(f"{label}_{n}" for label in self.settings.values() for n in self.demos)

    def column(self, setting: str, n_demos: int) -> str | None:
        """The column of a test setting and demo count (``ID_10``, ``fully_accessible``);
        None where the table has none."""
        label = self.settings.get(setting)
        if label is None or not self.demos:
            return label
        return f"{label}_{n_demos}" if n_demos in self.demos else None

    def demos_of(self, column: str) -> int:
        """The demo count of a column (0 for a table without demo columns)."""
        return int(column.rsplit("_", 1)[1]) if self.demos else 0


PAPER_TABLES = {t.task: t for t in (
    PaperTable("block-insertion", "table1_block_insertion.csv", BLOCK_SETTINGS, BLOCK_DEMOS),
    PaperTable("shelf", "table2_shelf.csv", SHELF_SETTINGS))}
"""The paper's tables by task (Table I, then Table II)."""
BLOCK_COLUMNS = PAPER_TABLES["block-insertion"].columns
SHELF_COLUMNS = PAPER_TABLES["shelf"].columns
COLUMNS = {name: t.columns for name, t in PAPER_TABLES.items()}

PAPER = {
    "block-insertion": {
        "gt-state": dict(zip(BLOCK_COLUMNS, (0, 1, 1, 0, 0, 0), strict=True)),
        "transporter": dict(zip(BLOCK_COLUMNS, (28, 76, 81, 0, 13, 20), strict=True)),
        "pick2place": dict(zip(BLOCK_COLUMNS, (1, 85, 89, 0, 72, 75), strict=True)),
    },
    "shelf": {
        "gt-state": {"fully_accessible": 0, "limited_workspace": 0},
        "transporter": {"fully_accessible": 80, "limited_workspace": 53},
        "pick2place": {"fully_accessible": 89, "limited_workspace": 78},
    },
}
"""``PAPER[table][method][column]``: the paper's success rate (%); a method or rung the
paper does not report has no entry."""
TABLES = tuple(PAPER_TABLES)
TABLE_FILES = {name: t.file for name, t in PAPER_TABLES.items()}
