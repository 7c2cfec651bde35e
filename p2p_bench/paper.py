"""The paper's two result tables, in its layout: what ``p2p-bench report`` compares against.

Values are task success rates in percent, copied from the paper's LaTeX source (Table I,
``tab:block-insertion result``; Table II, ``tab:shelf result``). Table I's columns are the
test setting (``ID``, ``OOD``) and the number of training demonstrations (1, 10, 100);
Table II's are the shelf's two settings. Methods are named as this package's ``--method``
values; :data:`METHOD_LABELS` gives the paper's row names.
"""

from __future__ import annotations

METHOD_ORDER = ("gt-state", "transporter", "pick2place")
METHOD_LABELS = {"gt-state": "GT-State MLP", "transporter": "TransporterNet-SE(3)",
                 "pick2place": "Pick2Place"}

TABLES = ("block-insertion", "shelf")
TABLE_FILES = {"block-insertion": "table1_block_insertion.csv", "shelf": "table2_shelf.csv"}

BLOCK_DEMOS = (1, 10, 100)
BLOCK_SETTINGS = {"id": "ID", "ood": "OOD"}
SHELF_SETTINGS = {"full": "fully_accessible", "limited": "limited_workspace"}


def block_column(setting: str, n_demos: int) -> str:
    """Table I's column name for a test setting and demo count, e.g. ``ID_10``."""
    return f"{BLOCK_SETTINGS[setting]}_{n_demos}"


BLOCK_COLUMNS = tuple(block_column(s, n) for s in BLOCK_SETTINGS for n in BLOCK_DEMOS)
SHELF_COLUMNS = tuple(SHELF_SETTINGS.values())
COLUMNS = {"block-insertion": BLOCK_COLUMNS, "shelf": SHELF_COLUMNS}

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
"""``PAPER[table][method][column]``: the paper's success rate (%)."""
