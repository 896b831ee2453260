"""Which robot does which task, in which order: sequence evaluation with its prefix cache,
the duration estimate, the sweep starts, the greedy and single-arm baselines, and the
descent search.

Sees plans only as makespans and trajectories.
"""
