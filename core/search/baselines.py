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
    simple = max(_sum_bound(problem), _tree_bound(problem))
    if problem.n_robots <= 2 and problem.n_tasks <= EXACT_MAX_TASKS:
        return max(simple, _exact_min_max(problem))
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


def _exact_min_max(problem: Problem) -> float:
    table = DurationTable.build(problem, bound=True)
    tours = [_tour_times(table, r) for r in range(problem.n_robots)]
    if len(tours) == 1:
        return float(tours[0][-1])
    full = len(tours[0]) - 1
    masks = np.arange(full + 1)
    return float(np.min(np.maximum(tours[0][masks], tours[1][full ^ masks])))


def _tree_bound(problem: Problem) -> float:
    """Minimum spanning tree over the tasks plus a root joined to each task by its quickest
    reach from rest (see the module docstring), over the number of arms."""
    table = DurationTable.build(problem, bound=True)
    N, R = problem.n_tasks, problem.n_robots
    hop = table.step.min(axis=0)  # (N, N): end of task i -> task j done, quickest arm
    hop = np.minimum(hop, hop.T)  # an edge of the tree may be used in either direction
    graph = np.zeros((N + 1, N + 1))
    graph[0, 1:] = table.first.min(axis=0)
    graph[1:, 1:] = hop
    graph[~np.isfinite(graph)] = 0.0  # no arm makes that hop: not an edge
    np.fill_diagonal(graph, 0.0)
    # scipy reads 0 as "no edge": a free hop (two tasks at one pose) becomes a tiny one
    off = ~np.eye(N + 1, dtype=bool)
    graph[off & (graph == 0.0) & _finite_edges(table, N)] = 1e-12
    return float(minimum_spanning_tree(graph).sum()) / R


def _finite_edges(table: DurationTable, N: int) -> np.ndarray:
    ok = np.zeros((N + 1, N + 1), bool)
    ok[0, 1:] = np.isfinite(table.first.min(axis=0))
    hop = table.step.min(axis=0)
    ok[1:, 1:] = np.isfinite(np.minimum(hop, hop.T))
    return ok | ok.T


def _sum_bound(problem: Problem) -> float:
    scene = problem.scenario.scene
    n, R = problem.n_tasks, problem.n_robots
    latest_first = 0.0
    total = 0.0
    for t in range(n):
        best_from_rest = np.inf
        cheapest_in = np.inf
        for r in problem.robots_for(t):
            d_rest, _ = problem.motion_time(r, scene.arms[r].rest, t)
            best_from_rest = min(best_from_rest, d_rest)
            cheapest_in = min(cheapest_in, d_rest)
            for p in range(n):
                if p != t and r in problem.robots_for(p):
                    q_p = problem.reach.goals[(p, r)].configurations[-1]
                    cheapest_in = min(cheapest_in, problem.motion_time(r, q_p, t)[0])
        latest_first = max(latest_first, best_from_rest)
        total += cheapest_in
    return float(max(latest_first, total / R))
