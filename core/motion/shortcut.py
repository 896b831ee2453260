"""Time-aware shortcutting of a space-time path among moving obstacles.

Two moves, tried at random: replace the stretch between waypoints i < j by one straight
space-time motion (same times at both ends, so the rest of the path keeps its clearance from
the moving obstacles), and leave from waypoint i straight for the goal as quickly as the
joint limits allow when
that arrives earlier (never before `t_min`) and the goal stays free.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from core.model.limits import JointLimits
from core.model.timing import min_duration
from core.motion.space_time import SpaceTimeChecker


def shortcut(world: SpaceTimeChecker, times: np.ndarray, positions: np.ndarray, limits: JointLimits, *,
             rng: np.random.Generator, iterations: int = 30, t_min: float = 0.0,
             goal_valid: Callable[[float], bool] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Shorter (never later) version of the path (times (K,), positions (K, n)); a new
    straight stretch gets at least the time its rest-to-rest move needs under `limits`.

    Args:
        goal_valid: whether arriving at the goal at a given time is allowed (dwell / parking);
            None disables the earlier-arrival move.
    """
    t = np.asarray(times, float).copy()
    q = np.asarray(positions, float).copy()
    for it in range(iterations):
        K = len(t)
        if K < 3 and goal_valid is None:
            break
        if goal_valid is not None and it % 2 == 1:
            t, q = _arrive_earlier(world, t, q, limits, rng, t_min, goal_valid)
            continue
        if K < 3:
            continue
        i = int(rng.integers(0, K - 2))
        j = int(rng.integers(i + 2, K))
        if t[j] - t[i] < min_duration(q[j] - q[i], limits) - 1e-9:
            continue
        if world.motions_free(q[i][None], t[i:i + 1], q[j][None], t[j:j + 1])[0]:
            t = np.concatenate([t[: i + 1], t[j:]])
            q = np.vstack([q[: i + 1], q[j:]])
    return t, q


def _arrive_earlier(world, t, q, limits, rng, t_min, goal_valid):
    K = len(t)
    if K < 2:
        return t, q
    i = int(rng.integers(0, K - 1))
    d = float(min_duration(q[-1] - q[i], limits))
    arrive = max(t[i] + d, t_min)
    if arrive >= t[-1] - 1e-6 or not goal_valid(arrive):
        return t, q
    if not world.motions_free(q[i][None], t[i:i + 1], q[-1][None], np.array([arrive]))[0]:
        return t, q
    return np.append(t[: i + 1], arrive), np.vstack([q[: i + 1], q[-1][None]])
