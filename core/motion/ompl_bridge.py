"""OMPL planners on our problems, for comparison (the benchmarks) and as an optional backend.

Space-time: OMPL's `SpaceTimeStateSpace` over joint coordinates scaled by the speed limits
(x_j = q_j / v_j, so OMPL's single vMax = 1 on the Euclidean norm implies every joint
limit), a Python `MotionValidator` that rejects motions backward in time or quicker than
their rest-to-rest move under the velocity, acceleration and jerk limits (the same motion
model as ours, `core.model.timing`) and checks the rest against our `SpaceTimeChecker`, and a
sampleable goal region: the goal
configuration at any allowed arrival time. OMPL's geometric planners need a bounded time
axis; it is set from the query (generous), which is what ST-RRT*'s growing bound avoids.

Static: OMPL's RRTConnect in joint space against a `SpaceTimeChecker` frozen in time.

OMPL's random seed can only be set once per process (`ompl.util.RNG.setSeed`), so these
results are not reproducible per call; that is why the product uses its own planners.
"""
from __future__ import annotations

import time

import numpy as np

from core.model.timing import min_duration
from core.motion.query import SpaceTimeQuery, SpaceTimeResult
from core.motion.space_time import SpaceTimeChecker, hold_free

try:  # the bindings print reference-leak reports at exit and log to stdout by default
    import ompl.base as ob
    import ompl.geometric as og
    import ompl.util as ou

    ou.setLogLevel(ou.LOG_NONE)
except ImportError:  # pragma: no cover - ompl is a hard requirement, this keeps errors readable
    ob = og = ou = None


def _space(n, lower, upper):
    rv = ob.RealVectorStateSpace(n)
    b = ob.RealVectorBounds(n)
    for j in range(n):
        b.setLow(j, float(lower[j]))
        b.setHigh(j, float(upper[j]))
    rv.setBounds(b)
    return rv


def plan_space_time_ompl(world: SpaceTimeChecker, query: SpaceTimeQuery, *, planner: str = "RRT",
                         time_limit_s: float = 5.0, horizon_factor: float = 3.0) -> SpaceTimeResult:
    """Solve a space-time query with an OMPL geometric planner ('RRT', 'RRTConnect' needs a
    goal time and is not offered)."""
    clock = time.perf_counter()
    v = np.asarray(query.limits.velocity, float)
    n = len(v)
    qs, qg = np.asarray(query.q_start, float), np.asarray(query.q_goal, float)
    d = float(min_duration(qg - qs, query.limits))
    t_lo = max(query.t_start + d, query.t_min)
    t_hi = max(t_lo, world.horizon) + horizon_factor * max(t_lo - query.t_start, 1.0)
    st = ob.SpaceTimeStateSpace(_space(n, query.lower / v, query.upper / v), 1.0, 0.5)
    st.setTimeBounds(float(query.t_start), float(t_hi))
    si = ob.SpaceInformation(st)

    def unpack(s):
        return np.array([s[0][j] for j in range(n)]) * v, s[1].position

    class Motion(ob.MotionValidator):
        def checkMotion(self, s1, s2):
            q1, t1 = unpack(s1)
            q2, t2 = unpack(s2)
            if t2 <= t1 or float(min_duration(q2 - q1, query.limits)) > t2 - t1 + 1e-9:
                return False
            return bool(world.motions_free(q1[None], np.array([t1]), q2[None], np.array([t2]))[0])

    holds = query.hold_forever or query.hold_s > 0
    rng = np.random.default_rng(0)

    def goal_ok(t):
        if not world.states_free(qg[None], np.array([t]))[0]:
            return False
        return not holds or hold_free(world, qg, t, query.hold_s, query.hold_forever)

    class Goal(ob.GoalSampleableRegion):
        def distanceGoal(self, s):
            q, t = unpack(s)
            dq = float(np.max(np.abs(q - qg) / v))
            return dq if dq > 1e-9 or t < t_lo - 1e-9 or not goal_ok(t) else 0.0

        def sampleGoal(self, s):
            t = float(rng.uniform(t_lo, t_hi))
            x = qg / v
            for j in range(n):
                s[0][j] = float(x[j])
            s[1].position = t

        def maxSampleCount(self):
            return 1 << 30

    def valid(s):
        q, t = unpack(s)
        return bool(world.states_free(q[None], np.array([t]))[0])

    si.setStateValidityChecker(valid)
    si.setMotionValidator(Motion(si))
    si.setup()
    pdef = ob.ProblemDefinition(si)
    start = si.allocState()
    x0 = qs / v
    for j in range(n):
        start[0][j] = float(x0[j])
    start[1].position = float(query.t_start)
    pdef.addStartState(start)
    goal = Goal(si)
    goal.setThreshold(1e-9)
    pdef.setGoal(goal)
    pl = getattr(og, planner)(si)
    pl.setProblemDefinition(pdef)
    pl.setup()
    status = pl.solve(float(time_limit_s))
    sec = time.perf_counter() - clock
    if not pdef.hasExactSolution():
        return SpaceTimeResult("no-solution", reason=f"OMPL {planner}: {status}", seconds=sec, timed_out=True)
    path = pdef.getSolutionPath()
    states = [unpack(path.getState(i)) for i in range(path.getStateCount())]
    return SpaceTimeResult("solved", np.array([t for _, t in states]), np.array([q for q, _ in states]),
                           solutions=1, nodes=len(states), seconds=sec)


def plan_static_ompl(world: SpaceTimeChecker, t_frozen: float, q_start: np.ndarray, q_goal: np.ndarray,
                     lower: np.ndarray, upper: np.ndarray, *, time_limit_s: float = 5.0,
                     planner: str = "RRTConnect") -> np.ndarray | None:
    """(K, n) joint path with an OMPL planner in the world frozen at `t_frozen`, or None."""
    n = len(q_start)
    rv = _space(n, lower, upper)
    si = ob.SpaceInformation(rv)
    T = np.array([t_frozen])

    def unpack(s):
        return np.array([s[j] for j in range(n)])

    class Motion(ob.MotionValidator):
        def checkMotion(self, s1, s2):
            return bool(world.motions_free(unpack(s1)[None], T, unpack(s2)[None], T)[0])

    si.setStateValidityChecker(lambda s: bool(world.states_free(unpack(s)[None], T)[0]))
    si.setMotionValidator(Motion(si))
    si.setup()
    pdef = ob.ProblemDefinition(si)
    a, b = si.allocState(), si.allocState()
    for j in range(n):
        a[j], b[j] = float(q_start[j]), float(q_goal[j])
    pdef.setStartAndGoalStates(a, b)
    pl = getattr(og, planner)(si)
    pl.setProblemDefinition(pdef)
    pl.setup()
    pl.solve(float(time_limit_s))
    if not pdef.hasExactSolution():
        return None
    path = pdef.getSolutionPath()
    return np.array([unpack(path.getState(i)) for i in range(path.getStateCount())])
