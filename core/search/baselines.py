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
  rest; the sum over tasks of the cheapest way in, shared by R arms at best; and the path
  bound: the k arms a plan uses leave their rests, joined at one root, on k paths through
  every task: a spanning tree with k edges at the root and at most two at every task, of
  weight at most k times the makespan (each hop at its quickest over the arms and both
  directions). Its Lagrangian relaxation (a minimum spanning tree with a multiplier per
  node, `path_forest_bound`) is valid for any multipliers, and the subgradient steps only
  tighten it; the smallest over k is kept. Without the multipliers this is the plain tree
  bound (a minimum spanning tree shared by R arms), which it never falls below. For dense
  drawings it is the tight one (a test checks it on a 40-dot drawing).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.sparse.csgraph import minimum_spanning_tree

from core.search.estimate import DurationTable
from core.search.sequence import Pair, Problem
from core.search.tour_kernel import open_tour_times

EXACT_MAX_TASKS = 16
"""Largest task count for the exact bound (2^16 subsets x 16^2 steps per arm, compiled)."""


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
    simple = max(_sum_bound(problem, table), _path_bound(problem, table))
    if problem.n_robots <= 2 and problem.n_tasks <= EXACT_MAX_TASKS:
        return max(simple, _exact_min_max(problem, table))
    return simple


def _tour_times(table: DurationTable, r: int) -> np.ndarray:
    """(2^N,) for every subset of tasks, the quickest open tour of arm r from rest through
    all of them (inf where the arm cannot reach one)."""
    return open_tour_times(np.ascontiguousarray(table.first[r], dtype=float),
                           np.ascontiguousarray(table.step[r], dtype=float))


def _exact_min_max(problem: Problem, table: DurationTable | None = None) -> float:
    table = table if table is not None else DurationTable.build(problem, bound=True)
    tours = [_tour_times(table, r) for r in range(problem.n_robots)]
    if len(tours) == 1:
        return float(tours[0][-1])
    full = len(tours[0]) - 1
    masks = np.arange(full + 1)
    return float(np.min(np.maximum(tours[0][masks], tours[1][full ^ masks])))


def _path_bound(problem: Problem, table: DurationTable | None = None) -> float:
    """The path bound of the module docstring: the smallest over k = 1..R arms in use."""
    table = table if table is not None else DurationTable.build(problem, bound=True)
    weight = _hop_graph(table)
    plain = _spanning_tree(weight)[0]
    best = math.inf
    for k in range(problem.n_robots, 0, -1):
        if plain / k >= best:  # the multipliers only raise it: k arms cannot do better
            continue
        best = min(best, path_forest_bound(weight, k) / k)
    return best


def _hop_graph(table: DurationTable) -> np.ndarray:
    """(N+1, N+1) symmetric edge weights, node 0 the arms' rests, inf where no arm makes the
    hop: root to task j its quickest reach from rest, task i to task j the quickest hop over
    the arms and both directions."""
    N = table.first.shape[1]
    hop = table.step.min(axis=0)  # (N, N): end of task i -> task j done, quickest arm
    weight = np.full((N + 1, N + 1), np.inf)
    weight[0, 1:] = weight[1:, 0] = table.first.min(axis=0)
    weight[1:, 1:] = np.minimum(hop, hop.T)  # an edge of the tree may be used in either direction
    np.fill_diagonal(weight, np.inf)
    return weight


def _spanning_tree(weight: np.ndarray) -> tuple[float, np.ndarray]:
    """Weight of a minimum spanning tree of `weight` (inf: no edge; any sign) and each node's
    degree in it."""
    finite = np.isfinite(weight)
    lowest = float(weight[finite].min()) if finite.any() else 0.0
    shift = max(0.0, -lowest) + 1.0  # scipy reads 0 as "no edge": every edge made positive
    graph = np.where(finite, weight + shift, 0.0)
    np.fill_diagonal(graph, 0.0)
    tree = minimum_spanning_tree(graph).tocoo()
    n = len(weight)
    degree = np.bincount(tree.row, minlength=n) + np.bincount(tree.col, minlength=n)
    return float((tree.data - shift).sum()), degree


def path_forest_bound(weight: np.ndarray, k: int, iterations: int = 200) -> float:
    """A lower bound on the weight of k paths from node 0 that together visit every node.

    Such paths form a spanning tree with degree k at node 0 and at most 2 elsewhere. With a
    multiplier pi_i per node (pi_0 of any sign, pi_i >= 0 elsewhere), the minimum spanning
    tree under w_ij + pi_i + pi_j, less k pi_0 + 2 sum pi_i, is at most the paths' weight
    (Held and Karp's relaxation of a tour); subgradient steps on the degrees raise it.

    Args:
        weight: (n, n) symmetric edge weights, inf where there is no edge.
    """
    n = len(weight)
    target = np.full(n, 2.0)
    target[0] = k
    pi = np.zeros(n)
    best = -math.inf
    plain = _spanning_tree(weight)[0]
    aim = 1.3 * plain  # the step's guess of the optimum; any guess keeps the bound valid
    step, stall = 2.0, 0
    for _ in range(iterations):
        tree, degree = _spanning_tree(weight + pi[:, None] + pi[None, :])
        value = tree - float(pi @ target)
        if value > best + 1e-9:
            best, stall = value, 0
        else:
            stall += 1
            if stall >= 10:
                step, stall = step / 2, 0
                if step < 1e-3:
                    break
        grad = degree - target
        grad[1:] = np.where((pi[1:] <= 0) & (grad[1:] < 0), 0.0, grad[1:])
        norm = float(grad @ grad)
        if norm == 0.0:  # the tree is k paths: the bound is exact
            break
        pi = pi + step * max(aim - value, 1e-9) / norm * grad
        pi[1:] = np.maximum(pi[1:], 0.0)
    return best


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
