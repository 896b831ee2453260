"""One single-arm space-time query, its result, and its goal region.

What every strategy for the query shares: where the arm starts and must get to, the
earliest arrival the joint limits and the precedence allow, and which arrival times at the
goal are allowed (free on arrival, and free for the dwell or, for an escape, for good).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from core.model.limits import JointLimits
from core.model.timing import min_duration
from core.motion.space_time import SpaceTimeChecker

EPS = 1e-9
"""Time steps below this are dropped from returned paths [s]."""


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
    first_arrival_s: float = math.inf
    """Arrival of the first solution the tree search found (what improving started from)."""

    @property
    def ok(self) -> bool:
        return self.status == "solved"

    @property
    def arrival_s(self) -> float:
        return float(self.times[-1]) if self.times is not None else math.inf


class GoalRegion:
    """The allowed arrivals of one query, with the instants the goal is blocked computed
    lazily in 2 s chunks and kept for the whole query (direct motions and the tree ask the
    same questions)."""

    CHUNK_S = 2.0

    def __init__(self, world: SpaceTimeChecker, query: SpaceTimeQuery,
                 then: Callable[[np.ndarray], np.ndarray] | None = None, memo: dict | None = None):
        """
        Args:
            then: arrival times (T,) -> (T,) whether what the arm must do right after
                arriving is free (a task pose's way down, dwell and way up after its
                approach pose); an arrival it rejects is not allowed.
            memo: a dict kept by the caller across queries to the same goal in the same
                world (from other starts): what is known about the goal is computed once.
        """
        self.world = world
        self.query = query
        self.then = then
        shared = memo.setdefault((id(world), query.q_goal.tobytes(), query.hold_s, query.hold_forever),
                                 ({}, {})) if memo is not None else ({}, {})
        self._blocked: dict[int, np.ndarray] = shared[0]
        self._then: dict[float, bool] = shared[1]
        qs, qg = np.asarray(query.q_start, float), np.asarray(query.q_goal, float)
        self.earliest = max(query.t_start + float(min_duration(qg - qs, query.limits)), query.t_min)
        """The earliest arrival the joint limits and `t_min` allow [s]."""

    def invalid(self) -> SpaceTimeResult | None:
        """An 'invalid-start' / 'invalid-goal' result when the query cannot be solved at all."""
        q = self.query
        if not self.world.states_free(np.asarray(q.q_start, float)[None], np.array([q.t_start]))[0]:
            return SpaceTimeResult("invalid-start", reason="the start configuration is in collision at the start time")
        t_static = max(self.world.horizon, self.earliest)
        if not self.world.states_free(np.asarray(q.q_goal, float)[None], np.array([t_static]))[0]:
            return SpaceTimeResult("invalid-goal", reason="the goal configuration collides with the scene "
                                   "once every other arm has parked")
        return None

    def blocked_after(self, t: float, until: float) -> bool:
        """True if standing at the goal collides at some instant in (t, until]."""
        horizon = self.world.horizon
        end = min(until, horizon) if until < math.inf else horizon
        if end <= t:
            end = t
        k0, k1 = int(math.floor(t / self.CHUNK_S)), int(math.floor(end / self.CHUNK_S))
        for k in range(k0, k1 + 1):
            bl = self._chunk(k)
            if np.any((bl > t) & (bl <= max(end, t))):
                return True
        return False

    def last_blocked(self) -> float | None:
        """The last instant the goal is blocked, from the earliest arrival on (None: never)."""
        self.blocked_after(self.earliest, math.inf)
        bl = np.concatenate(list(self._blocked.values()) + [np.zeros(0)])
        return float(bl.max()) if len(bl) else None

    def valid(self, t: float) -> bool:
        """Whether arriving at the goal at t is allowed (free, and free for the hold)."""
        return bool(self.valid_many(np.array([t]))[0])

    def valid_many(self, ts: np.ndarray) -> np.ndarray:
        """(T,) `valid` for many arrival times, the goal's instants in one batched check and
        `then` asked once for all the arrivals it does not know yet."""
        q = self.query
        ts = np.asarray(ts, float)
        ok = self.world.states_free(np.broadcast_to(q.q_goal, (len(ts), len(q.q_goal))), ts).copy()
        for i in np.flatnonzero(ok):
            t = float(ts[i])
            if q.hold_forever:
                ok[i] = not self.blocked_after(t, math.inf)
            elif q.hold_s > 0:
                ok[i] = not self.blocked_after(t, t + q.hold_s)
        if self.then is not None and ok.any():
            todo = [float(t) for t in ts[ok] if float(t) not in self._then]
            if todo:
                for t, free in zip(todo, self.then(np.array(todo))):
                    self._then[t] = bool(free)
            ok[ok] = [self._then[float(t)] for t in ts[ok]]
        return ok

    def _chunk(self, k: int) -> np.ndarray:
        if k not in self._blocked:
            a, b = k * self.CHUNK_S, (k + 1) * self.CHUNK_S
            self._blocked[k] = self.world.blocked_times(self.query.q_goal, a, b)
        return self._blocked[k]
