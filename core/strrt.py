"""ST-RRT*: bidirectional RRT* in configuration x time (Grothe et al., ICRA 2022).

Follows OMPL's STRRTstar (which the ompl wheel does not expose to Python):

* a start tree grows forward in time, a goal tree of goal states at sampled arrival times
  grows backward; the trees connect RRT-Connect style;
* the space-time distance is infinite for motions the joint limits forbid, otherwise half
  space distance (the seconds of the quickest straight rest-to-rest move under the
  velocity, acceleration and jerk limits, `core.timing`) plus half time difference; every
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
time zero (OMPL multiplies absolute times, which explodes late in a long plan); and before
the tree search, three direct motions (straight, wait-then-go, go-then-wait) to the
earliest possible arrival are tried, which return the optimum at once when they are free.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .limits import JointLimits
from .space_time import SpaceTimeChecker
from .timing import min_duration, segment_durations

_EPS = 1e-9
_TIME_WEIGHT = 0.5
_TRAPPED, _ADVANCED, _REACHED = 0, 1, 2


@dataclass(frozen=True)
class SpaceTimeQuery:
    """One arm from a start state to a goal configuration, as early as possible."""

    q_start: np.ndarray
    """(n,) configuration at `t_start`."""
    t_start: float
    q_goal: np.ndarray
    """(n,) goal configuration."""
    limits: JointLimits
    """The arm's velocity, acceleration and jerk limits: every motion is timed under them."""
    lower: np.ndarray
    """(n,) joint lower limits (the sampling box)."""
    upper: np.ndarray
    t_min: float = 0.0
    """Earliest allowed arrival [s] (the precedence lower bound)."""
    hold_s: float = 0.0
    """The goal must stay free for this long after arrival (a dwell)."""
    hold_forever: bool = False
    """The goal must stay free from arrival on (an escape to the rest pose)."""
    wait_midway: bool = True
    """Also try stopping at a waypoint of a direct path to wait there (dearer; off when the
    caller has a better way to wait, such as its old escape path)."""
    detours: tuple = ()
    """(K, n) static paths through a safe place to wait (the rest pose), tried as 'go
    there, wait, go on' when nothing more direct works. Entries may be zero-argument
    callables returning such a path or None (computed only when reached)."""
    guides: tuple = ()
    """(K, n) paths from q_start to q_goal that are free of the static scene, if known: the
    first things tried, as quickly as the limits allow after the shortest wait that works (entries may be
    callables, as for `detours`)."""


@dataclass(frozen=True)
class STRRTSettings:
    max_iterations: int = 1500
    """Give up after this many iterations without a solution (deterministic budget)."""
    improve_iterations: int = 100
    """Iterations spent improving after the first solution."""
    time_limit_s: float = 10.0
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
    direct_first: bool = True


@dataclass(frozen=True)
class SpaceTimeResult:
    status: str
    """'solved' | 'no-solution' | 'invalid-start' | 'invalid-goal'."""
    times: np.ndarray | None = None
    """(K,) waypoint times of the best path."""
    positions: np.ndarray | None = None
    """(K, n) waypoint configurations."""
    reason: str = ""
    iterations: int = 0
    solutions: int = 0
    nodes: int = 0
    seconds: float = 0.0
    timed_out: bool = False
    direct: bool = False
    """True when a direct motion solved the query without growing trees."""

    @property
    def ok(self) -> bool:
        return self.status == "solved"

    @property
    def arrival_s(self) -> float:
        return float(self.times[-1]) if self.times is not None else math.inf


