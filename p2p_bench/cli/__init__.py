"""``p2p-bench``'s command line: one module per command group (:mod:`p2p_bench.cli.main`)."""
