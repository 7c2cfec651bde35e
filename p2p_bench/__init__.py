"""pick2place benchmarks: methods trained and evaluated, the paper's tables, micro-benchmarks.

Subpackages: ``methods`` (the method registry, rollout, training skeleton, evaluation),
``tables`` (profiles, harness, report, figures), ``micro`` (micro-benchmarks) and ``cli``
(``p2p-bench``).
"""
