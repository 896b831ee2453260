"""The data every layer shares: errors, transforms, the robot model, joint limits, the scene,
tasks, trajectories, plans and the jerk-limited motion timing.

Pure data and the arithmetic on it; nothing here checks collisions, plans or searches.
"""
