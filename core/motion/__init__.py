"""Single-arm motion among moving arms: the space-time checker protocol and the plan world,
direct motions and ST-RRT*, the static planner and its path cache, shortcutting, the
jerk-limited smoothing QP, and the OMPL comparison planners.

Knows one query at a time; nothing about tasks' order or the search.
"""
