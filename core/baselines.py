"""The two baselines the search is measured against, and a collision-free lower bound.

* greedy: robots take turns; each takes the remaining task it can reach soonest from where
  it is (straight joint motion at the speed limit), until every task is taken;
* single arm: one robot does every task (nearest task next), for each robot that can;
* lower bound: no plan can finish earlier. Ignoring every collision and the serial
  precedence, the last task cannot be done before the slowest task's quickest robot can
  reach it from rest, and the arms' total moving time is at least the sum, over tasks, of
  the cheapest way into the task, shared by R arms at best.
"""
from __future__ import annotations

import numpy as np

from .sequence import Pair, Problem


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
        options = [t for t in sorted(remaining) if r in problem.robots_for(t)]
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
