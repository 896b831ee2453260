"""The collision worlds the motion planners query: one arm in configuration x time among
the fixed trajectories of a plan (`PlanWorld`), or alone with the static scene (`SoloWorld`).

Both answer the `core.motion.space_time.SpaceTimeChecker` questions (states, motions,
blocked instants). Every other arm and every object is where the plan puts it at the same
instant; the arm being planned may carry an object. A motion (qa, ta) -> (qb, tb) is checked
as it will be executed: along the straight segment, from rest to rest on its jerk-limited
profile (`core.model.timing`), so the instant at which the arm is at each point of the
segment is the real one; the instants checked are chosen so that no point of any moving
geometry travels more than the resolution between two of them. That is the search's check,
at instants; `PlanWorld.certified` proves a finished motion free over continuous time
(`core.collision.certify`), which is what every motion the planner returns has passed.
"""
from __future__ import annotations

import copy

import numpy as np

from core.collision.batch import arms_fk
from core.collision.certify import Certificate, CertifiedMotion, certify, initial_times
from core.collision.checker import NO_EXEMPT, CollisionChecker, Contact, Exempt, WorldBatch
from core.collision.edges import edges_free, first_free
from core.collision.kernels import moved_bound
from core.model.limits import JointLimits
from core.model.plan import Plan
from core.model.scene import Scene
from core.model.timing import Profiles, profiles
from core.model.trajectory import Trajectory

COARSE_FACTOR = 4.0
"""Coarse motion samples are this many resolutions apart under the lever-arm bound."""
DEFAULT_RESOLUTION_M = 0.01
"""Largest distance any point of the planned arm, or of a moving obstacle arm, travels
between two checked instants of a motion (bounded through `RobotModel.lever_arms`)."""
FINAL_RESOLUTION_M = 0.0025
"""A finer step of the instant checks [m], for guide paths and checks that are not
certified (a graze shallower than the step can still fall between two checked instants)."""
CERTIFY_STEP_M = 0.01
"""The first step of the certified check of every returned motion [m]: how far a geometry
may travel between the instants it starts from (it splits wherever a pair comes near, so
this decides only how much splitting that takes, not what passes)."""


