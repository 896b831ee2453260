"""Quick makespan estimates of sequences, collisions ignored, to start and steer the search.

A full evaluation plans every pair (about half a second for 16 stipple dots); this model
times a sequence in microseconds: each task's motions are straight joint motions, rest to
rest, timed exactly as the planner times its direct motions (`timing.min_duration`), plus
the dwells, and each pair finishes no earlier than the one before it (with
`Problem.serial`; else after its arm's previous task and the user's precedence). Where the arms stay
out of each other's way that is what the planner produces, so the estimate ranks sequences
well; where they meet it is optimistic. A motion whose straight line runs into the static
scene (a bin wall) is timed along the static path the planner's guide would take
(`StaticPaths`, planned once and shared with the planner), carrying the object where the
task does; without that, bin picking was estimated at about half its planned makespan. With
`bound=True` the table holds the quickest motions any plan could make
(`timing.joint_min_duration`, straight, the lower bound's timing).

The search screens neighbours with it: one whose estimate does not beat the current
makespan is not worth half a second of planning.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core.model.timing import joint_min_duration, min_duration, path_times
from core.model.transforms import invert
from core.search.sequence import Pair, Problem
from core.search.timeline import FinishRule


@dataclass(frozen=True)
class DurationTable:
    """Estimated task durations for every (robot, previous task, task)."""

    first: np.ndarray
    """(R, N) from the rest pose to task j done [s] (inf where robot r cannot do j)."""
    step: np.ndarray
    """(R, N, N) from the end of task i to task j done [s]."""
    rule: FinishRule = FinishRule()
    """When a pair may finish (`Problem.rule`)."""

    @staticmethod
    def build(problem: Problem, *, bound: bool = False) -> DurationTable:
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
            # the bound's timing takes the quickest of each task's goals (`TaskGoal.choices`),
            # the estimate the planner's first one
            if bound:
                goals = [(j, g) for j in mine for g in problem.reach.goals[(j, r)].choices()]
            else:
                goals = [(j, problem.reach.goals[(j, r)]) for j in mine]
            which = np.searchsorted(mine, [j for j, _ in goals])  # goal -> index into `mine`
            confs = [g.chain()[0] for _, g in goals]
            move = (
                (lambda qa, qb, carry=None, rows=None, limits=arm.limits: timing(qb - qa, limits))
                if bound
                else _StaticTiming(problem, r)
            )
            # within each task: its own motions (down, up, pick -> place carrying the object) and dwells
            inner = np.array([_inner(problem, j, r, g, move) for j, g in goals])
            starts = np.stack([c[0] for c in confs])  # (G, n)
            ends = np.stack([c[-1] for c in confs])
            idx = np.array(mine)
            G, M = len(goals), len(mine)
            into = np.full(M, math.inf)
            np.minimum.at(into, which, move(np.broadcast_to(arm.rest, starts.shape), starts) + inner)
            first[r, idx] = into
            hop = move(np.repeat(ends, G, axis=0), np.tile(starts, (G, 1)), rows=G).reshape(G, G) + inner[None, :]
            between = np.full((M, M), math.inf)
            np.minimum.at(between, (which[:, None], which[None, :]), hop)
            step[r, idx[:, None], idx[None, :]] = between
        return DurationTable(first, step, problem.rule)


PLANNED_PER_ROW = 8
"""A blocked motion from one task to another gets a static path when it is among the
quickest this many from that task."""
UNPLANNED_FACTOR = 1.3
"""The other blocked ones: their straight time, this many times over (the static paths of
blocked moves between the dots of a 128-dot drawing took 1.16-1.30 times as long as the
straight line, when planned)."""


class _StaticTiming:
    """Durations of motions of one arm as its direct motions would take them: straight where
    the straight line is free of the static scene, else along a cached static path (one
    RRT-Connect run, polished), stopping at its waypoints (optimistic about other arms and
    the objects' layout)."""

    def __init__(self, problem: Problem, arm: int):
        self.problem, self.arm = problem, arm
        self.limits = problem.scenario.scene.arms[arm].limits

    def __call__(self, qa: np.ndarray, qb: np.ndarray, carry=None, rows: int | None = None) -> np.ndarray:
        """(M,) durations of the motions qa[e] -> qb[e] (M, n).

        Args:
            rows: the motions are a (rows, M / rows) table (from each of `rows` starts to
                each goal): a blocked one gets a static path when it is among the
                `PLANNED_PER_ROW` quickest of its row, else it is timed straight and
                `UNPLANNED_FACTOR` slower (a tour rarely takes a far move that dips into
                the scene; hundreds of dots would otherwise plan thousands of static paths)."""
        qa, qb = np.atleast_2d(qa), np.atleast_2d(qb)
        out = np.asarray(min_duration(qb - qa, self.limits), float).copy()
        moving = np.flatnonzero(out > 0)
        if len(moving) == 0:
            return out
        free = self._world(carry).motions_free(qa[moving], None, qb[moving], None)
        blocked = moving[~free]
        if rows is not None and len(blocked):
            rank = np.argsort(np.argsort(out.reshape(rows, -1), axis=1, kind="stable"), axis=1).ravel()
            far = rank[blocked] >= PLANNED_PER_ROW
            out[blocked[far]] *= UNPLANNED_FACTOR
            blocked = blocked[~far]
        for e in blocked:
            path = self._static(qa[e], qb[e], carry)
            if path is not None:
                out[e] = path_times(path, self.limits)[-1]
        return out

    def path(self, qa: np.ndarray, qb: np.ndarray, carry=None) -> np.ndarray:
        """(K, n) the path this timing follows: the straight line where it is free of the
        static scene, else the cached static path (straight when there is none)."""
        straight = np.vstack([qa, qb])
        if self._world(carry).motions_free(straight[:1], None, straight[1:], None)[0]:
            return straight
        p = self._static(qa, qb, carry)
        return p if p is not None else straight

    def _world(self, carry):
        return self.problem.paths.world(self.arm, carry, _static_layout(self.problem, carry))

    def _static(self, qa, qb, carry):
        return self.problem.paths.path(self.arm, qa, qb, carry, _static_layout(self.problem, carry), estimate=True)


def _static_layout(problem: Problem, carry):
    """No resting objects (they move during a plan), only the carried one, if any."""
    objects = problem.scenario.scene.objects
    if not objects or carry is None:
        return None
    return tuple(None for _ in objects)


def _carry(problem: Problem, task: int, robot: int, goal) -> tuple[int, np.ndarray] | None:
    """(object, grasp in the TCP frame) a pick-and-place task carries from its pick pose."""
    t = problem.scenario.tasks[task]
    if t.object is None:
        return None
    arm = problem.scenario.scene.arms[robot]
    return problem.scenario.scene.object_index(t.object), invert(arm.tcp_pose(goal.configurations[0])) @ t.start


def carrying(goal) -> tuple[bool, ...]:
    """Per move of the goal's chain (`TaskGoal.chain`), whether the arm holds the object:
    from the first task pose (the pick) to the last (the place)."""
    _, poses = goal.chain()
    at = [k for k, p in enumerate(poses) if p]
    return tuple(at[0] <= k < at[-1] for k in range(len(poses) - 1))


def _inner(problem: Problem, task: int, r: int, goal, move) -> float:
    """A task's own duration: its chain's moves (carrying where it holds the object) and dwells."""
    carry = _carry(problem, task, r, goal)
    held = carrying(goal)
    return goal.duration(problem.scenario.tasks[task].dwell_s,
                         lambda k, a, b: float(move(a[None], b[None], carry if held[k] else None)[0]))


def estimate(table: DurationTable, seq: tuple[Pair, ...]) -> float:
    """Estimated makespan of `seq` (inf if a robot cannot do its task)."""
    line = table.rule.timeline(table.first.shape[0])
    last = [-1] * table.first.shape[0]
    first, step, free = table.first, table.step, line.free
    for t, r in seq:
        p = last[r]
        line.finish(t, r, free[r] + (first[r, t] if p < 0 else step[r, p, t]))
        last[r] = t
    return float(line.makespan)
