"""The two baselines the search is measured against, and a collision-free lower bound.

* greedy: robots take turns; each takes the remaining task it can reach soonest from where
  it is (the quickest motion the joint limits allow), until every task is taken;
* single arm: one robot does every task (nearest task next), for each robot that can;
* lower bound: no plan can finish earlier. Ignoring every collision and the serial
  precedence, and timing every motion between two task poses (where the arm is at rest) as
  the quickest motion the velocity, acceleration and jerk limits allow, every joint on its
  own time-optimal profile (`timing.joint_min_duration`; nothing is quicker), dwells
  included, each arm starting from rest at its rest pose: with one or two arms and up to
  `EXACT_MAX_TASKS` tasks, the exact best min-max split and order (a subset DP over each
  arm's open tour from rest); otherwise the best of: the slowest task's quickest reach from
  rest; the sum over tasks of the cheapest way in, shared by R arms at best; and the tree
  bound: the arms' paths from their rests, joined at one root, form a spanning tree of the
  tasks, so together they take at least a minimum spanning tree of the hops (each hop at
  its quickest over the arms and both directions), again shared by R arms at best. For
  dense drawings the tree is the tight one (128 stippled dots on grid-2: 5.25 s against
  4.56 s for the cheapest ways in).
"""
from __future__ import annotations

import numpy as np
from scipy.sparse.csgraph import minimum_spanning_tree

from core.search.estimate import DurationTable
from core.search.sequence import Pair, Problem

EXACT_MAX_TASKS = 16
"""Largest task count for the exact bound (2^16 subsets x 16 tasks per arm: about a second)."""


def _nearest_order(problem: Problem, robot_order, tasks: set[int]) -> tuple[Pair, ...]:
    scene = problem.scenario.scene
    q = {r: scene.arms[r].rest for r in range(problem.n_robots)}
    seq: list[Pair] = []
    remaining = set(tasks)
    idle = 0
    k = 0
    while remaining and idle <= problem.n_robots:
        r = robot_order(k)
        k += 1
        done = set(tasks) - remaining
        options = [t for t in sorted(remaining) if r in problem.robots_for(t) and problem.ready(t, done)]
        if not options:
            idle += 1
            continue
        idle = 0
        times = [problem.motion_time(r, q[r], t) for t in options]
        j = int(np.argmin([d for d, _ in times]))
        seq.append((options[j], r))
        q[r] = times[j][1]
        remaining.discard(options[j])
    return tuple(seq) if not remaining else ()


def greedy_sequence(problem: Problem) -> tuple[Pair, ...]:
    """Alternate robots; each takes its nearest remaining reachable task."""
    seq = _nearest_order(problem, lambda k: k % problem.n_robots, set(range(problem.n_tasks)))
    return seq if seq and problem.feasible(seq) else ()


def single_arm_sequences(problem: Problem) -> list[tuple[Pair, ...]]:
    """For each robot that reaches every task, its nearest-neighbour tour."""
    out = []
    for r in range(problem.n_robots):
        if all(r in problem.robots_for(t) for t in range(problem.n_tasks)):
            seq = _nearest_order(problem, lambda k, r=r: r, set(range(problem.n_tasks)))
            if seq and problem.feasible(seq):
                out.append(seq)
    return out


def lower_bound(problem: Problem) -> float:
    """A makespan no plan can beat (see the module docstring)."""
    table = DurationTable.build(problem, bound=True)
    simple = max(_sum_bound(problem, table), _tree_bound(problem, table))
    if problem.n_robots <= 2 and problem.n_tasks <= EXACT_MAX_TASKS:
        return max(simple, _exact_min_max(problem, table))
    return simple


def _tour_times(table: DurationTable, r: int) -> np.ndarray:
    """(2^N,) for every subset of tasks, the quickest open tour of arm r from rest through
    all of them (inf where the arm cannot reach one)."""
    first, step = table.first[r], table.step[r]  # step[i, j]: end of task i -> task j done
    n = len(first)
    inf = np.inf
    full = 1 << n
    end = np.full((full, n), inf)  # end[S, j]: tour through S finishing with task j
    for j in range(n):
        end[1 << j, j] = first[j]
    bits = 1 << np.arange(n)
    for mask in range(1, full):
        if mask & (mask - 1) == 0:
            continue
        inside = (mask & bits) != 0
        js = np.flatnonzero(inside)
        prev = end[mask ^ bits[js]]  # (|S|, n): tours of S without j, ending anywhere
        end[mask, js] = np.min(prev + step[:, js].T, axis=1)
    best = end.min(axis=1)
    best[0] = 0.0
    return best


def _exact_min_max(problem: Problem, table: DurationTable | None = None) -> float:
    table = table if table is not None else DurationTable.build(problem, bound=True)
    tours = [_tour_times(table, r) for r in range(problem.n_robots)]
    if len(tours) == 1:
        return float(tours[0][-1])
    full = len(tours[0]) - 1
    masks = np.arange(full + 1)
    return float(np.min(np.maximum(tours[0][masks], tours[1][full ^ masks])))


def _tree_bound(problem: Problem, table: DurationTable | None = None) -> float:
    """Minimum spanning tree over the tasks plus a root joined to each task by its quickest
    reach from rest (see the module docstring), over the number of arms."""
    table = table if table is not None else DurationTable.build(problem, bound=True)
    N = problem.n_tasks
    hop = table.step.min(axis=0)  # (N, N): end of task i -> task j done, quickest arm
    weight = np.full((N + 1, N + 1), np.inf)
    weight[0, 1:] = table.first.min(axis=0)
    weight[1:, 1:] = np.minimum(hop, hop.T)  # an edge of the tree may be used in either direction
    np.fill_diagonal(weight, np.inf)
    edge = np.isfinite(weight)  # no arm makes that hop: not an edge
    # scipy reads 0 as "no edge": a free hop (two tasks at one pose) becomes a tiny one
    graph = np.where(edge, np.where(weight > 0.0, weight, 1e-12), 0.0)
    return float(minimum_spanning_tree(graph).sum()) / problem.n_robots


def _sum_bound(problem: Problem, table: DurationTable | None = None) -> float:
    """The slowest task's quickest reach from rest, or the cheapest way into every task
    (from rest or another task), summed and shared by the arms."""
    table = table if table is not None else DurationTable.build(problem, bound=True)
    N = problem.n_tasks
    from_rest = table.first.min(axis=0)  # (N,)
    step = table.step.min(axis=0).copy()  # (N, N): into task j from the end of task i
    step[np.arange(N), np.arange(N)] = np.inf  # not from itself
    cheapest_in = np.minimum(from_rest, step.min(axis=0)) if N else from_rest
    return float(max(from_rest.max(initial=0.0), cheapest_in.sum() / problem.n_robots))
