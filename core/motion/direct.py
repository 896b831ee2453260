"""Direct motions: the quick answers tried before any tree is grown.

Straight to the goal at the earliest arrival (leaving at once, or waiting at the start or at
the goal); then along candidate paths known to be free of the static scene (guides), after
the shortest wait at the start that works; then stopping at a waypoint of a path to wait
there (including detours through a safe place such as the rest pose). Each returns the
optimum of its family at once when it is free, which is most of the time.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from core.model.timing import min_duration, segment_durations
from core.motion.query import EPS, GoalRegion, SpaceTimeQuery
from core.motion.space_time import SpaceTimeChecker

Path = np.ndarray | Callable[[], np.ndarray | None]
"""(K, n) waypoints, or a zero-argument callable computing them on first use (None: no path)."""


@dataclass(frozen=True)
class Candidates:
    """The paths a caller knows for one query."""

    guides: Sequence[Path] = ()
    """Paths from q_start to q_goal free of the static scene: followed after the shortest
    wait at the start that works."""
    detours: Sequence[Path] = ()
    """Paths through a safe place to wait (the rest pose), tried as 'go there, wait, go on'
    when nothing more direct works."""
    wait_midway: bool = True
    """Also try stopping at a waypoint of a path to wait there (dearer; off when the caller
    has a better way to wait, such as its old escape path)."""


def direct_motion(world: SpaceTimeChecker, query: SpaceTimeQuery, goal: GoalRegion,
                  candidates: Candidates = Candidates()) -> tuple[np.ndarray, np.ndarray] | None:
    """The first direct motion that is free: (K,) times and (K, n) waypoints, stopping at
    each, or None."""
    return _Direct(world, query, goal).run(candidates)


class _Direct:
    """One query's direct motions; the start's blocked instants are computed once."""

    def __init__(self, world: SpaceTimeChecker, query: SpaceTimeQuery, goal: GoalRegion):
        self.world = world
        self.query = query
        self.goal = goal
        self.limits = query.limits
        self._start_blocked: np.ndarray | None = None

    def run(self, candidates: Candidates):
        q = self.query
        qs, qg = np.asarray(q.q_start, float), np.asarray(q.q_goal, float)
        arrivals = [self.goal.earliest]
        if q.hold_forever and not self.goal.valid(self.goal.earliest):
            last = self.goal.last_blocked()  # an escape: right after the rest pose is last blocked
            if last is not None:
                arrivals.append(last + 1e-3)
        for t1 in arrivals:
            found = self.straight(qs, qg, t1)
            if found is not None:
                return found
        guides = []
        for g in candidates.guides:
            path = g() if callable(g) else g
            if path is None or any(len(path) == len(h) and np.array_equal(path, h) for h in guides):
                continue
            guides.append(path)
            found = self.wait_then_go(path)
            if found is not None:
                return found
        # the straight line leaving at once was tried above
        found = self.wait_then_go(np.vstack([qs, qg]), skip_first=True)
        if found is not None or not candidates.wait_midway:
            return found
        for path in guides + [np.vstack([qs, (qs + qg) / 2, qg])] + list(candidates.detours):
            path = path() if callable(path) else path
            if path is None:
                continue
            found = self.wait_midway(path)
            if found is not None:
                return found
        return None

    def start_blocked(self) -> np.ndarray:
        """Instants at which waiting at the start collides, up to when every obstacle has
        stopped (or the earliest arrival, if later)."""
        if self._start_blocked is None:
            t0 = self.query.t_start
            self._start_blocked = self.world.blocked_times(
                self.query.q_start, t0, max(self.world.horizon, self.goal.earliest, t0))
        return self._start_blocked

    def straight(self, qs, qg, t1):
        """Straight to the goal arriving at t1: leaving at once, or waiting first at the
        start or at the goal."""
        t0 = self.query.t_start
        d = float(min_duration(qg - qs, self.limits))
        if not self.goal.valid(t1):
            return None
        cands = [(np.array([t0, t1]), np.vstack([qs, qg]))]
        if t1 - t0 > d + 1e-6:
            cands.append((np.array([t0, t1 - d, t1]), np.vstack([qs, qs, qg])))
            cands.append((np.array([t0, t0 + d, t1]), np.vstack([qs, qg, qg])))
        for t, q in cands:
            keep = np.concatenate([[True], np.diff(t) > EPS])
            t, q = t[keep], q[keep]
            if np.all(self.world.motions_free(q[:-1], t[:-1], q[1:], t[1:])):
                return t, q
        return None

    def wait_then_go(self, path: np.ndarray, candidates: int = 12, skip_first: bool = False):
        """Wait at the start, then follow `path` (K, n) as quickly as the limits allow: the
        earliest of a few departure times spread over the window in which the start stays
        free, all candidates in one batched check."""
        t0 = self.query.t_start
        dur = segment_durations(path, self.limits)
        cum = np.concatenate([[0.0], np.cumsum(dur)])
        D = float(cum[-1])
        earliest = max(t0, self.goal.earliest - D)
        end = max(self.world.horizon, earliest)
        if end > t0 + 1e-6:
            blocked = self.start_blocked()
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
        deps = deps[self.goal.valid_many(deps + D)]
        if len(deps) == 0:
            return None
        if skip_first:
            deps = deps[1:]
        if len(deps) == 0:
            return None
        T = deps[:, None] + cum[None, :]  # (C, K)
        # the earliest departure alone first (it usually works), then the rest in one batch
        # (the first free one: the later ones are not checked in full where the world can)
        k = self._first_departure(path, T[:1])
        if k < 0 and len(deps) > 1:
            k = self._first_departure(path, T[1:])
            k = k + 1 if k >= 0 else -1
        if k < 0:
            return None
        t = np.concatenate([[t0], T[k]])
        q = np.vstack([path[:1], path])
        keep = np.concatenate([[True], np.diff(t) > EPS])
        return t[keep], q[keep]

    def _first_departure(self, path: np.ndarray, T: np.ndarray) -> int:
        """The first of C departures (waypoint times T (C, K)) along `path` (K, n) whose
        motions are all free, or -1."""
        C, K, n = len(T), len(path), path.shape[1]
        qa = np.broadcast_to(path[:-1], (C, K - 1, n)).reshape(-1, n)
        qb = np.broadcast_to(path[1:], (C, K - 1, n)).reshape(-1, n)
        ta, tb = T[:, :-1].ravel(), T[:, 1:].ravel()
        if hasattr(self.world, "first_free_timed"):  # `PlanWorld`
            return self.world.first_free_timed(qa, ta, qb, tb, [range(c * (K - 1), (c + 1) * (K - 1))
                                                                for c in range(C)])
        free = self.world.motions_free(qa, ta, qb, tb).reshape(C, K - 1).all(axis=1)
        return int(np.argmax(free)) if free.any() else -1

    def wait_midway(self, path: np.ndarray, candidates: int = 12):
        """Leave at once, stop at an interior waypoint of `path`, wait there, go on: the
        earliest arrival over every waypoint and a few departure times from it."""
        t0 = self.query.t_start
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
            earliest = max(arrive, self.goal.earliest - float(c2[-1]))
            blocked = self.world.blocked_times(path[k], arrive, max(end, earliest))
            last = float(blocked.min()) if len(blocked) else max(end, earliest)
            if len(blocked) and earliest >= last:
                continue
            deps = np.unique(earliest + (last - earliest) * np.arange(candidates) / max(candidates - 1, 1))
            if len(blocked):
                deps = deps[deps < last - 1e-6]
            deps = deps[self.goal.valid_many(deps + c2[-1])] if len(deps) else deps
            if len(deps) == 0 or (best is not None and deps[0] + c2[-1] >= best[0][-1]):
                continue
            T2 = deps[:, None] + c2[None, :]
            j = self._first_departure(rest, T2)
            if j < 0:
                continue
            t = np.concatenate([T1, T2[j]])
            q = np.vstack([first, rest])
            keep = np.concatenate([[True], np.diff(t) > EPS])
            if best is None or t[-1] < best[0][-1]:
                best = (t[keep], q[keep])
        return best
