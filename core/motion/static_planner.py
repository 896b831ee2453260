"""Collision-free paths in a scene that no longer moves (every other arm parked).

This is the planner behind the fallback that makes sequence evaluation complete: once the
others have parked at rest poses that block nobody, the arm's problem is static. A compact
RRT-Connect with batched edge checks; our own rather than OMPL's because OMPL's Python
bindings give no way to seed one planner instance, and every plan must follow the user's
seed. `benchmarks/bench_planner.py` compares it with OMPL's RRTConnect on the same queries.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from core.model.limits import JointLimits
from core.model.timing import min_duration, path_times, segment_durations
from core.motion.space_time import SpaceTimeChecker

SIGHT_BATCH = 8
"""`_simplify`: candidate shortcuts per batched check."""
POLISH_BATCH = 8
"""`_polish`: candidate moves of a waypoint per round (checked in one batch)."""


@dataclass(frozen=True)
class StaticSettings:
    max_iterations: int = 4000
    step_rad: float = 0.4
    """Longest tree edge, largest joint change [rad]."""
    goal_bias: float = 0.05
    shortcut_iterations: int = 10
    restarts: int = 4
    """`quickest_static`: independent RRT-Connect runs, the quickest path kept."""
    polish_iterations: int = 300
    """`quickest_static`: random waypoint moves tried on the kept path."""
    polish_step_rad: float = 0.15
    """Standard deviation of the first waypoint move [rad], of the last a tenth of it."""


def quickest_static(world: SpaceTimeChecker, t_frozen: float, q_start: np.ndarray, q_goal: np.ndarray,
                    lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator, limits: JointLimits,
                    settings: StaticSettings = StaticSettings(),
                    guides: Callable[[], tuple[np.ndarray, ...]] | None = None) -> np.ndarray | None:
    """A quick path under the joint limits, polished by moving its waypoints (the paths are
    cached, so what they cost to find is paid once, what they save every time): see
    `quickest_route`."""
    return quickest_route(world, t_frozen, q_start, q_goal, lower, upper, rng, limits, settings, guides)[0]


def quickest_route(world: SpaceTimeChecker, t_frozen: float, q_start: np.ndarray, q_goal: np.ndarray,
                   lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator, limits: JointLimits,
                   settings: StaticSettings = StaticSettings(),
                   guides: Callable[[], tuple[np.ndarray, ...]] | None = None) -> tuple[np.ndarray | None, str]:
    """The path of `quickest_static` and how it was found: 'straight', 'guide' or 'tree'
    ('' for none). A straight or guided path depends on `settings` only through the polish
    (`polish_iterations`, `polish_step_rad`), not on `restarts`.

    The straight motion when it is free; else the quickest free one of `guides()`, candidate
    (K, n) paths from q_start to q_goal through a few waypoints (up and over, say; asked for
    only here, as they cost IK); only when none is free, the quickest of `restarts`
    RRT-Connect paths, which wander."""
    qs, qg = np.asarray(q_start, float), np.asarray(q_goal, float)
    T = np.array([t_frozen])
    if not (world.states_free(qs[None], T)[0] and world.states_free(qg[None], T)[0]):
        return None, ""  # a start or goal in collision: no path at all
    if world.motions_free(qs[None], T, qg[None], T)[0]:
        return np.vstack([qs, qg]), "straight"
    guide = _quickest_free(world, t_frozen, guides() if guides is not None else (), limits)
    if guide is not None:
        return _polish(guide, world, t_frozen, lower, upper, rng, limits, settings), "guide"
    best, best_s = None, np.inf
    for _ in range(max(settings.restarts, 1)):
        p = plan_static(world, t_frozen, q_start, q_goal, lower, upper, rng, settings)
        if p is None:
            return None, ""  # too hard: more runs will not help
        d = float(path_times(p, limits)[-1])
        if d < best_s:
            best, best_s = p, d
    return _polish(best, world, t_frozen, lower, upper, rng, limits, settings), "tree"


def _quickest_free(world: SpaceTimeChecker, t_frozen: float, paths: tuple[np.ndarray, ...],
                   limits: JointLimits) -> np.ndarray | None:
    """The quickest of `paths` whose every edge is free, or None."""
    if not paths:
        return None
    a = np.vstack([p[:-1] for p in paths])
    b = np.vstack([p[1:] for p in paths])
    first = np.cumsum([0] + [len(p) - 1 for p in paths])
    order = np.argsort([float(path_times(p, limits)[-1]) for p in paths], kind="stable")
    i = _first_free(world, t_frozen, a, b, [np.arange(first[j], first[j + 1]) for j in order])
    return paths[int(order[i])] if i >= 0 else None


def _first_free(world, t_frozen: float, a: np.ndarray, b: np.ndarray, groups) -> int:
    """The first of `groups` (indices of straight motions a -> b, in order of preference)
    whose motions are all free in the world frozen at `t_frozen`, or -1. A world that can
    (`SoloWorld.first_free`) leaves the samples of the groups after that one unchecked."""
    if hasattr(world, "first_free"):
        return world.first_free(a, b, groups)
    free = world.motions_free(a, np.full(len(a), t_frozen), b, np.full(len(a), t_frozen))
    return next((i for i, g in enumerate(groups) if free[np.asarray(g, np.int64)].all()), -1)


def _polish(path, world, t_frozen, lower, upper, rng, limits, settings):
    """Random moves of one interior waypoint at a time, `POLISH_BATCH` candidates per round:
    the quickest of those that make the path quicker and whose two edges are free is kept
    (the candidates' edges checked together coarse, then the quickest's in full, the next
    quickest's only when that one is blocked); the moves shrink from `polish_step_rad` to a
    tenth of it. Then the waypoints that became redundant are dropped."""
    def free_edges(A, B):
        return world.motions_free(A, np.full(len(A), t_frozen), B, np.full(len(A), t_frozen))

    n_it = settings.polish_iterations
    steps = rng.normal(0.0, 1.0, (n_it, path.shape[1]))
    seg = segment_durations(path, limits)  # (K-1,), kept up to date as waypoints move
    rounds = -(-n_it // POLISH_BATCH)
    for it in range(rounds):
        if len(path) < 3:
            break
        k = 1 + it % (len(path) - 2)
        sigma = settings.polish_step_rad * (1.0 - 0.9 * it / rounds)
        c = np.clip(path[k] + sigma * steps[it * POLISH_BATCH:(it + 1) * POLISH_BATCH], lower, upper)  # (C, n)
        before, after = min_duration(c - path[k - 1], limits), min_duration(path[k + 1] - c, limits)
        better = np.flatnonzero(before + after < seg[k - 1] + seg[k] - 1e-4)
        if not len(better):
            continue
        m = len(better)
        order = np.argsort((before + after)[better], kind="stable")  # quickest first, ties as drawn
        i = _first_free(world, t_frozen, np.vstack([np.broadcast_to(path[k - 1], (m, path.shape[1])), c[better]]),
                        np.vstack([c[better], np.broadcast_to(path[k + 1], (m, path.shape[1]))]),
                        [(j, m + j) for j in order])
        if i >= 0:
            best = better[order[i]]
            path = path.copy()
            path[k] = c[best]
            seg[k - 1:k + 1] = before[best], after[best]
    return _simplify(path, free_edges, rng, 0)


def plan_static(world: SpaceTimeChecker, t_frozen: float, q_start: np.ndarray, q_goal: np.ndarray,
                lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator,
                settings: StaticSettings = StaticSettings()) -> np.ndarray | None:
    """(K, n) waypoints from q_start to q_goal, free in the world frozen at `t_frozen`, or None."""
    T = np.array([t_frozen])

    def free_edges(A, B):
        n = len(A)
        return world.motions_free(A, np.full(n, t_frozen), B, np.full(n, t_frozen))

    qs, qg = np.asarray(q_start, float), np.asarray(q_goal, float)
    if not (world.states_free(qs[None], T)[0] and world.states_free(qg[None], T)[0]):
        return None
    if free_edges(qs[None], qg[None])[0]:
        return np.vstack([qs, qg])
    trees = [([qs], [-1]), ([qg], [-1])]
    step = settings.step_rad
    for it in range(settings.max_iterations):
        a, b = trees[it % 2], trees[1 - it % 2]
        x = qg if (it % 2 == 0 and rng.random() < settings.goal_bias) else rng.uniform(lower, upper)
        new = _extend(a, x, step, free_edges)
        if new is None:
            continue
        # connect the other tree toward the new node
        target = a[0][new]
        got = _connect(b, target, step, free_edges)
        if got is not None:
            pa, pb = _chain(a, new), _chain(b, got)
            path = pa + pb[::-1][1:] if it % 2 == 0 else pb + pa[::-1][1:]
            path = np.array(path)
            return _simplify(path, free_edges, rng, settings.shortcut_iterations)
    return None


def _extend(tree, x, step, free_edges):
    nodes, parents = tree
    Q = np.asarray(nodes)
    i = int(np.argmin(np.max(np.abs(Q - x), axis=1)))
    d = float(np.max(np.abs(Q[i] - x)))
    q = x if d <= step else Q[i] + (x - Q[i]) * (step / d)
    if not free_edges(Q[i][None], q[None])[0]:
        return None
    nodes.append(np.array(q))
    parents.append(i)
    return len(nodes) - 1


def _connect(tree, x, step, free_edges):
    """Grow the tree from its node nearest to x straight toward x in steps of at most `step`
    (largest joint change), as far as the edges are free; the index of the node at x, or
    None when an edge on the way is blocked. All steps are checked in one batch (the edges
    past a blocked one are wasted, but one call costs more than most edges)."""
    nodes, parents = tree
    Q = np.asarray(nodes)
    i = int(np.argmin(np.max(np.abs(Q - x), axis=1)))
    d = float(np.max(np.abs(Q[i] - x)))
    m = max(1, int(np.ceil(d / step - 1e-9)))
    pts = Q[i] + (x - Q[i]) * (np.arange(1, m + 1) / m)[:, None]
    pts[-1] = x
    free = free_edges(np.vstack([Q[i][None], pts[:-1]]), pts)
    n_free = m if free.all() else int(np.argmin(free))
    for k in range(n_free):
        nodes.append(pts[k].copy())
        parents.append(i if k == 0 else len(nodes) - 2)
    return len(nodes) - 1 if n_free == m else None


def _chain(tree, i):
    nodes, parents = tree
    out = []
    while i >= 0:
        out.append(nodes[i])
        i = parents[i]
    return out[::-1]


def _simplify(path, free_edges, rng, iterations):
    """Greedy: from each kept waypoint jump to the farthest one in direct sight (candidates
    checked farthest first, `SIGHT_BATCH` per batched check: blocked edges are cheap, free
    ones are checked to the end, so the free ones short of the farthest are never checked);
    then a few random shortcuts."""
    out, i = [path[0]], 0
    while i < len(path) - 1:
        nxt = i + 1
        for top in range(len(path) - 1, i, -SIGHT_BATCH):
            js = np.arange(top, max(top - SIGHT_BATCH, i), -1)
            free = free_edges(np.broadcast_to(path[i], (len(js), path.shape[1])), path[js])
            if free.any():
                nxt = int(js[int(np.argmax(free))])
                break
        i = nxt
        out.append(path[i])
    path = np.array(out)
    for _ in range(iterations):
        if len(path) < 3:
            break
        i = int(rng.integers(0, len(path) - 2))
        j = int(rng.integers(i + 2, len(path)))
        if free_edges(path[i][None], path[j][None])[0]:
            path = np.vstack([path[: i + 1], path[j:]])
    return path
