"""Micro-benchmarks, each printing its figures as ratios measured in one run.

``render``, ``assets``, ``tasks``, ``perf`` (generation and loading), ``grasps``, ``shell``
(train and score the shell predictor), ``scenes`` (scene representations), ``latency``
(Pick2Place decision) and ``timing`` (the best-of rule they share).
"""
