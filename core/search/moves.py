"""The moves of the descent over sequences, as in the paper: a random round-robin start, and
neighbours by swapping a pair's robot, swapping two pairs, or reversing a stretch, each kept
feasible (every task once, by a robot that reaches it, the user's precedence kept)."""
from __future__ import annotations

import numpy as np

from core.model.errors import CoreError
from core.search.sequence import Pair, Problem

MOVES = ("swap-robot", "swap-two", "reverse-subtour")


def random_round_robin(problem: Problem, rng: np.random.Generator) -> tuple[Pair, ...]:
    """Robots in turn, each taking a random remaining task it can reach whose predecessors
    (the user's precedence) are already taken."""
    for _ in range(1000):
        remaining = set(range(problem.n_tasks))
        seq: list[Pair] = []
        r = int(rng.integers(problem.n_robots))
        idle = 0
        while remaining:
            done = set(range(problem.n_tasks)) - remaining
            options = sorted(t for t in remaining if r in problem.robots_for(t) and problem.ready(t, done))
            if options:
                t = int(options[int(rng.integers(len(options)))])
                seq.append((t, r))
                remaining.discard(t)
                idle = 0
            else:
                idle += 1
            r = (r + 1) % problem.n_robots
            if idle > problem.n_robots:
                break
        if not remaining and problem.feasible(tuple(seq)):
            return tuple(seq)
    raise CoreError("no feasible round-robin sequence found: the precedence and which robot reaches which task "
                    "leave no order")


def neighbour(problem: Problem, seq: tuple[Pair, ...], rng: np.random.Generator) -> tuple[tuple[Pair, ...], str]:
    """A feasible neighbour and the move that made it."""
    n = len(seq)
    for _ in range(200):
        move = MOVES[int(rng.integers(3))]
        s = list(seq)
        if move == "swap-robot":
            k = int(rng.integers(n))
            t, r = s[k]
            others = [x for x in problem.robots_for(t) if x != r]
            if not others:
                continue
            s[k] = (t, int(others[int(rng.integers(len(others)))]))
        elif n >= 2:
            i, j = sorted(int(x) for x in rng.choice(n, 2, replace=False))
            if move == "swap-two":
                s[i], s[j] = s[j], s[i]
            else:
                s[i : j + 1] = s[i : j + 1][::-1]
        else:
            continue
        cand = tuple(s)
        if cand != seq and problem.feasible(cand):
            return cand, move
    return seq, "none"
