"""Quick makespan estimates of sequences, collisions ignored, to start and steer the search.

A full evaluation plans every pair (about half a second for 16 stipple dots); this model
times a sequence in microseconds: each task's motions are straight joint motions, rest to
rest, timed exactly as the planner times its direct motions (`timing.min_duration`), plus
the dwells, and each pair finishes no earlier than the one before it. Where the arms stay
out of each other's way that is what the planner produces, so the estimate ranks sequences
well; where they meet it is optimistic. With `bound=True` the table holds the quickest
motions any plan could make (`timing.joint_min_duration`), the lower bound's timing.

The search screens neighbours with it: one whose estimate does not beat the current
makespan is not worth half a second of planning.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .sequence import Pair, Problem
from .timing import joint_min_duration, min_duration


@dataclass(frozen=True)
class DurationTable:
    """Estimated task durations for every (robot, previous task, task)."""

    first: np.ndarray
    """(R, N) from the rest pose to task j done [s] (inf where robot r cannot do j)."""
    step: np.ndarray
    """(R, N, N) from the end of task i to task j done [s]."""

    @staticmethod
    def build(problem: Problem, *, bound: bool = False) -> "DurationTable":
        """Args:
            bound: time motions as the quickest any motion between the two rest states can
                be (the lower bound's timing, as `Problem.motion_time`); False: as the
                planner's direct motions."""
        scene = problem.scenario.scene
        R, N = problem.n_robots, problem.n_tasks
        first = np.full((R, N), math.inf)
        step = np.full((R, N, N), math.inf)
        timing = joint_min_duration if bound else min_duration
        for r, arm in enumerate(scene.arms):
            mine = [j for j in range(N) if (j, r) in problem.reach.goals]
            if not mine:
                continue
            confs = [problem.reach.goals[(j, r)].configurations for j in mine]
            # within each task: its own motions (pick -> place) and dwells
            inner = np.array([sum(float(timing(c[k + 1] - c[k], arm.limits))
                                      for k in range(len(c) - 1)) + len(c) * problem.scenario.tasks[j].dwell_s
                              for j, c in zip(mine, confs)])
            starts = np.stack([c[0] for c in confs])  # (M, n)
            ends = np.stack([c[-1] for c in confs])
            idx = np.array(mine)
            first[r, idx] = timing(starts - arm.rest, arm.limits) + inner
            hop = timing(ends[:, None, :] - starts[None, :, :], arm.limits)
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