class _Tree:
    """Growable node arrays of one tree; dead nodes (pruned) stay in place, masked out."""

    def __init__(self, n: int):
        cap = 256
        self.q = np.empty((cap, n))
        self.t = np.empty(cap)
        self.parent = np.full(cap, -1, np.int64)
        self.root = np.full(cap, -1, np.int64)
        self.alive = np.zeros(cap, bool)
        self.children: list[list[int]] = []
        self.size = 0

    def add(self, q, t, parent: int) -> int:
        i = self.size
        if i == len(self.t):
            for name in ("q", "t", "parent", "root", "alive"):
                a = getattr(self, name)
                b = np.empty((2 * len(a),) + a.shape[1:], a.dtype)
                b[: len(a)] = a
                setattr(self, name, b)
        self.q[i], self.t[i], self.parent[i], self.alive[i] = q, t, parent, True
        self.root[i] = i if parent < 0 else self.root[parent]
        self.children.append([])
        if parent >= 0:
            self.children[parent].append(i)
        self.size += 1
        return i

    def count(self) -> int:
        return int(self.alive[: self.size].sum())

    def subtree(self, i: int) -> list[int]:
        out, stack = [], [i]
        while stack:
            j = stack.pop()
            out.append(j)
            stack.extend(self.children[j])
        return out

    def detach(self, i: int) -> None:
        p = self.parent[i]
        if p >= 0:
            self.children[p].remove(i)
        self.parent[i] = -1

    def kill(self, i: int) -> None:
        for j in self.subtree(i):
            self.alive[j] = False
        self.detach(i)

    def set_parent(self, i: int, p: int) -> None:
        self.detach(i)
        self.parent[i] = p
        self.children[p].append(i)
        r = self.root[p]
        for j in self.subtree(i):
            self.root[j] = r


