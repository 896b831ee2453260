"""Quick makespan estimates of sequences, collisions ignored, to start and steer the search.

A full evaluation plans every pair (about half a second for 16 stipple dots); this model
times a sequence in microseconds: each task's motions are straight joint motions, rest to
rest, under the velocity and acceleration limits the planner times its direct motions with,
plus the dwells, and each pair finishes no earlier than the one before it. Where the arms
stay out of each other's way that is what the planner produces, so the estimate ranks
sequences well; where they meet it is optimistic (it is *not* a lower bound: the planner's
tree-search edges are timed by the velocity limits only, which `sequence.optimistic_makespan`
accounts for and this model does not).

The search screens neighbours with it: one whose estimate does not beat the current
makespan is not worth half a second of planning.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .scene import rest_to_rest_duration
from .sequence import Pair, Problem


@dataclass(frozen=True)
class DurationTable:
    """Estimated task durations for every (robot, previous task, task)."""

    first: np.ndarray
    """(R, N) from the rest pose to task j done [s] (inf where robot r cannot do j)."""
    step: np.ndarray
    """(R, N, N) from the end of task i to task j done [s]."""

    @staticmethod
    def build(problem: Problem, *, acceleration: bool = True) -> "DurationTable":
        """Args:
            acceleration: time motions as the planner's direct motions (its acceleration
                settings); False: straight at the speed limit, the lower bound's timing
                (`Problem.motion_time`)."""
        scene, s = problem.scenario.scene, problem.settings
        R, N = problem.n_robots, problem.n_tasks
        first = np.full((R, N), math.inf)
        step = np.full((R, N, N), math.inf)
        use_a = acceleration and s.acceleration_aware
        for r, arm in enumerate(scene.arms):
            a_max = arm.acceleration_limits * s.acceleration_margin if use_a else None
            mine = [j for j in range(N) if (j, r) in problem.reach.goals]
            if not mine:
                continue
            confs = [problem.reach.goals[(j, r)].configurations for j in mine]
            # within each task: its own motions (pick -> place) and dwells
            inner = np.array([sum(float(rest_to_rest_duration(c[k + 1] - c[k], arm.velocity_limits, a_max))
                                      for k in range(len(c) - 1)) + len(c) * problem.scenario.tasks[j].dwell_s
                              for j, c in zip(mine, confs)])
            starts = np.stack([c[0] for c in confs])  # (M, n)
            ends = np.stack([c[-1] for c in confs])
            idx = np.array(mine)
            first[r, idx] = rest_to_rest_duration(starts - arm.rest, arm.velocity_limits, a_max) + inner
            hop = rest_to_rest_duration(ends[:, None, :] - starts[None, :, :], arm.velocity_limits, a_max)
            step[r, idx[:, None], idx[None, :]] = hop + inner[None, :]
        return DurationTable(first, step)


def estimate(table: DurationTable, seq: tuple[Pair, ...]) -> float:
    """Estimated makespan of `seq` (inf if a robot cannot do its task)."""
    R = table.first.shape[0]
    last = [-1] * R
    free = [0.0] * R
    finish = 0.0
    first, step = table.first, table.step
    for t, r in seq:
        p = last[r]
        d = first[r, t] if p < 0 else step[r, p, t]
        finish = max(finish, free[r] + d)
        free[r] = finish
        last[r] = t
    return float(finish)
