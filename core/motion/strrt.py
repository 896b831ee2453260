"""ST-RRT*: bidirectional RRT* in configuration x time (Grothe et al., ICRA 2022).

Follows OMPL's STRRTstar (which the ompl wheel does not expose to Python):

* a start tree grows forward in time, a goal tree of goal states at sampled arrival times
  grows backward; the trees connect RRT-Connect style;
* the space-time distance is infinite for motions the joint limits forbid, otherwise half
  space distance (the seconds of the quickest straight rest-to-rest move under the
  velocity, acceleration and jerk limits, `core.model.timing`) plus half time difference; every
  edge is executed as such a move, stretched over its time span, so every path the tree
  returns is executable as it stands (it stops at each node);
* while no solution exists the time bound grows in batches (factor 2), sampling either the
  old or the new time band; samples are conditional: only states that can be reached from
  the start and can still reach a goal of the current batch in time;
* the goal tree is rewired (k-nearest) so nodes hang below the earliest goal they reach;
  each solution tightens the time bound, prunes both trees and re-attaches the goal
  subtrees whose goals fell out of the bound.

Differences, all for speed in Python: neighbours failing the direction or timing test are
never tried (OMPL finds that out by checking the motion); the first neighbour's motion is
checked alone and the rest in one batch; the time bound grows from the start time, not from
time zero (OMPL multiplies absolute times, which explodes late in a long plan). The
direct motions the product tries first live in `core.motion.direct`;
`core.motion.planner.plan_motion` runs both in that order.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from core.model.timing import min_duration
from core.motion.query import EPS as _EPS
from core.motion.query import GoalRegion, SpaceTimeQuery, SpaceTimeResult
from core.motion.space_time import SpaceTimeChecker
from core.motion.strrt_solutions import Solutions
from core.motion.strrt_tree import ADVANCED as _ADVANCED
from core.motion.strrt_tree import REACHED as _REACHED
from core.motion.strrt_tree import TRAPPED as _TRAPPED
from core.motion.strrt_tree import Tree as _Tree

_TIME_WEIGHT = 0.5


@dataclass(frozen=True)
class STRRTSettings:
    max_iterations: int = 1500
    """Give up after this many iterations without a solution (deterministic budget)."""
    improve_iterations: int = 100
    """Iterations spent improving after the first solution."""
    wall_cap_s: float = 10.0
    """Wall-clock safety cap (a run cut by it is not reproducible; it is reported)."""
    range: float = 1.0
    """Longest motion added to a tree, in distance units (seconds)."""
    initial_batch: int = 128
    initial_time_factor: float = 2.0
    time_factor_increase: float = 2.0
    goal_ratio: int = 4
    rewire_factor: float = 1.1
    sampler_tries: int = 10
    min_window_s: float = 0.5
    """Smallest duration the first time band allows (room to wait when the goal is near)."""


class STRRTStar:
    """Plans one `SpaceTimeQuery` against a `SpaceTimeChecker` by growing the two trees."""

    def __init__(self, checker: SpaceTimeChecker, settings: STRRTSettings = STRRTSettings()):
        self.world = checker
        self.settings = settings

    def solve(self, query: SpaceTimeQuery, rng: np.random.Generator, goal: GoalRegion | None = None
              ) -> SpaceTimeResult:
        """The tree search alone (`plan_motion` tries direct motions first). `goal` may be
        the query's region already in use, to share what it knows of the goal."""
        clock = time.perf_counter()
        goal = goal if goal is not None else GoalRegion(self.world, query)
        invalid = goal.invalid()
        if invalid is not None:
            return invalid
        return self.search(query, goal, rng, clock)

    def search(self, query: SpaceTimeQuery, goal: GoalRegion, rng: np.random.Generator, clock: float
               ) -> SpaceTimeResult:
        """Grow the trees for a query whose endpoints are known to be valid; `clock` is when
        the caller started on the query (the wall-clock cap counts from there)."""
        return _Run(self.world, self.settings, query, goal, rng).search(clock)


