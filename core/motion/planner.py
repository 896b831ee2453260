"""One space-time query answered the way the product does: the direct motions first (they
return the optimum of their family at once when free), then ST-RRT*."""
from __future__ import annotations

import time

import numpy as np

from core.motion.direct import Candidates, direct_motion
from core.motion.query import GoalRegion, SpaceTimeQuery, SpaceTimeResult
from core.motion.space_time import SpaceTimeChecker
from core.motion.strrt import STRRTSettings, STRRTStar


def plan_motion(world: SpaceTimeChecker, query: SpaceTimeQuery, rng: np.random.Generator,
                settings: STRRTSettings = STRRTSettings(), candidates: Candidates | None = Candidates(),
                goal: GoalRegion | None = None) -> SpaceTimeResult:
    """Direct motions first (unless `candidates` is None), then ST-RRT*. `goal`: the query's
    region, when the caller keeps it to ask about arrivals afterwards (shortcutting)."""
    clock = time.perf_counter()
    goal = goal if goal is not None else GoalRegion(world, query)
    invalid = goal.invalid()
    if invalid is not None:
        return invalid
    if candidates is not None:
        found = direct_motion(world, query, goal, candidates)
        if found is not None:
            t, q = found
            return SpaceTimeResult("solved", t, q, iterations=0, solutions=1, nodes=len(t),
                                   seconds=time.perf_counter() - clock, direct=True)
    return STRRTStar(world, settings).search(query, goal, rng, clock)