class STRRTStar:
    """Plans one `SpaceTimeQuery` against a `SpaceTimeChecker`."""

    def __init__(self, checker: SpaceTimeChecker, settings: STRRTSettings = STRRTSettings()):
        self.world = checker
        self.s = settings

    # ------------------------------------------------------------------ distances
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

    def _duration(self, qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
        """Time of a direct rest-to-rest motion under the joint limits [s]."""
        return min_duration(qb - qa, self.limits)

    # ------------------------------------------------------------------ main entry
    def solve(self, query: SpaceTimeQuery, rng: np.random.Generator) -> SpaceTimeResult:
        clock = time.perf_counter()
        self.q = query
        self.limits = query.limits
        self.rng = rng
        self._goal_blocked: dict[int, np.ndarray] = {}
        self._start_blocked_cache = None
        qs, qg = np.asarray(query.q_start, float), np.asarray(query.q_goal, float)
        if not self.world.states_free(qs[None], np.array([query.t_start]))[0]:
            return SpaceTimeResult("invalid-start", reason="the start configuration is in collision at the start time")
        self.t_lo = max(query.t_start + float(self._duration(qs, qg)), query.t_min)
        t_static = max(self.world.horizon, self.t_lo)
        if not self.world.states_free(qg[None], np.array([t_static]))[0]:
            return SpaceTimeResult("invalid-goal", reason="the goal configuration collides with the scene "
                                   "once every other arm has parked")
        if self.s.direct_first:
            direct = self._direct(qs, qg)
            if direct is not None:
                t, q = direct
                return SpaceTimeResult("solved", t, q, iterations=0, solutions=1, nodes=len(t),
                                       seconds=time.perf_counter() - clock, direct=True)
        return self._search(qs, qg, clock)

    # ------------------------------------------------------------------ goal region
    def _blocked_after(self, t: float, until: float) -> bool:
        """True if standing at the goal collides at some instant in (t, until]."""
        chunk = 2.0
        horizon = self.world.horizon
        end = min(until, horizon) if until < math.inf else horizon
        if end <= t:
            end = t
        k0, k1 = int(math.floor(t / chunk)), int(math.floor(end / chunk))
        for k in range(k0, k1 + 1):
            if k not in self._goal_blocked:
                a, b = k * chunk, (k + 1) * chunk
                self._goal_blocked[k] = self.world.blocked_times(self.q.q_goal, a, b)
            bl = self._goal_blocked[k]
            if np.any((bl > t) & (bl <= max(end, t))):
                return True
        return False

    def goal_valid(self, t: float) -> bool:
        """Whether arriving at the goal at t is allowed (free, and free for the hold)."""
        if not self.world.states_free(self.q.q_goal[None], np.array([t]))[0]:
            return False
        if self.q.hold_forever:
            return not self._blocked_after(t, math.inf)
        if self.q.hold_s > 0:
            return not self._blocked_after(t, t + self.q.hold_s)
        return True

    # ------------------------------------------------------------------ direct motions
    def _direct(self, qs, qg):
        """Try the three direct ways to arrive at the earliest possible time (and, for an
        escape, right after the last instant the rest pose is blocked)."""
        arrivals = [self.t_lo]
        if self.q.hold_forever and not self.goal_valid(self.t_lo):
            self._blocked_after(self.t_lo, math.inf)
            bl = np.concatenate([b for b in self._goal_blocked.values()] + [np.zeros(0)])
            if len(bl):
                arrivals.append(float(bl.max()) + 1e-3)
        for t1 in arrivals:
            found = self._direct_to(qs, qg, t1)
            if found is not None:
                return found
        guides = []
        for g in self.q.guides:
            path = g() if callable(g) else g
            if path is None or any(len(path) == len(h) and np.array_equal(path, h) for h in guides):
                continue
            guides.append(path)
            found = self._wait_then_go(path)
            if found is not None:
                return found
        # the straight line leaving at once was tried above
        found = self._wait_then_go(np.vstack([qs, qg]), skip_first=True)
        if found is not None or not self.q.wait_midway:
            return found
        for path in guides + [np.vstack([qs, (qs + qg) / 2, qg])] + list(self.q.detours):
            path = path() if callable(path) else path
            if path is None:
                continue
            found = self._wait_midway(path)
            if found is not None:
                return found
        return None

    def _start_blocked(self) -> np.ndarray:
        """Instants at which waiting at the start collides, up to when every obstacle has
        stopped (or the earliest arrival, if later): computed once per query."""
        if self._start_blocked_cache is None:
            t0 = self.q.t_start
            self._start_blocked_cache = self.world.blocked_times(self.q.q_start, t0, max(self.world.horizon, self.t_lo, t0))
        return self._start_blocked_cache

    def _wait_midway(self, path: np.ndarray, candidates: int = 12):
        """Leave at once, stop at an interior waypoint of `path`, wait there, go on: the
        earliest arrival over every waypoint and a few departure times from it."""
        t0 = self.q.t_start
        end = max(self.world.horizon, t0)
        best = None
        for k in range(1, len(path) - 1):
            first, rest = path[: k + 1], path[k:]
            c1 = np.concatenate([[0.0], np.cumsum(segment_durations(first, self.limits))])
            c2 = np.concatenate([[0.0], np.cumsum(segment_durations(rest, self.limits))])
            T1 = t0 + c1
            arrive = float(T1[-1])
            if not self.world.motions_free(first[:-1], T1[:-1], first[1:], T1[1:]).all():
                continue
            earliest = max(arrive, self.t_lo - float(c2[-1]))
            blocked = self.world.blocked_times(path[k], arrive, max(end, earliest))
            last = float(blocked.min()) if len(blocked) else max(end, earliest)
            if len(blocked) and earliest >= last:
                continue
            deps = np.unique(earliest + (last - earliest) * np.arange(candidates) / max(candidates - 1, 1))
            if len(blocked):
                deps = deps[deps < last - 1e-6]
            deps = np.array([d for d in deps if self.goal_valid(float(d + c2[-1]))])
            if len(deps) == 0 or (best is not None and deps[0] + c2[-1] >= best[0][-1]):
                continue
            C, K2, n = len(deps), len(rest), path.shape[1]
            T2 = deps[:, None] + c2[None, :]
            qa = np.broadcast_to(rest[:-1], (C, K2 - 1, n)).reshape(-1, n)
            qb = np.broadcast_to(rest[1:], (C, K2 - 1, n)).reshape(-1, n)
            free = self.world.motions_free(qa, T2[:, :-1].ravel(), qb, T2[:, 1:].ravel()).reshape(C, K2 - 1).all(axis=1)
            if not free.any():
                continue
            j = int(np.argmax(free))
            t = np.concatenate([T1, T2[j]])
            q = np.vstack([first, rest])
            keep = np.concatenate([[True], np.diff(t) > _EPS])
            if best is None or t[-1] < best[0][-1]:
                best = (t[keep], q[keep])
        return best

    def _wait_then_go(self, path: np.ndarray, candidates: int = 12, skip_first: bool = False):
        """Wait at the start, then follow `path` (K, n) as quickly as the limits allow: the earliest of a few
        departure times spread over the window in which the start stays free, all candidates
        in one batched check."""
        t0 = self.q.t_start
        dur = segment_durations(path, self.limits)
        cum = np.concatenate([[0.0], np.cumsum(dur)])
        D = float(cum[-1])
        earliest = max(t0, self.t_lo - D)
        end = max(self.world.horizon, earliest)
        if end > t0 + 1e-6:
            blocked = self._start_blocked()
            blocked = blocked[blocked <= end]
            last = float(blocked.min()) if len(blocked) else end
        else:
            blocked, last = np.zeros(0), end
        if earliest > last + 1e-9 or (len(blocked) and earliest >= last):
            return None
        deps = earliest + (last - earliest) * np.arange(candidates) / max(candidates - 1, 1)
        if len(blocked):
            deps = deps[deps < last - 1e-6]
        deps = np.unique(deps)
        valid = np.array([self.goal_valid(float(t + D)) for t in deps], bool)
        deps = deps[valid]
        if len(deps) == 0:
            return None
        if skip_first:
            deps = deps[1:]
        if len(deps) == 0:
            return None
        K, n = len(path), path.shape[1]
        T = deps[:, None] + cum[None, :]  # (C, K)
        k = None
        # the earliest departure alone first (it usually works), then the rest in one batch
        for group in (np.arange(1), np.arange(1, len(deps))):
            if len(group) == 0:
                continue
            C = len(group)
            qa = np.broadcast_to(path[:-1], (C, K - 1, n)).reshape(-1, n)
            qb = np.broadcast_to(path[1:], (C, K - 1, n)).reshape(-1, n)
            Tg = T[group]
            free = self.world.motions_free(qa, Tg[:, :-1].ravel(), qb, Tg[:, 1:].ravel()).reshape(C, K - 1).all(axis=1)
            if free.any():
                k = int(group[int(np.argmax(free))])
                break
        if k is None:
            return None
        t = np.concatenate([[t0], T[k]])
        q = np.vstack([path[:1], path])
        keep = np.concatenate([[True], np.diff(t) > _EPS])
        return t[keep], q[keep]

    def _direct_to(self, qs, qg, t1):
        t0 = self.q.t_start
        d = float(self._duration(qs, qg))
        if not self.goal_valid(t1):
            return None
        cands = [(np.array([t0, t1]), np.vstack([qs, qg]))]
        if t1 - t0 > d + 1e-6:
            cands.append((np.array([t0, t1 - d, t1]), np.vstack([qs, qs, qg])))
            cands.append((np.array([t0, t0 + d, t1]), np.vstack([qs, qg, qg])))
        for t, q in cands:
            keep = np.concatenate([[True], np.diff(t) > _EPS])
            t, q = t[keep], q[keep]
            if np.all(self.world.motions_free(q[:-1], t[:-1], q[1:], t[1:])):
                return t, q
        return None

    # ------------------------------------------------------------------ the tree search
    def _search(self, qs, qg, clock) -> SpaceTimeResult:
        s = self.s
        n = len(qs)
        self.start = _Tree(n)
        self.goal = _Tree(n)
        self.start.add(qs, self.q.t_start, -1)
        self.connections: list[tuple[int, int]] = []  # (goal node, start node): motion start->goal free
        self.best_time = math.inf
        self.best_path = None
        self.upper = math.inf
        self.bounded = False
        self.solutions = 0
        dim = n + 1
        self.k_rrt = s.rewire_factor * math.e * (1 + 1 / dim)
        self.dmin_goal = max(self.t_lo - self.q.t_start, s.min_window_s)
        batch_size = s.initial_batch
        num_batch = 1
        first_batch = True
        old_factor = new_factor = s.initial_time_factor
        old_prob = 1.0
        self.old_goals: list[int] = []
        self.new_goals: list[int] = []
        new_batch_goal_samples = 0
        force_goal = True
        start_turn = True
        it = improve = 0
        timed_out = False
        while True:
            if time.perf_counter() - clock > s.time_limit_s:
                timed_out = True
                break
            if self.best_path is None and it >= s.max_iterations:
                break
            if self.best_path is not None and (improve >= s.improve_iterations or self.upper <= self.t_lo + 1e-6):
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
            elif force_goal or (len(goals) < (self.goal.count() - new_batch_goal_samples) / s.goal_ratio
                                if self.sample_old else len(goals) < new_batch_goal_samples / s.goal_ratio):
                g = self._next_goal(1, old_factor, new_factor)
                force_goal = False
            if g is not None:
                i = self.goal.add(qg, g, -1)
                goals.append(i)
                if not self.sample_old:
                    new_batch_goal_samples += 1
                num_batch += 1
            x = self._sample()
            if x is None:
                force_goal = True
                continue
            tree, other = (self.start, self.goal) if grow_start else (self.goal, self.start)
            gs, added = self._grow(tree, grow_start, x)
            if gs == _TRAPPED:
                continue
            num_batch += 1
            found = False
            if not grow_start:
                found = self._rewire_goal(added)
            if not found:
                before = self.start.size + self.goal.size
                xq, xt = tree.q[added].copy(), tree.t[added]
                gsc, last = self._connect(other, not grow_start, xq, xt)
                num_batch += self.start.size + self.goal.size - before
                if gsc == _REACHED:
                    if grow_start:  # goal tree reached the new start node: last is a copy of it
                        g_node, s_node = int(self.goal.parent[last]), added
                        self.goal.kill(last)
                    else:  # start tree reached the new goal-tree node
                        g_node, s_node = added, int(self.start.parent[last])
                        self.start.kill(last)
                    if g_node >= 0 and s_node >= 0:
                        self.connections.append((g_node, s_node))
                        found = True
            if found:
                self._update_solution()
        t, q = (None, None) if self.best_path is None else self.best_path
        nodes = self.start.count() + self.goal.count()
        sec = time.perf_counter() - clock
        if t is None:
            reason = (f"no collision-free motion found within {it} iterations"
                      + (f" (wall-clock cap of {s.time_limit_s:.1f} s hit)" if timed_out else ""))
            status = "invalid-goal" if self.goal.count() == 0 else "no-solution"
            if status == "invalid-goal":
                reason = "the goal configuration is in collision at every arrival time tried"
            return SpaceTimeResult(status, reason=reason, iterations=it, nodes=nodes, seconds=sec, timed_out=timed_out)
        return SpaceTimeResult("solved", t, q, iterations=it, solutions=self.solutions, nodes=nodes, seconds=sec,
                               timed_out=timed_out)

    def _grow_bound(self, same_bounds: bool, new_factor: float):
        inc = self.s.time_factor_increase
        old = new_factor * inc if same_bounds else new_factor
        new = new_factor * inc
        batch = int(math.ceil(2.0 * (inc - 1.0) * (self.start.count() + self.goal.count())))
        return old, new, max(batch, 1)

    # ------------------------------------------------------------------ sampling
    def _band(self, factor: float) -> float:
        return self.q.t_start + self.dmin_goal * factor

    def _next_goal(self, tries: int, old_factor: float, new_factor: float) -> float | None:
        for _ in range(tries):
            if self.bounded:
                lo, hi = self.t_lo, self.upper
            elif self.sample_old:
                lo, hi = self.t_lo, max(self._band(old_factor), self.t_lo)
            else:
                lo, hi = max(self._band(old_factor), self.t_lo), self._band(new_factor)
            if lo > hi:
                return None
            t = lo if hi - lo < _EPS else float(self.rng.uniform(lo, hi))
            if self.goal_valid(t):
                return t
        return None

    def _goal_times(self, ids: list[int]) -> float:
        alive = [self.goal.t[i] for i in ids if self.goal.alive[i]]
        return max(alive) if alive else -math.inf

    def _sample(self):
        lo_q, hi_q = self.q.lower, self.q.upper
        qs = self.start.q[0]
        t_old = self._goal_times(self.old_goals)
        t_new = self._goal_times(self.new_goals)
        for _ in range(self.s.sampler_tries):
            q = self.rng.uniform(lo_q, hi_q)
            start_bound = self.q.t_start + float(self._space(qs, q))
            to_goal = float(self._space(q, self.q.q_goal))
            if self.sample_old:
                left, right = start_bound, t_old - to_goal
            else:
                right = t_new - to_goal
                left = max(start_bound, t_old - to_goal) if t_old - to_goal < right else start_bound
            if left <= right:
                return q, float(self.rng.uniform(left, right)) if right - left > _EPS else left
        return None

    # ------------------------------------------------------------------ growing
    def _steer(self, tree: _Tree, i: int, forward: bool, xq, xt):
        d = float(self._dist(tree, forward, xq, xt)[i])
        if d > self.s.range:
            f = self.s.range / d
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

    # ------------------------------------------------------------------ goal-tree rewiring and solutions
    def _rewire_goal(self, added: int) -> bool:
        """Hang earlier goal-tree neighbours of `added` below it when that reaches an earlier
        goal; True if a connected node thereby arrives earlier than the current best."""
        g = self.goal
        n = g.size
        ds = self._space(g.q[:n], g.q[added])
        dt = g.t[added] - g.t[:n]  # neighbour earlier than added: it moves forward to added
        d = (1 - _TIME_WEIGHT) * ds + _TIME_WEIGHT * dt
        goal_t = g.t[g.root[:n]]
        ok = g.alive[:n] & (dt > _EPS) & (ds <= dt + 1e-7) & (goal_t > g.t[g.root[added]] + _EPS)
        ok[added] = False
        cand = np.flatnonzero(ok)
        if len(cand) == 0:
            return False
        k = int(math.ceil(self.k_rrt * math.log(g.count() + 1)))
        cand = cand[np.argsort(d[cand], kind="stable")][:k]
        # a node cannot be rewired below its own descendant
        anc, j = set(), added
        while j >= 0:
            anc.add(j)
            j = g.parent[j]
        cand = np.array([c for c in cand if c not in anc], np.int64)
        if len(cand) == 0:
            return False
        free = self.world.motions_free(g.q[cand], g.t[cand], np.broadcast_to(g.q[added], (len(cand), g.q.shape[1])),
                                       np.full(len(cand), g.t[added]))
        improved = False
        connected = {c[0] for c in self.connections}
        for c in cand[free]:
            g.set_parent(int(c), added)
            if any(j in connected for j in g.subtree(int(c))):
                improved = True
        return improved and g.t[g.root[added]] < self.upper

    def _update_solution(self) -> None:
        """Take the best live connection as the solution; tighten the bound and prune."""
        while True:
            best, pair = self.best_time, None
            for gi, si in self.connections:
                if self.goal.alive[gi] and self.start.alive[si]:
                    tg = float(self.goal.t[self.goal.root[gi]])
                    if tg < best - 1e-9:
                        best, pair = tg, (gi, si)
            if pair is None:
                return
            self.solutions += 1
            self.best_time = best
            self.best_path = self._path(*pair)
            self.bounded = True
            self.upper = best
            self.old_goals += self.new_goals
            self.new_goals = []
            self._prune()

    def _path(self, gi: int, si: int):
        chain_s, j = [], si
        while j >= 0:
            chain_s.append(j)
            j = int(self.start.parent[j])
        chain_s.reverse()
        chain_g, j = [], gi
        while j >= 0:
            chain_g.append(j)
            j = int(self.goal.parent[j])
        t = np.concatenate([self.start.t[chain_s], self.goal.t[chain_g]])
        q = np.vstack([self.start.q[chain_s], self.goal.q[chain_g]])
        keep = np.concatenate([[True], np.diff(t) > _EPS])
        return t[keep], q[keep]

    def _prune(self) -> None:
        st, g, qg = self.start, self.goal, self.q.q_goal
        # start tree: drop nodes that cannot reach the goal within the bound
        n = st.size
        late = st.alive[:n] & (st.t[:n] + self._space(st.q[:n], qg) > self.upper + 1e-9)
        late[0] = False
        for i in np.flatnonzero(late):
            if st.alive[i]:
                st.kill(int(i))
        # goal tree: remove goals beyond the bound, try to re-attach their subtrees
        valid = [i for i in self.old_goals if g.alive[i] and g.t[i] <= self.upper + 1e-9]
        invalid = [i for i in self.old_goals if g.alive[i] and g.t[i] > self.upper + 1e-9]
        self.old_goals = valid
        for r in invalid:
            queue = list(g.children[r])
            for c in queue:
                g.detach(c)
            g.alive[r] = False
            while queue:
                c = queue.pop(0)
                attached = False
                if valid and g.t[c] + float(self._space(g.q[c], qg)) <= self.upper + 1e-9:
                    # mark the subtree dead while the rest of the tree tries to reach it
                    sub = g.subtree(c)
                    g.alive[sub] = False
                    gs, last = self._connect(g, False, g.q[c].copy(), float(g.t[c]))
                    if gs == _REACHED:
                        p = int(g.parent[last])
                        g.alive[sub] = True
                        g.alive[last] = False
                        g.detach(last)
                        g.set_parent(c, p)
                        attached = True
                if not attached:
                    kids = list(g.children[c])
                    for k in kids:
                        g.detach(k)
                    g.alive[c] = False
                    queue.extend(kids)