class PlanWorld:
    """`SpaceTimeChecker` for arm `arm` against everything else in `plan`."""

    def __init__(self, checker: CollisionChecker, plan: Plan, arm: int, *,
                 carry: tuple[int, np.ndarray] | None = None, resolution_m: float = DEFAULT_RESOLUTION_M,
                 exempt: Exempt = NO_EXEMPT):
        """
        Args:
            carry: (object index, (4, 4) object pose in the TCP frame) while the arm holds it.
            exempt: the pairs of the designed contacts in force for this motion
                (`CollisionChecker.exempt_pairs`), left unchecked.
        """
        self.checker = checker
        self.plan = plan
        self.arm = arm
        self.carry = carry
        self.resolution_m = resolution_m
        self.exempt = exempt
        a = checker.scene.arms[arm]
        self.limits = a.limits
        self.lever, self._radii = carried_reach(a, checker.scene.objects[carry[0]] if carry else None,
                                                carry[1] if carry else None)
        self._breaks, self._speed = plan.motion_speed_profile(exclude=arm)
        self.horizon = float(max((tr.end_time for r, tr in enumerate(plan.trajectories) if r != arm), default=0.0))
        self.checks = 0
        """States checked so far (a cost counter for benchmarks)."""

    def refined(self, resolution_m: float) -> PlanWorld:
        """The same world checked at another motion resolution (the obstacles' speed profile,
        which does not depend on it, is shared rather than computed again)."""
        w = copy.copy(self)
        w.resolution_m = resolution_m
        w.checks = 0
        return w

    # ------------------------------------------------------------------ protocol
    def states_free(self, q: np.ndarray, t: np.ndarray) -> np.ndarray:
        q = np.atleast_2d(np.asarray(q, float))
        t = np.broadcast_to(np.asarray(t, float), (len(q),))
        if len(q) == 0:
            return np.zeros(0, bool)
        self.checks += len(q)
        return ~self.checker.check(self._batch(q, t), focus=self.arm, exempt=self.exempt)

    def _batch(self, q: np.ndarray, t: np.ndarray) -> WorldBatch:
        """The world with this arm at q (B, n) at times t (B,), everything else as planned."""
        qs = list(self.plan.configurations_at(t))
        qs[self.arm] = q
        arms = self.checker.scene.arms
        if not len(self.plan.objects):
            return WorldBatch(tuple(qs))
        lp = tuple(arms_fk(arms, qs))  # for the carried objects and the checker alike
        poses, holder = self.plan.objects_at(t, tuple(qs), lp)
        if self.carry is not None:
            m, grasp = self.carry
            poses[:, m] = lp[self.arm][:, arms[self.arm].tcp_link] @ grasp
            holder[:, m] = self.arm
        return WorldBatch(tuple(qs), poses, holder, lp)

    def motions_free(self, qa: np.ndarray, ta: np.ndarray, qb: np.ndarray, tb: np.ndarray) -> np.ndarray:
        return self._free(*self._timed(qa, ta, qb, tb))

    def _timed(self, qa, ta, qb, tb):
        """Timed motions (qa, ta) -> (qb, tb) as arrays, their profiles, and which are feasible."""
        qa, qb = np.atleast_2d(qa), np.atleast_2d(qb)
        ta, tb = np.atleast_1d(np.asarray(ta, float)), np.atleast_1d(np.asarray(tb, float))
        return (qa, ta, qb, tb) + motion_profiles(qa, ta, qb, tb, self.limits)

    def certified(self, traj: Trajectory, hold_s: float = 0.0, forever: bool = False,
                  step_m: float | None = None) -> Certificate:
        """Prove this arm following `traj` from its start, then standing at its end for
        `hold_s` (or, `forever`, until the others have stopped), keeps the clearance from
        everything else over continuous time (`core.collision.certify`).

        Args:
            step_m: the first step (default: the world's resolution).
        """
        t0 = traj.start_time
        end = max(self.horizon, traj.end_time) if forever else traj.end_time + hold_s
        motion = _PlanMotion(self, traj)
        breaks = np.concatenate([tr.times for tr in motion.trajectories]
                                + [np.array([c.t_pick, c.t_place]) for tr in self.plan.objects for c in tr.carries])
        times = initial_times(motion, t0, max(end, t0), breaks, step_m or self.resolution_m)
        return certify(self.checker, motion, times, focus=self.arm, exempt=self.exempt)

    def samples_free(self, t: np.ndarray, q: np.ndarray) -> np.ndarray:
        """(T,) whether a motion given as samples q (T, n) at times t (T,) is free at each
        sample and, from the second on, on the way from the previous one (straight and
        evenly timed in between: for checking a densely sampled candidate such as a smoothed
        stretch, whose own timing the samples already carry)."""
        t, q = np.asarray(t, float), np.atleast_2d(q)
        free = self.states_free(q, t)
        if len(t) > 1:
            free[1:] &= self._free(q[:-1], t[:-1], q[1:], t[1:], None, np.ones(len(t) - 1, bool))
        return free

    def first_free_timed(self, qa: np.ndarray, ta: np.ndarray, qb: np.ndarray, tb: np.ndarray, groups) -> int:
        """Of the timed motions (qa, ta) -> (qb, tb) (E each), the first of `groups` (motion
        indices, in order of preference) whose motions are all free, as `motions_free`
        would say, or -1; the samples of the groups after it go unchecked
        (`edges.first_free`)."""
        qa, ta, qb, tb, prof, feasible = self._timed(qa, ta, qb, tb)
        edge, q, t = self._samples(qa, ta, qb, tb, prof)
        return first_free(edge, len(qa), lambda i: self.states_free(q[i], t[i]), groups, known=feasible)

    def _free(self, qa, ta, qb, tb, prof, feasible) -> np.ndarray:
        edge, q, t = self._samples(qa, ta, qb, tb, prof)
        return edges_free(edge, len(qa), lambda i: self.states_free(q[i], t[i]), known=feasible)

    def _samples(self, qa, ta, qb, tb, prof):
        """(K,) motion index, (K, n) configuration and (K,) time of every instant checked."""
        edge, u, s = self.sample_fractions(qa, ta, qb, tb, prof)
        return edge, qa[edge] + s[:, None] * (qb - qa)[edge], ta[edge] + u * (tb - ta)[edge]

    def sample_fractions(self, qa, ta, qb, tb, prof: Profiles | None = None
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Edge index, time fraction u and path fraction s (both in (0, 1]) of every
        instant to check."""
        speed = self.obstacle_speeds(np.minimum(ta, tb), np.maximum(ta, tb))

        def others_moved(edge_c, u_c):
            t_c = ta[edge_c] + u_c * (tb - ta)[edge_c]
            d = np.zeros(len(t_c) - 1)
            for r, a in enumerate(self.checker.scene.arms):
                if r != self.arm:
                    d = np.maximum(d, moved(a.fk(self.plan.trajectories[r].at(t_c)), a.model.link_radii))
            return d

        return motion_fractions(self.checker.scene.arms[self.arm].fk, self.lever, self._radii, qa, qb,
                                self.resolution_m, speed * np.abs(tb - ta),
                                others_moved if np.any(speed > 0) else None, prof)

    def blocked_times(self, q: np.ndarray, t0: float, t1: float) -> np.ndarray:
        t = self.time_grid(t0, t1)
        free = self.states_free(np.broadcast_to(q, (len(t), len(q))), t)
        return t[~free]

    # ------------------------------------------------------------------ helpers
    def obstacle_speed(self, t0: float, t1: float) -> float:
        """Bound on the speed of any point of any other arm within [t0, t1] [m/s]."""
        return float(self.obstacle_speeds(np.array([t0]), np.array([t1]))[0])

    def obstacle_speeds(self, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
        """(E,) `obstacle_speed` of E intervals [t0, t1] at once."""
        br, speed = self._breaks, self._speed
        i0 = np.maximum(np.searchsorted(br, t0, side="right") - 1, 0)
        i1 = np.minimum(np.maximum(np.searchsorted(br, t1, side="left"), i0 + 1), len(speed))
        out = np.zeros(len(i0))
        some = i0 < len(speed)  # an interval after the last breakpoint: nothing moves
        if some.any():
            # max over speed[i0:i1] of each: reduceat over (start, end) pairs, ends padded
            bounds = np.column_stack([i0[some], i1[some]]).ravel()
            out[some] = np.maximum.reduceat(np.append(speed, 0.0), bounds)[::2]
        return out

    def time_grid(self, t0: float, t1: float) -> np.ndarray:
        """Instants in [t0, t1], both included, with no obstacle joint moving more than the
        resolution between neighbours."""
        if t1 <= t0:
            return np.array([t0])
        br = self._breaks
        edges = np.concatenate([[t0], br[(br > t0) & (br < t1)], [t1]])
        a, b = edges[:-1], edges[1:]
        i = np.searchsorted(br, a, side="right") - 1
        inside = (i >= 0) & (i < len(self._speed))
        speed = np.where(inside, self._speed[np.clip(i, 0, len(self._speed) - 1)], 0.0)
        n = np.maximum(1, np.ceil(speed * (b - a) / self.resolution_m)).astype(int)
        rep = np.repeat(np.arange(len(n)), n)
        k = np.arange(len(rep)) - (np.cumsum(n) - n)[rep] + 1
        return np.concatenate([[t0], a[rep] + (b - a)[rep] * k / n[rep]])


class _PlanMotion(CertifiedMotion):
    """Arm `world.arm` following `traj` among the plan's other trajectories and objects."""

    def __init__(self, world: PlanWorld, traj: Trajectory):
        self.world = world
        self.traj = traj
        plan = world.plan
        self.trajectories = tuple(traj if r == world.arm else tr for r, tr in enumerate(plan.trajectories))
        model = world.checker.model
        self.groups = [(r, np.flatnonzero(model.geom_arm == r)) for r in range(len(plan.trajectories))]
        self.levers = [a.model.link_levers[:, model.geom_link[idx]] for (r, idx), a in
                       zip(self.groups, world.checker.scene.arms)]
        objects = world.checker.scene.objects
        # per object: (arm, t_pick, t_place, lever (n,)) of every carry, the world's own one for all time
        self.carries = []
        for m, track in enumerate(plan.objects):
            for c in track.carries:
                self.carries.append((m, c.arm, c.t_pick, c.t_place, _object_lever(world.checker.scene.arms[c.arm],
                                                                                  objects[m], c.grasp_in_tcp)))
        if world.carry is not None:
            m, grasp = world.carry
            self.carries.append((m, world.arm, -np.inf, np.inf,
                                 _object_lever(world.checker.scene.arms[world.arm], objects[m], grasp)))

    def states(self, t):
        t = np.atleast_1d(np.asarray(t, float))
        return self.world._batch(self.traj.at(t), t)

    def path_bounds(self, t0, t1):
        t0, t1 = np.atleast_1d(t0), np.atleast_1d(t1)
        model = self.world.checker.model
        out = np.zeros((len(t0), len(model.geoms)))
        tv = [tr.variation(t0, t1) for tr in self.trajectories]
        for (r, idx), lev in zip(self.groups, self.levers):
            out[:, idx] = tv[r] @ lev
        for m, arm, a, b, lev in self.carries:
            g = model.object_ids[m]
            moving = (t1 > a) & (t0 < b)
            out[:, g] = np.maximum(out[:, g], np.where(moving, tv[arm] @ lev, 0.0))
        return out


def _object_lever(arm, obj, grasp: np.ndarray) -> np.ndarray:
    """(n,) lever arms of an object held in the TCP frame at `grasp` (it moves with the TCP link)."""
    radius = float(np.linalg.norm(grasp[:3, 3]) + np.linalg.norm(obj.size) / 2)
    return arm.model.lever_column(arm.tcp_link, radius)


class SoloWorld:
    """`SpaceTimeChecker` of one arm alone with the static obstacles and the objects resting
    where `layout` says (time is ignored), optionally carrying one object."""

    horizon = 0.0

    def __init__(self, scene: Scene, arm: int, carry: tuple[int, np.ndarray] | None = None,
                 layout: tuple[np.ndarray | None, ...] | None = None, resolution_m: float = DEFAULT_RESOLUTION_M,
                 clearance_m: float = 0.0, checkers: dict | None = None):
        """
        Args:
            carry: (object index, (4, 4) object pose in the TCP frame).
            layout: per scene object its resting (4, 4) world pose, or None when it is not
                resting anywhere (carried by another arm); None: no objects at all.
            clearance_m: as `CollisionChecker`.
            checkers: a cache of checkers shared by worlds of the same scene: the checker
                depends only on the arm, which objects are there and the clearance (the
                objects' poses come with every batch).
        """
        keep = [m for m in range(len(scene.objects))
                if (carry is not None and m == carry[0]) or (layout is not None and layout[m] is not None)]
        self.arm = scene.arms[arm]
        checkers = {} if checkers is None else checkers
        key = (arm, tuple(keep), clearance_m)
        if key not in checkers:
            checkers[key] = CollisionChecker(Scene((self.arm,), scene.obstacles,
                                                   tuple(scene.objects[m] for m in keep)), clearance_m=clearance_m)
        self.checker = checkers[key]
        self.carried = keep.index(carry[0]) if carry is not None else -1
        self.grasp = carry[1] if carry is not None else None
        self.poses = (
            np.stack([np.eye(4) if m == (carry[0] if carry else -1) else layout[m] for m in keep]) if keep else None
        )
        self.resolution_m = resolution_m
        self.lever, self.radii = carried_reach(self.arm, scene.objects[carry[0]] if carry else None,
                                               carry[1] if carry else None)

    def states_free(self, q, t=None) -> np.ndarray:
        return ~self.checker.check(self._batch(q))

    def contacts(self, q: np.ndarray, *, once: bool = False) -> list[Contact]:
        """Every colliding (or too near) pair in configurations q (C, n), named (`once`: each
        pair once, as `CollisionChecker.contacts`)."""
        return self.checker.contacts(self._batch(q), once=once)

    def _batch(self, q) -> WorldBatch:
        q = np.atleast_2d(q)
        poses = holder = None
        if self.poses is not None:
            poses = np.broadcast_to(self.poses, (len(q),) + self.poses.shape).copy()
            holder = np.full((len(q), len(self.poses)), -1, np.int64)
            if self.carried >= 0:
                lp = self.arm.fk(q)  # for the carried object and the checker alike
                poses[:, self.carried] = lp[:, self.arm.tcp_link] @ self.grasp
                holder[:, self.carried] = 0
                return WorldBatch((q,), poses, holder, (lp,))
        return WorldBatch((q,), poses, holder)

    def motions_free(self, qa, ta, qb, tb) -> np.ndarray:
        edge, q = self.samples(qa, qb)
        return edges_free(edge, len(np.atleast_2d(qa)), lambda i: self.states_free(q[i]))

    def first_free(self, qa, qb, groups) -> int:
        """Of the straight motions qa -> qb (E, n), the first of `groups` (motion indices, in
        order of preference) whose motions are all free (as `motions_free` would say), or
        -1; the samples of the groups after it go unchecked (`edges.first_free`)."""
        edge, q = self.samples(qa, qb)
        return first_free(edge, len(np.atleast_2d(qa)), lambda i: self.states_free(q[i]), groups)

    def samples(self, qa, qb) -> tuple[np.ndarray, np.ndarray]:
        """The configurations `motions_free` checks along straight motions qa -> qb (E, n):
        (K,) motion index and (K, n) configuration of each."""
        qa, qb = np.atleast_2d(qa), np.atleast_2d(qb)
        edge, _, s = motion_fractions(self.arm.fk, self.lever, self.radii, qa, qb, self.resolution_m)
        return edge, qa[edge] + s[:, None] * (qb - qa)[edge]

    def blocked_times(self, q, t0, t1) -> np.ndarray:
        return np.zeros(0) if self.states_free(q[None])[0] else np.array([t0])


def carried_reach(arm, obj=None, grasp=None) -> tuple[np.ndarray, np.ndarray]:
    """Lever arms (n,) and link radii (L,) of an arm, grown to cover an object it carries
    (the object moves with the TCP link)."""
    lever, radii = arm.model.lever_arms, arm.model.link_radii.copy()
    if obj is not None:
        reach = float(np.linalg.norm(grasp[:3, 3]) + np.linalg.norm(obj.size) / 2)
        radii[arm.tcp_link] = max(radii[arm.tcp_link], reach)
        lever = lever + reach * 1.05
    return lever, radii


def motion_profiles(qa, ta, qb, tb, limits: JointLimits) -> tuple[Profiles | None, np.ndarray]:
    """The timing profiles of E motions and (E,) whether each is feasible under the limits.

    A motion with tb < ta (a goal tree grows backward in time) is the move from (qb, tb) to
    (qa, ta); the rest-to-rest profile is symmetric, so the same s(u) describes it from the
    qa end. Motions with ta == tb (a world frozen at that instant) get a still profile: any
    monotone s covers the segment (None when all are such)."""
    dt = np.abs(np.asarray(tb, float) - np.asarray(ta, float))
    timed = dt > 0
    if not timed.any():
        return None, np.ones(len(dt), bool)
    dq = np.where(timed[:, None], qb - qa, 0.0)
    prof, feasible = profiles(dq, np.where(timed, dt, 1.0), limits, strict=False)
    return prof, feasible | ~timed


def motion_fractions(fk, lever, radii, qa, qb, resolution_m, other_bound=None, others_moved=None,
                     prof: Profiles | None = None):
    """Edge index, time fraction u and path fraction s in (0, 1] of every instant to check
    along E straight motions qa -> qb (E, n), the arm at qa + s (qb - qa) at fraction u of
    the motion's duration (s = u without a timing profile).

    A coarse grid in u (from the lever-arm bound times the profile's steepest slope,
    `COARSE_FACTOR` resolutions apart) is refined per interval by how far the geometry
    actually moves there, measured with FK (link origin shift plus link radius times
    rotation angle), scaled by how unevenly the profile covers the interval: about a third
    of the samples the lever-arm bound alone would ask for.

    Args:
        fk: configurations (C, n) -> link poses (C, L, 4, 4) of the moving arm.
        other_bound: (E,) lever-arm bound on how far moving obstacles travel per edge [m].
        others_moved: (edge of each coarse point, u) -> (C-1,) how far the obstacles move
            between consecutive coarse points [m].
        prof: the motions' timing profiles (None: geometry only, s = u).
    """
    E = len(qa)
    slope = prof.peak_slope if prof is not None else np.ones(E)
    bound = (np.abs(qb - qa) @ lever) * slope
    if other_bound is not None:
        bound = np.maximum(bound, other_bound)
    coarse = np.maximum(1, np.ceil(bound / (COARSE_FACTOR * resolution_m))).astype(int)
    edge_c = np.repeat(np.arange(E), coarse + 1)  # coarse points per edge, both ends included
    first = np.cumsum(coarse + 1) - (coarse + 1)
    u_c = (np.arange(len(edge_c)) - first[edge_c]) / coarse[edge_c]
    s_c = prof.evaluate(edge_c, u_c) if prof is not None else u_c
    d = moved(fk(qa[edge_c] + s_c[:, None] * (qb - qa)[edge_c]), radii)
    if prof is not None:
        # within an interval the geometry moves unevenly in time: scale by the steepest slope
        # at its ends and middle over the mean slope
        mid = (u_c[:-1] + u_c[1:]) / 2
        steep = np.maximum(np.maximum(prof.evaluate(edge_c[:-1], u_c[:-1], 1), prof.evaluate(edge_c[1:], u_c[1:], 1)),
                           prof.evaluate(edge_c[1:], mid, 1))
        with np.errstate(divide="ignore", invalid="ignore"):
            mean = np.diff(s_c) / np.diff(u_c)
            d = d * np.where(mean > 1e-9, np.clip(steep / mean, 1.0, 4.0), 1.0)
    if others_moved is not None:
        d = np.maximum(d, others_moved(edge_c, u_c))
    inside = np.ones(len(edge_c), bool)
    inside[first] = False
    inside = inside[1:]  # interval (p, p + 1) lies within one edge
    d, lo, hi, e = d[inside], u_c[:-1][inside], u_c[1:][inside], edge_c[1:][inside]
    m = np.maximum(1, np.ceil(d / resolution_m)).astype(int)
    rep = np.repeat(np.arange(len(m)), m)
    k = np.arange(len(rep)) - (np.cumsum(m) - m)[rep] + 1
    e, u = e[rep], lo[rep] + (hi - lo)[rep] * k / m[rep]
    return e, u, (prof.evaluate(e, u) if prof is not None else u)


def moved(P: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(C-1,) bound on how far any geometry point moves between consecutive link-pose sets
    P (C, L, 4, 4): origin shift plus radius times rotation angle, worst link [m]. Compiled
    (`core.collision.kernels.moved_bound`; it sums the rotation's trace in its own order, so
    it agrees with `_moved_numpy` to about 1e-13 m: it sets how densely motions are sampled,
    never a verdict)."""
    return moved_bound(np.ascontiguousarray(P, float), np.ascontiguousarray(radii, float))


def _moved_numpy(P: np.ndarray, radii: np.ndarray) -> np.ndarray:
    shift = np.linalg.norm(np.diff(P[:, :, :3, 3], axis=0), axis=2)
    tr = np.einsum("clij,clij->cl", P[:-1, :, :3, :3], P[1:, :, :3, :3])
    ang = np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))
    return (shift + radii[None, :] * ang).max(axis=1)
