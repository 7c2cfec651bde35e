"""The paper's tables: profiles, the run harness, the report and its figures.

``paper`` (the paper's values and table layouts), ``profiles`` (sizes of a run), ``harness``
(``p2p-bench run``: every cell trained and evaluated, cached, resumable), ``report`` (CSV
tables with Wilson intervals) and ``figures``.
"""
