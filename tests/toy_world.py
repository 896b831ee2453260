"""A point robot in the plane among walls that appear and vanish in time: a
`SpaceTimeChecker` small enough to reason about exactly in planner tests. Motions are
checked as the planner executes them: straight, rest to rest on their jerk-limited profile."""
import numpy as np

from core.model.limits import JointLimits
from core.model.timing import min_duration, profiles

LIMITS = JointLimits(np.array([1.0, 1.0]), np.array([4.0, 4.0]), np.array([40.0, 40.0]))
"""Speed 1, full speed within 0.25 s, full acceleration within 0.1 s."""


class ToyWorld:
    def __init__(self, walls, horizon=20.0, resolution=0.01, limits=LIMITS):
        """walls: (x0, x1, y0, y1, t0, t1) boxes present for t0 <= t < t1."""
        self.walls = np.array(walls, float).reshape(-1, 6)
        self.horizon = horizon
        self.resolution = resolution
        self.limits = limits
        self.checks = 0

    def states_free(self, q, t):
        q = np.atleast_2d(q)
        t = np.broadcast_to(np.asarray(t, float), (len(q),))
        self.checks += len(q)
        hit = np.zeros(len(q), bool)
        for x0, x1, y0, y1, t0, t1 in self.walls:
            hit |= (q[:, 0] >= x0) & (q[:, 0] <= x1) & (q[:, 1] >= y0) & (q[:, 1] <= y1) & (t >= t0) & (t < t1)
        return ~hit

    def motions_free(self, qa, ta, qb, tb):
        qa, qb = np.atleast_2d(qa), np.atleast_2d(qb)
        ta, tb = np.atleast_1d(ta).astype(float), np.atleast_1d(tb).astype(float)
        out = np.ones(len(qa), bool)
        for e in range(len(qa)):
            n = int(max(1, np.ceil(2 * max(np.abs(qb[e] - qa[e]).max(), abs(tb[e] - ta[e])) / self.resolution)))
            u = np.arange(1, n + 1) / n
            if tb[e] != ta[e]:  # backward in time (a goal tree): the same symmetric profile
                prof, ok = profiles((qb[e] - qa[e])[None], np.array([abs(tb[e] - ta[e])]), self.limits,
                                    strict=False)
                if not ok[0]:
                    out[e] = False
                    continue
                s = prof.evaluate(np.zeros(n, np.int64), u)
            else:
                s = u
            out[e] = self.states_free(qa[e] + s[:, None] * (qb[e] - qa[e]), ta[e] + u * (tb[e] - ta[e])).all()
        return out

    def samples_free(self, t, q):
        """Each sample free, and from the second on the straight way from the one before."""
        t, q = np.asarray(t, float), np.atleast_2d(q)
        free = self.states_free(q, t)
        for k in range(1, len(t)):
            n = int(max(1, np.ceil(2 * np.abs(q[k] - q[k - 1]).max() / self.resolution)))
            u = np.arange(1, n + 1)[:, None] / n
            free[k] &= self.states_free(q[k - 1] + u * (q[k] - q[k - 1]), t[k - 1] + u[:, 0] * (t[k] - t[k - 1])).all()
        return free

    def blocked_times(self, q, t0, t1):
        t = np.linspace(t0, t1, max(2, int((t1 - t0) / self.resolution) + 1))
        return t[~self.states_free(np.broadcast_to(q, (len(t), len(q))), t)]


def path_ok(world, times, positions, limits=LIMITS):
    """Independent check of a planned toy path: times increase, every move gets at least
    its quickest rest-to-rest duration, no collisions."""
    t, q = np.asarray(times), np.asarray(positions)
    if np.any(np.diff(t) <= 0):
        return False
    if np.any(np.diff(t) < min_duration(np.diff(q, axis=0), limits) - 1e-9):
        return False
    return bool(world.motions_free(q[:-1], t[:-1], q[1:], t[1:]).all())
