"""The simulator layer: one pybullet world, the virtual gripper, cameras, attempts.

``world`` (:class:`SimEnv`, snapshots), ``gripper`` (the parallel-jaw gripper and its
frame), ``captures`` (the 24 views), ``object_view`` (the wrist view of the object),
``state`` (ground-truth body records), ``workspace`` (the limited-workspace ball),
``attempt`` (executing one pick-and-place attempt), ``grasp_sampling`` (antipodal grasps on
a known mesh) and ``primitives`` (a scene of random primitives for renderer benchmarks).
"""