class _Run(Solutions):
    """The state of one tree search: both trees, their connections, the best path and the
    time bound it sets."""

    def __init__(self, world: SpaceTimeChecker, settings: STRRTSettings, query: SpaceTimeQuery, region: GoalRegion,
                 rng: np.random.Generator):
        self.world = world
        self.settings = settings
        self.query = query
        self.region = region
        self.limits = query.limits
        self.rng = rng
        n = len(query.q_start)
        self.start_tree = _Tree(n)
        """Grows forward in time from the start state."""
        self.goal_tree = _Tree(n)
        """Grows backward in time from goal states at sampled arrival times."""
        self.start_tree.add(np.asarray(query.q_start, float), query.t_start, -1)
        self.connections: list[tuple[int, int]] = []
        """(goal-tree node, start-tree node) pairs whose motion start -> goal is free."""
        self.best_time = math.inf
        self.first_time = math.inf
        self.best_path: tuple[np.ndarray, np.ndarray] | None = None
        self.time_bound = math.inf
        """Arrivals later than this are pruned (the best arrival once solved)."""
        self.bounded = False
        self.solutions = 0
        self.k_rrt = settings.rewire_factor * math.e * (1 + 1 / (n + 1))
        self.dmin_goal = max(region.earliest - query.t_start, settings.min_window_s)
        self.old_goals: list[int] = []
        self.new_goals: list[int] = []
        self.sample_old = True

    def _space(self, Q: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Quickest straight rest-to-rest move between Q (..., n) and q [s]."""
        return min_duration(Q - q, self.limits)

    def _dist(self, tree: _Tree, forward: bool, q, t) -> np.ndarray:
        """Space-time distance from every node of `tree` to (q, t); inf where the motion would
        go backward in time, quicker than the joint limits allow, or the node is dead."""
        n = tree.size
        ds = self._space(tree.q[:n], q)
        dt = (t - tree.t[:n]) if forward else (tree.t[:n] - t)
        d = (1 - _TIME_WEIGHT) * ds + _TIME_WEIGHT * dt
        bad = (dt < -_EPS) | (ds > dt + 1e-7) | ~tree.alive[:n]
        d[bad] = np.inf
        return d

    def search(self, clock: float) -> SpaceTimeResult:
        s = self.settings
        qg = np.asarray(self.query.q_goal, float)
        batch_size = s.initial_batch
        num_batch = 1
        first_batch = True
        old_factor = new_factor = s.initial_time_factor
        old_prob = 1.0
        new_batch_goal_samples = 0
        force_goal = True
        start_turn = True
        it = improve = 0
        timed_out = False
        while True:
            if time.perf_counter() - clock > s.wall_cap_s:
                timed_out = True
                break
            if self.best_path is None and it >= s.max_iterations:
                break
            if self.best_path is not None and (improve >= s.improve_iterations
                                               or self.time_bound <= self.region.earliest + 1e-6):
                break
            it += 1
            if self.best_path is not None:
                improve += 1
            grow_start = start_turn
            start_turn = not start_turn
            if not self.bounded and num_batch >= batch_size:
                if first_batch:
                    first_batch = False
                    old_prob = 0.5 / s.time_factor_increase
                old_factor, new_factor, batch_size = self._grow_bound(False, new_factor)
                num_batch, start_turn = 0, True
                self.old_goals += self.new_goals
                self.new_goals = []
                continue
            self.sample_old = first_batch or self.bounded or self.rng.random() <= old_prob
            goals = self.old_goals if self.sample_old else self.new_goals
            g = None
            if not goals and not self.bounded:
                g = self._next_goal(batch_size, old_factor, new_factor)
                if g is None:
                    old_factor, new_factor, batch_size = self._grow_bound(self.sample_old, new_factor)
                    num_batch, start_turn = 0, True
                    continue
            elif force_goal or (len(goals) < (self.goal_tree.count() - new_batch_goal_samples) / s.goal_ratio
                                if self.sample_old else len(goals) < new_batch_goal_samples / s.goal_ratio):
                g = self._next_goal(1, old_factor, new_factor)
                force_goal = False
            if g is not None:
                i = self.goal_tree.add(qg, g, -1)
                goals.append(i)
                if not self.sample_old:
                    new_batch_goal_samples += 1
                num_batch += 1
            x = self._sample()
            if x is None:
                force_goal = True
                continue
            tree, other = (self.start_tree, self.goal_tree) if grow_start else (self.goal_tree, self.start_tree)
            gs, added = self._grow(tree, grow_start, x)
            if gs == _TRAPPED:
                continue
            num_batch += 1
            found = False
            if not grow_start:
                found = self._rewire_goal(added)
            if not found:
                before = self.start_tree.size + self.goal_tree.size
                xq, xt = tree.q[added].copy(), tree.t[added]
                gsc, last = self._connect(other, not grow_start, xq, xt)
                num_batch += self.start_tree.size + self.goal_tree.size - before
                if gsc == _REACHED:
                    if grow_start:  # goal tree reached the new start node: last is a copy of it
                        g_node, s_node = int(self.goal_tree.parent[last]), added
                        self.goal_tree.kill(last)
                    else:  # start tree reached the new goal-tree node
                        g_node, s_node = added, int(self.start_tree.parent[last])
                        self.start_tree.kill(last)
                    if g_node >= 0 and s_node >= 0:
                        self.connections.append((g_node, s_node))
                        found = True
            if found:
                self._update_solution()
        t, q = (None, None) if self.best_path is None else self.best_path
        nodes = self.start_tree.count() + self.goal_tree.count()
        sec = time.perf_counter() - clock
        if t is None:
            reason = (f"no collision-free motion found within {it} iterations"
                      + (f" (wall-clock cap of {s.wall_cap_s:.1f} s hit)" if timed_out else ""))
            status = "invalid-goal" if self.goal_tree.count() == 0 else "no-solution"
            if status == "invalid-goal":
                reason = "the goal configuration is in collision at every arrival time tried"
            return SpaceTimeResult(status, reason=reason, iterations=it, nodes=nodes, seconds=sec, timed_out=timed_out)
        return SpaceTimeResult("solved", t, q, iterations=it, solutions=self.solutions, nodes=nodes, seconds=sec,
                               timed_out=timed_out, first_arrival_s=self.first_time)

    def _grow_bound(self, same_bounds: bool, new_factor: float):
        inc = self.settings.time_factor_increase
        old = new_factor * inc if same_bounds else new_factor
        new = new_factor * inc
        batch = int(math.ceil(2.0 * (inc - 1.0) * (self.start_tree.count() + self.goal_tree.count())))
        return old, new, max(batch, 1)

    def _band(self, factor: float) -> float:
        return self.query.t_start + self.dmin_goal * factor

    def _next_goal(self, tries: int, old_factor: float, new_factor: float) -> float | None:
        for _ in range(tries):
            if self.bounded:
                lo, hi = self.region.earliest, self.time_bound
            elif self.sample_old:
                lo, hi = self.region.earliest, max(self._band(old_factor), self.region.earliest)
            else:
                lo, hi = max(self._band(old_factor), self.region.earliest), self._band(new_factor)
            if lo > hi:
                return None
            t = lo if hi - lo < _EPS else float(self.rng.uniform(lo, hi))
            if self.region.valid(t):
                return t
        return None

    def _goal_times(self, ids: list[int]) -> float:
        alive = [self.goal_tree.t[i] for i in ids if self.goal_tree.alive[i]]
        return max(alive) if alive else -math.inf

    def _sample(self):
        lo_q, hi_q = self.query.lower, self.query.upper
        qs = self.start_tree.q[0]
        t_old = self._goal_times(self.old_goals)
        t_new = self._goal_times(self.new_goals)
        for _ in range(self.settings.sampler_tries):
            q = self.rng.uniform(lo_q, hi_q)
            start_bound = self.query.t_start + float(self._space(qs, q))
            to_goal = float(self._space(q, self.query.q_goal))
            if self.sample_old:
                left, right = start_bound, t_old - to_goal
            else:
                right = t_new - to_goal
                left = max(start_bound, t_old - to_goal) if t_old - to_goal < right else start_bound
            if left <= right:
                return q, float(self.rng.uniform(left, right)) if right - left > _EPS else left
        return None

    def _steer(self, tree: _Tree, i: int, forward: bool, xq, xt):
        d = float(self._dist(tree, forward, xq, xt)[i])
        if d > self.settings.range:
            f = self.settings.range / d
            q = tree.q[i] + f * (xq - tree.q[i])
            # a part of a move needs relatively more time than the whole (the ramps do not
            # shrink in proportion); None when the rest of the move would no longer fit
            total = abs(xt - tree.t[i])
            span = max(f * total, float(self._space(q, tree.q[i])))
            if span + float(self._space(xq, q)) > total + 1e-9:
                return None
            return q, tree.t[i] + (span if forward else -span), False
        return xq, xt, True

    def _grow_single(self, tree: _Tree, forward: bool, xq, xt, i: int):
        st = self._steer(tree, i, forward, xq, xt)
        if st is None:
            return _TRAPPED, -1
        q, t, reach = st
        if not self.world.motions_free(tree.q[i][None], tree.t[i:i + 1], q[None], np.array([t]))[0]:
            return _TRAPPED, -1
        return (_REACHED if reach else _ADVANCED), tree.add(q, t, i)

    def _grow(self, tree: _Tree, forward: bool, x):
        """Extend toward x from its k nearest nodes (start tree: nearest first; goal tree:
        earliest goal first), adding at most one node."""
        xq, xt = x
        d = self._dist(tree, forward, xq, xt)
        ok = np.flatnonzero(np.isfinite(d))
        if len(ok) == 0:
            return _TRAPPED, -1
        k = int(math.ceil(self.k_rrt * math.log(tree.count() + 1)))
        nb = ok[np.argsort(d[ok], kind="stable")][: max(k, 1)]
        if not forward:
            nb = nb[np.argsort(tree.t[tree.root[nb]], kind="stable")]
        gs, added = self._grow_single(tree, forward, xq, xt, int(nb[0]))
        if gs != _TRAPPED or len(nb) == 1:
            return gs, added
        # the remaining candidates in one batched check; take the first free one in order
        steer = [(int(i), st) for i in nb[1:] if (st := self._steer(tree, int(i), forward, xq, xt)) is not None]
        if not steer:
            return _TRAPPED, -1
        idx = np.array([i for i, _ in steer], np.int64)
        steer = [st for _, st in steer]
        Qb = np.array([st[0] for st in steer])
        Tb = np.array([st[1] for st in steer])
        free = self.world.motions_free(tree.q[idx], tree.t[idx], Qb, Tb)
        hits = np.flatnonzero(free)
        if len(hits) == 0:
            return _TRAPPED, -1
        j = int(hits[0])
        return (_REACHED if steer[j][2] else _ADVANCED), tree.add(Qb[j], Tb[j], int(idx[j]))

    def _connect(self, tree: _Tree, forward: bool, xq, xt):
        """Advance from the nearest node toward (xq, xt) until reached or trapped."""
        gs, last = _ADVANCED, -1
        while gs == _ADVANCED:
            d = self._dist(tree, forward, xq, xt)
            i = int(np.argmin(d))
            if not np.isfinite(d[i]):
                return _TRAPPED, -1
            gs, added = self._grow_single(tree, forward, xq, xt, i)
            if gs != _TRAPPED:
                last = added
        return gs, last


