"""The paper's tables: profiles, the run harness, the report and its figures.

``paper`` (the paper's values and table layouts), ``profiles`` (sizes of a run), ``harness``
(``p2p-bench run``: every cell trained and evaluated, cached, resumable), ``report`` (CSV
tables with Wilson intervals) and ``figures``.
"""

from p2p_bench.tables.harness import run_table
from p2p_bench.tables.paper import PAPER, PAPER_TABLES
from p2p_bench.tables.profiles import PROFILES, Profile
from p2p_bench.tables.report import report

__all__ = ["PAPER", "PAPER_TABLES", "PROFILES", "Profile", "report", "run_table"]
