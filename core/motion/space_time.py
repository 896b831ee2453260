"""The questions a space-time motion planner asks of its world (`SpaceTimeChecker`), so a
test can hand it a toy world; the product's worlds are in `core.collision.worlds`."""
from __future__ import annotations

from typing import Protocol

import numpy as np


class SpaceTimeChecker(Protocol):
    """What the space-time planner needs from the world."""

    def states_free(self, q: np.ndarray, t: np.ndarray) -> np.ndarray:
        """(B,) True where configuration q[b] (B, n) is free at time t[b] (B,)."""

    def motions_free(self, qa: np.ndarray, ta: np.ndarray, qb: np.ndarray, tb: np.ndarray) -> np.ndarray:
        """(E,) True where the motion (qa, ta) -> (qb, tb) is free: straight in configuration
        space, from rest to rest on its jerk-limited profile stretched over [ta, tb] (a
        motion quicker than the limits allow is not free; ta == tb checks the segment in a
        world frozen at that instant). The (qa, ta) end is not checked (the caller has)."""

    def blocked_times(self, q: np.ndarray, t0: float, t1: float) -> np.ndarray:
        """Sorted instants in [t0, t1] at which standing still at q collides (on a grid
        fine enough for the moving obstacles); the state after `horizon` never changes."""

    @property
    def horizon(self) -> float:
        """Time after which the obstacles no longer move [s]."""


def hold_free(world: SpaceTimeChecker, q: np.ndarray, t: float, hold_s: float = 0.0, forever: bool = False) -> bool:
    """Whether standing still at q stays free after arriving at t: for `hold_s` seconds, or
    (forever) until the obstacles stop moving. The instant t itself is the caller's."""
    end = max(world.horizon, t) if forever else t + hold_s
    return end <= t or len(world.blocked_times(q, t, end)) == 0
