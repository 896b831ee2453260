"""Plan one (task, robot) pair into a plan: the task's motions, then the escape to rest.

Every other trajectory of the plan is a fixed, moving obstacle. The arm's previous escape
path is dropped and the arm sets off from where it finished its last task. When the
space-time planner cannot solve a motion within its budget, the safe fallback that the
method's assumption guarantees takes over: keep the old escape path to the rest pose, wait
there until every other arm has parked, then move along static collision-free paths.
Every motion is a chain of jerk-limited rest-to-rest moves (`core.model.timing`), so whatever
this returns is within the arm's joint limits as it stands, and every motion it returns has
been proven to keep the clearance over continuous time (`PlanWorld.certified`).

A task pose is reached through its approach pose (`TaskGoal.approaches`): the arm plans its
way there like any motion, goes straight down to the pose, dwells, and straight back up;
the two short moves are the designed-contact span of the pose (`core.model.contacts`), the
only time the tool may touch what the task touches.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from core.collision.checker import NO_EXEMPT, CollisionChecker, Exempt
from core.collision.worlds import CERTIFY_STEP_M, DEFAULT_RESOLUTION_M, FINAL_RESOLUTION_M, PlanWorld
from core.model.contacts import ContactSpan, supports_of, surfaces_under
from core.model.errors import PlanningError
from core.model.plan import Carry, Plan, TaskRecord
from core.model.tasks import PickPlace, Task
from core.model.timing import min_duration, path_times, rest_to_rest
from core.model.trajectory import Trajectory
from core.model.transforms import invert
from core.motion.direct import Candidates
from core.motion.nonstop import nonstop_leg
from core.motion.planner import plan_motion
from core.motion.query import GoalRegion, SpaceTimeQuery
from core.motion.shortcut import shortcut
from core.motion.static_paths import GUIDE_MARGIN_M, StaticPaths
from core.motion.static_planner import StaticSettings, plan_static
from core.motion.strrt import STRRTSettings
from core.planning.ik import TaskGoal


@dataclass(frozen=True)
class PlannerSettings:
    strrt: STRRTSettings = field(default_factory=STRRTSettings)
    direct_motions: bool = True
    """Try the direct motions (`core.motion.direct`) before growing trees; False leaves
    every motion to ST-RRT* (for tests and benchmarks)."""
    static: StaticSettings = field(default_factory=StaticSettings)
    shortcut_iterations: int = 30
    resolution_m: float = DEFAULT_RESOLUTION_M
    """Motion-check step of the search [m]."""
    final_resolution_m: float = FINAL_RESOLUTION_M
    """Step of the instant checks a motion is planned again at when it failed its
    certified check [m] (and of the guide paths' second look)."""
    certify_step_m: float = CERTIFY_STEP_M
    """First step of the certified check of every returned motion [m]."""
    clearance_m: float = 0.0
    """How far every arm keeps from the other arms, the obstacles and the objects, the
    designed contacts aside (`core.model.contacts`) [m]."""
    nonstop: bool = True
    """Pass the interior waypoints of a task's motions without stopping where that is free
    and sooner (`core.motion.nonstop`); False stops at every waypoint."""
    fallback: bool = True
    """False raises `PlanningError` instead of falling back (for tests and benchmarks)."""


@dataclass(frozen=True)
class TaskStats:
    seconds: float
    iterations: int
    """ST-RRT* iterations over all motions of the pair."""
    direct: int
    """Motions solved by a direct move, without growing trees."""
    motions: int
    fallback: bool
    fallback_reason: str = ""
    timed_out: bool = False
    """Some motion hit the wall-clock cap (then the result depends on machine speed)."""
    refined: int = 0
    """Motions planned again at the final resolution after failing their certified check."""
    nonstop: int = 0
    """Motions that pass some of their waypoints without stopping."""


@dataclass(frozen=True)
class TaskOutcome:
    plan: Plan
    record: TaskRecord
    stats: TaskStats


@dataclass(frozen=True)
class _Segment:
    """One leg's goal: where the arm goes, how long it stays, what it holds on the way."""

    q: np.ndarray
    hold_s: float
    kind: str
    """'touch' | 'pick' | 'place' (a task pose), 'approach' or 'retreat' (its approach pose)."""
    carried: bool
    straight: bool = False
    """Down to a task pose or back up: one straight move (after a wait), nothing else."""
    exempt: Exempt = NO_EXEMPT
    """The designed contacts in force on the way and while there."""

    @property
    def event(self) -> bool:
        return self.kind in ("touch", "pick", "place")


@dataclass
class _Counts:
    """What planning one pair took, added up over its motions."""

    iterations: int = 0
    direct: int = 0
    motions: int = 0
    refined: int = 0
    nonstop: int = 0
    timed_out: bool = False
    proven: dict = field(default_factory=dict)
    """(leg, start time) -> motion already proven free with the leg before it (a stipple's
    way up, certified together with its way down)."""


@dataclass(frozen=True)
class _Pair:
    """Everything planning one (task, robot) pair needs, fixed for the pair."""

    plan: Plan
    """The plan the pair is added to (every other arm a moving obstacle)."""
    checker: CollisionChecker
    task: Task
    arm: int
    segs: tuple[_Segment, ...]
    obj: int | None
    """Index of the object a pick-and-place moves (None for stippling)."""
    grasp: np.ndarray | None
    """(4, 4) object pose in the TCP frame while carried."""
    rng: np.random.Generator
    t_min: float
    settings: PlannerSettings
    paths: StaticPaths | None
    counts: _Counts
    defer_escape: bool = False
    """The escape is checked at instants only, its certified check left to the caller
    (`certify_escapes`): most escapes are dropped when the arm's next task is planned."""

    @property
    def a(self):
        return self.checker.scene.arms[self.arm]

    def carry(self, seg: _Segment | None):
        return (self.obj, self.grasp) if seg is not None and seg.carried else None


@dataclass(frozen=True)
class _Motion:
    """One motion to plan: from (q0, t0) to q1, arriving no earlier than t_min, the goal then
    free for hold_s (or for good: an escape)."""

    q0: np.ndarray
    t0: float
    q1: np.ndarray
    t_min: float
    hold_s: float
    forever: bool
    what: str
    """Names the motion in failures: 'the motion to the pick pose'."""
    carry: tuple | None = None
    one_off: bool = False
    """q0 is a point unlikely to come back (along an escape): its guide paths get less effort."""
    straight: bool = False
    """Only the straight move, after the shortest wait that works (down to a task pose or
    back up from it)."""
    then: object = None
    """Arrival times -> whether the fixed moves that follow each are free (`GoalRegion.then`)."""
    memo: dict | None = None
    """Shared by the queries for this motion from other starts (`GoalRegion` memo)."""


class _Failed(Exception):
    """A motion of the pair could not be planned; `segment` is the leg it belongs to (the
    number of segments for the escape), set by the segment loop."""

    def __init__(self, reason: str, segment: int | None = None):
        super().__init__(reason)
        self.reason = reason
        self.segment = segment


def plan_task(plan: Plan, checker: CollisionChecker, task: Task, goal: TaskGoal, arm: int, *,
              rng: np.random.Generator, t_min: float = 0.0, paths: StaticPaths | None = None,
              settings: PlannerSettings = PlannerSettings(), defer_escape: bool = False) -> TaskOutcome:
    """Add (task, arm) to `plan`; the task must finish no earlier than `t_min`.

    Args:
        paths: cache of static paths to try first (shared across the tasks of a search).
        defer_escape: leave the escape's certified check to `certify_escapes` (a sequence's
            evaluation: an escape is dropped when its arm's next task is planned, so only
            the last one of each arm is ever executed).
    """
    clock = time.perf_counter()
    segs, obj, grasp = _segments(checker, task, goal, arm, plan)
    ctx = _Pair(plan, checker, task, arm, tuple(segs), obj, grasp, rng, t_min, settings, paths, _Counts(),
                defer_escape)
    try:
        new_plan, record = _plan_normal(ctx)
        fb, why = False, ""
    except _Failed as e:
        if not settings.fallback:
            raise PlanningError(task.name, ctx.a.name, e.reason) from None
        new_plan, record = _plan_fallback(ctx)
        fb, why = True, e.reason
    c = ctx.counts
    return TaskOutcome(new_plan, record, TaskStats(time.perf_counter() - clock, c.iterations, c.direct, c.motions,
                                                   fb, why, c.timed_out, c.refined,
                                                   c.nonstop))


def _segments(checker: CollisionChecker, task, goal: TaskGoal, arm: int, plan: Plan):
    """The legs of a task: to each task pose (through its approach pose, when it has one),
    with the designed contacts each leg has in force; the object moved and the grasp."""
    a = checker.scene.arms[arm]
    if isinstance(task, PickPlace):
        q_pick, q_place = goal.configurations
        grasp = invert(a.tcp_pose(q_pick)) @ task.start
        obj = checker.scene.object_index(task.object)
        if not goal.approaches:
            return ([_Segment(q_pick, task.dwell_s, "pick", False), _Segment(q_place, task.dwell_s, "place", True)],
                    obj, grasp)
        hand = checker.exempt_pairs(arm=arm, links=a.touch_links, target=("object", obj))
        resting = [None if m == obj else p for m, p in enumerate(_resting_poses(plan))]
        lift = hand | _support(checker, obj, task.start, resting)
        lower = hand | _support(checker, obj, task.goal, resting)
        pre_pick, pre_place = goal.approaches
        return ([_Segment(pre_pick, 0.0, "approach", False),
                 _Segment(q_pick, task.dwell_s, "pick", False, True, hand),
                 _Segment(pre_pick, 0.0, "retreat", True, True, lift),
                 _Segment(pre_place, 0.0, "approach", True),
                 _Segment(q_place, task.dwell_s, "place", True, True, lower),
                 _Segment(pre_place, 0.0, "retreat", False, True, hand)], obj, grasp)
    q = goal.configurations[0]
    if not goal.approaches:
        return [_Segment(q, task.dwell_s, "touch", False)], None, None
    pen = frozenset().union(*[checker.exempt_pairs(arm=arm, links=a.touch_links, target=("static", k))
                              for k in surfaces_under(checker.scene, task.point)])
    pre = goal.approaches[0]
    return ([_Segment(pre, 0.0, "approach", False), _Segment(q, task.dwell_s, "touch", False, True, pen),
             _Segment(pre, 0.0, "retreat", False, True, pen)], None, None)


def _support(checker: CollisionChecker, obj: int, pose: np.ndarray, resting) -> Exempt:
    """The pairs of object `obj` resting at `pose` and what it rests on there."""
    return frozenset().union(*[checker.exempt_pairs(obj=obj, target=t)
                               for t in supports_of(checker.scene, obj, pose, resting)])


def _resting_poses(plan: Plan) -> list[np.ndarray]:
    """Per object, where it rests once the plan so far is done."""
    return [track.resting_pose_at(np.inf) for track in plan.objects]


def _plan_normal(ctx: _Pair):
    """The task's motions in order, then the escape: first with direct motions only; when one
    fails, again with the goal before it asked to stay free long enough for the failed motion
    to get under way (the usual reason: another arm arrives right after); then with the
    ST-RRT* tree search allowed."""
    a, segs = ctx.a, ctx.segs
    extra = [0.0] * (len(segs) + 1)
    passes = [False, False, True]
    while passes:
        tree = passes.pop(0)
        try:
            return _plan_motions(ctx, extra, tree)
        except _Failed as exc:
            failure = exc
            k = exc.segment or 0
            if k > 0 and extra[k - 1] == 0.0:
                q_next = segs[k].q if k < len(segs) else a.rest
                extra[k - 1] = float(min_duration(q_next - segs[k - 1].q, a.limits))
            elif not tree and passes and not passes[0]:
                passes.pop(0)  # nothing to ask of the motion before: the second direct pass would repeat the first
    raise _Failed(failure.reason)


def _legs(ctx: _Pair, work: Plan, traj, t_cur: float, q_cur: np.ndarray, leg):
    """The one segment loop: each task segment, then the escape to rest (`seg` None).

    `leg(k, seg, work, t_cur, q_cur)` returns the waypoint times and configurations of leg k
    (stopping at each), or its trajectory (`Trajectory`, passing some waypoints without
    stopping); this loop adds the dwells, records the events and the designed-contact
    spans, chains the moves and, once the object is released, hands it over. A `_Failed`
    from leg k is tagged with k. Returns the whole trajectory, the finish time, the events,
    the spans and the carries.
    """
    a, segs = ctx.a, ctx.segs
    events, spans, t_pick, carries, finish, down = [], [], None, {}, t_cur, None
    for k, seg in enumerate(list(segs) + [None]):
        try:
            found = leg(k, seg, work, t_cur, q_cur)
        except _Failed as exc:
            raise _Failed(exc.reason, k) from None
        piece = found if isinstance(found, Trajectory) else rest_to_rest(*found, a.limits)
        if seg is not None and seg.event:
            events.append((seg.kind, piece.end_time))
            if seg.straight:  # the way down: the pose's designed contacts begin
                down = (seg.kind, piece.start_time)
            if seg.hold_s > 0:
                piece = piece.then(Trajectory.hold(piece.end, piece.end_time, piece.end_time + seg.hold_s))
        traj = traj.then(piece)
        if seg is None:
            break
        t_cur, q_cur = traj.end_time, seg.q
        if seg.kind == "pick":
            t_pick = t_cur
        if seg.kind == "place":  # released: it rests at its goal from now on
            carries = _carries(a, ctx.arm, ctx.obj, ctx.grasp, t_pick, t_cur, segs)
            work = work.with_arm(ctx.arm, traj, carries=carries)
        if seg.kind == "retreat" and down is not None:  # back up: they end
            spans.append(ContactSpan(down[0], down[1], t_cur))
            down = None
        if k == len(segs) - 1:
            finish = t_cur
    return traj, finish, events, tuple(spans), carries


def _plan_motions(ctx: _Pair, extra: list[float], tree: bool):
    a, arm, plan, settings = ctx.a, ctx.arm, ctx.plan, ctx.settings
    t_start = plan.escape_from[arm] if plan.escape_from[arm] is not None else 0.0
    traj = plan.trajectories[arm].until(t_start)
    work = plan.with_arm(arm, traj, escape_from=None)

    def leg(k, seg, work, t_cur, q_cur):
        if seg is None:  # the escape to the rest pose, from where the task finished
            world = PlanWorld(ctx.checker, work, arm, resolution_m=settings.resolution_m)
            m = _Motion(q_cur, t_cur, a.rest, 0.0, 0.0, True, "the escape to the rest pose")
            found = _solve(ctx, world, m, tree=tree, certify=not ctx.defer_escape)
            if found is None:
                raise _Failed("the escape to the rest pose: no direct motion")
            return found  # stopping where it does: the next task's step back reads those stops
        carry = ctx.carry(seg)
        world = PlanWorld(ctx.checker, work, arm, carry=carry, resolution_m=settings.resolution_m, exempt=seg.exempt)
        tail, then = _dip(ctx, k, work, extra)
        # the task must finish no earlier than t_min: the last leg the arm can wait before
        # (not a straight one) arrives no earlier than that less the fixed moves after it
        last = k == max(i for i, s in enumerate(ctx.segs) if not s.straight)
        m = _Motion(q_cur, t_cur, seg.q, ctx.t_min - tail if last else 0.0, seg.hold_s + extra[k], False,
                    _what(seg), carry, straight=seg.straight, then=then, memo={})
        if seg.straight:
            # at once, as the approach's arrival was chosen for (`_dip`); else after a wait
            d = float(min_duration(seg.q - q_cur, a.limits))
            now = (np.array([t_cur, t_cur + d]), np.vstack([q_cur, seg.q]))
            proven = ctx.counts.proven.pop((k, t_cur), None)
            if proven is None and d > 0 and t_cur + d >= m.t_min:
                proven = _certified_dip(ctx, world, k, now, m.hold_s)
            if proven:
                ctx.counts.motions += 1
                ctx.counts.direct += 1
                return now
            found = _solve(ctx, world, m, tree=False, midway=False)
            if found is None:
                raise _Failed(f"{m.what}: blocked")
            return found
        has_escape = k == 0 and plan.escape_from[arm] is not None
        found = _solve(ctx, world, m, tree=False, midway=not has_escape)
        if found is None and k == 0:
            found = _back_along_escape(ctx, world, t_start, m)
        if found is None and not tree:
            raise _Failed(f"{m.what}: no direct motion")
        return _nonstop(ctx, world, found if found is not None else _solve(ctx, world, m), m)

    full, finish, events, spans, carries = _legs(ctx, work, traj, t_start, traj.at(t_start), leg)
    record = TaskRecord(ctx.task.name, a.name, t_start, finish, tuple(events), contacts=spans)
    return plan.with_arm(arm, full, escape_from=finish, task=record, carries=carries), record


def _certified_dip(ctx: _Pair, world: PlanWorld, k: int, now, hold_s: float) -> bool:
    """Certify the straight leg k going at once (`now`) and its hold; when the next leg is
    the straight way back up in the same world (a stipple), that one too, in one check,
    remembered for it."""
    segs, a = ctx.segs, ctx.a
    down = _timed(ctx, now)
    nxt = segs[k + 1] if k + 1 < len(segs) else None
    if nxt is None or not nxt.straight or nxt.exempt != segs[k].exempt or nxt.carried != segs[k].carried:
        return _certified(ctx, world, down, hold_s)
    dwell = segs[k].hold_s  # what the arm spends there (hold_s may ask the pose to stay free longer)
    t_up = down.end_time + dwell
    d = float(min_duration(nxt.q - segs[k].q, a.limits))
    whole = down.then(Trajectory.hold(down.end, down.end_time, t_up)) if dwell > 0 else down
    whole = whole.then(rest_to_rest(np.array([t_up, t_up + d]), np.vstack([segs[k].q, nxt.q]), a.limits))
    if not _certified(ctx, world, whole, 0.0):
        return _certified(ctx, world, down, hold_s)
    ctx.counts.proven[(k + 1, t_up)] = True
    return True


def _dip(ctx: _Pair, k: int, work: Plan, extra: list[float]):
    """For leg k, the quickest duration of the straight legs right after it (the way down to
    a task pose, its dwell, the way back up) and, when there are any, a check of them
    started at a given arrival (at the search's resolution, each in its own world: with its
    designed contacts, holding the object where the task does, the object put down after
    the place). The moves' shape does not depend on when they start: their samples are
    computed once."""
    segs, a = ctx.segs, ctx.a
    j = k + 1
    while j < len(segs) and segs[j].straight:
        j += 1
    if j == k + 1 or segs[k].straight:
        return 0.0, None
    parts = []
    q_prev, tail = segs[k].q, 0.0
    for i in range(k + 1, j):
        seg = segs[i]
        d = float(min_duration(seg.q - q_prev, a.limits))
        hold = seg.hold_s + extra[i]
        piece = rest_to_rest(np.array([0.0, d]), np.vstack([q_prev, seg.q]), a.limits)
        ts = np.linspace(0.0, d + hold, max(2, int(np.ceil((d + hold) / _DIP_STEP_S)) + 1))
        plan = work
        if ctx.obj is not None and not seg.carried and any(s.kind == "place" for s in segs[k + 1:i]):
            # back up after the place: the object rests at its goal from then on
            plan = work.with_arm(ctx.arm, work.trajectories[ctx.arm],
                                 carries=_carries(a, ctx.arm, ctx.obj, ctx.grasp, -2.0, -1.0, segs))
        carry = ctx.carry(seg)  # within a task always the same object and grasp, or None
        same = parts and parts[-1][0] is plan and (parts[-1][1] is None) == (carry is None) \
            and parts[-1][2] == seg.exempt
        if same:  # one world for both moves (a stipple's way down and up): one check
            parts[-1][3].append(tail + ts)
            parts[-1][4].append(piece.at(ts))
        else:
            parts.append((plan, carry, seg.exempt, [tail + ts], [piece.at(ts)]))
        tail += d + seg.hold_s
        q_prev = seg.q
    checks = [(PlanWorld(ctx.checker, plan, ctx.arm, carry=carry, resolution_m=ctx.settings.resolution_m,
                         exempt=exempt), np.concatenate(ts), np.vstack(qs)) for plan, carry, exempt, ts, qs in parts]

    def free(t: np.ndarray) -> np.ndarray:
        t = np.atleast_1d(t)
        ok = np.ones(len(t), bool)
        for world, ts, q in checks:
            if ok.any():
                c = np.flatnonzero(ok)
                times = (t[c, None] + ts[None, :]).ravel()
                ok[c] = world.states_free(np.tile(q, (len(c), 1)), times).reshape(len(c), -1).all(axis=1)
        return ok

    return tail, free


_DIP_STEP_S = 0.01
"""Sample step of the check of the fixed moves after an approach pose [s] (each move is a
centimetre or so: the instants are a millimetre or two apart, and the certified check
follows)."""


def _what(seg: _Segment) -> str:
    """How a leg is named in failures."""
    if seg.kind == "approach":
        return "the motion to the approach pose"
    if seg.kind == "retreat":
        return "the way back up to the approach pose"
    return f"the way down to the {seg.kind} pose" if seg.straight else f"the motion to the {seg.kind} pose"


def _back_along_escape(ctx: _Pair, world: PlanWorld, t_start: float, m: _Motion, stops: int = 8):
    """Head back along the old escape path towards the rest pose (the others have kept clear
    of it, and of the rest pose after it), stopping at the first of `stops` points along it
    (the last one: rest) from which waiting and a direct motion work. A step back usually
    lets the other arm pass: far sooner than the whole way to rest and out again, which was
    the only option before (grid-2, 12 sequences: mean makespan 10.6 -> 6.3 s, no more
    planning time). The step back is a motion of its own (from rest to rest at the stop),
    timed under the limits and checked like any other."""
    plan, arm = ctx.plan, ctx.arm
    old = plan.trajectories[arm]
    if plan.escape_from[arm] is None or old.end_time <= t_start + 1e-9:
        return None
    knots = old.rest_knots()
    way = old.positions[knots[old.times[knots] >= t_start - 1e-9]]
    if len(way) < 2:
        return None
    way = way[np.concatenate([[True], np.linalg.norm(np.diff(way, axis=0), axis=1) > 1e-9])]
    step = np.linalg.norm(np.diff(way, axis=0), axis=1)
    if len(way) < 2 or step.sum() <= 1e-9:
        return None
    cum = np.concatenate([[0.0], np.cumsum(step)])
    limits = ctx.a.limits
    for f in np.arange(1, stops + 1) / stops:
        k = min(int(np.searchsorted(cum, f * cum[-1], side="right")) - 1, len(step) - 1)
        p = way[k] + (f * cum[-1] - cum[k]) / step[k] * (way[k + 1] - way[k])
        path = np.vstack([way[: k + 1], p[None]]) if np.linalg.norm(p - way[k]) > 1e-9 else way[: k + 1]
        times = path_times(path, limits, t_start)
        if not world.motions_free(path[:-1], times[:-1], path[1:], times[1:]).all():
            continue
        found = _solve(ctx, world, replace(m, q0=path[-1], t0=float(times[-1]), one_off=True), tree=False,
                       midway=False)
        if found is None:
            continue
        if _certified(ctx, world, rest_to_rest(times, path, limits)):
            return np.concatenate([times, found[0][1:]]), np.vstack([path, found[1][1:]])
    return None


def _nonstop(ctx: _Pair, world: PlanWorld, found: tuple[np.ndarray, np.ndarray], m: _Motion):
    """The motion `found` passing its interior waypoints without stopping where that is free
    and sooner (`core.motion.nonstop`), else as found."""
    if not ctx.settings.nonstop:
        return found
    a = ctx.a
    def final_ok(tr: Trajectory) -> bool:
        return _certified(ctx, world, tr, m.hold_s, m.forever) and (m.then is None or bool(m.then(tr.end_time)[0]))

    leg = nonstop_leg(world, final_ok, *found, a.limits, a.model.lower, a.model.upper, t_min=m.t_min)
    if leg is None:
        return found
    ctx.counts.nonstop += 1
    return leg


def _solve(ctx: _Pair, world: PlanWorld, m: _Motion, *, tree: bool = True, midway: bool = True,
           certify: bool = True):
    """Space-time motion (times, positions), shortcut; with tree=False only the direct
    motions are tried and None is returned when they fail.

    The search checks motions at instants `settings.resolution_m` apart; the motion it
    returns must then pass the certified check (`PlanWorld.certified`: free over
    continuous time, with the clearance, the goal's hold included). One that does not is
    planned again at the finer `settings.final_resolution_m`, and certified again
    (`certify` False: the motion as the search found it, certified later by the caller)."""
    found = _attempt(ctx, world, m, tree, midway)
    if found is None or not certify or _certified(ctx, world, _timed(ctx, found), m.hold_s, m.forever):
        return found
    ctx.counts.refined += 1
    fine = world.refined(ctx.settings.final_resolution_m)
    for deeper in (False, True) if tree else (False,):
        again = _attempt(ctx, fine, m, deeper, midway)
        if again is not None and _certified(ctx, fine, _timed(ctx, again), m.hold_s, m.forever):
            return again
    if tree:
        raise _Failed(f"{m.what}: no motion found keeps the clearance over its whole way")
    return None


def _timed(ctx: _Pair, found) -> Trajectory:
    """A motion (times, positions, stopping at each) as the arm executes it."""
    return rest_to_rest(found[0], found[1], ctx.a.limits)


def _certified(ctx: _Pair, world: PlanWorld, traj: Trajectory, hold_s: float = 0.0, forever: bool = False) -> bool:
    """Whether the arm following `traj`, then holding its end, provably keeps the clearance."""
    return world.certified(traj, hold_s, forever, step_m=ctx.settings.certify_step_m).ok


def _attempt(ctx: _Pair, world: PlanWorld, m: _Motion, tree: bool, midway: bool):
    a, arm, paths, settings = ctx.a, ctx.arm, ctx.paths, ctx.settings
    q0, t0, q1, carry = m.q0, m.t0, m.q1, m.carry
    guides, detours = [], []
    if paths is not None and not m.straight:  # static paths, planned (once, cached) only when the planner gets to them
        def guide(t):
            return lambda: paths.path(arm, q0, q1, carry, _layout(world.plan, t, carry), one_off=m.one_off)

        def via_rest():
            layout = _layout(world.plan, max(t0, world.horizon), carry)
            g1 = paths.path(arm, q0, a.rest, carry, layout, one_off=m.one_off)
            g2 = paths.path(arm, a.rest, q1, carry, layout) if g1 is not None else None
            return np.vstack([g1, g2[1:]]) if g2 is not None else None

        # objects resting now, and where they rest once the others are done
        guides = [guide(t) for t in dict.fromkeys([t0, max(t0, world.horizon)])]
        # through the rest pose, a place to wait that blocks nobody (carrying: with the object)
        if not (np.allclose(q0, a.rest) or np.allclose(q1, a.rest)):
            detours = [via_rest]
    query = SpaceTimeQuery(q0, t0, q1, a.limits, a.model.lower, a.model.upper, t_min=m.t_min, hold_s=m.hold_s,
                           hold_forever=m.forever)
    candidates = Candidates(tuple(guides), tuple(detours), midway) if settings.direct_motions or m.straight else None
    goal = GoalRegion(world, query, then=m.then, memo=m.memo)
    res = plan_motion(world, query, ctx.rng, settings.strrt if tree else replace(settings.strrt, max_iterations=0),
                      candidates, goal)
    c = ctx.counts
    c.iterations += res.iterations
    c.timed_out |= res.timed_out
    if not res.ok and not tree:
        return None
    c.motions += 1
    c.direct += int(res.direct)
    if not res.ok:
        raise _Failed(f"{m.what}: {res.reason}")
    if res.direct:  # a straight or static-guide motion after a wait: nothing left to cut
        return res.times, res.positions
    return shortcut(world, res.times, res.positions, a.limits, rng=ctx.rng, iterations=settings.shortcut_iterations,
                    t_min=m.t_min, goal_valid=goal.valid)


def _layout(plan: Plan, t: float, carry) -> tuple[np.ndarray | None, ...] | None:
    """Where each object rests at time t (None: in some arm's hand, or the one `carry`ed)."""
    if not plan.objects:
        return None
    poses, holder = plan.objects_at(np.array([t]))
    return tuple(None if (holder[0, m] >= 0 or (carry is not None and m == carry[0])) else poses[0, m]
                 for m in range(len(plan.objects)))


def _carries(a, arm, obj, grasp, t_pick, t_place, segs):
    """The object carried from t_pick to t_place and put down where the place pose holds it."""
    if obj is None:
        return {}
    place = next(s for s in segs if s.kind == "place")
    place_pose = a.tcp_pose(place.q) @ grasp
    return {obj: Carry(arm, float(t_pick), float(t_place), grasp, place_pose)}


def _plan_fallback(ctx: _Pair):
    """Old escape path to rest, wait until everything is parked, then static paths (straight
    down to each task pose and back up, as always), each leg certified like any other."""
    a, arm, plan, settings, segs = ctx.a, ctx.arm, ctx.plan, ctx.settings, ctx.segs
    traj = plan.trajectories[arm]
    others_end = max((tr.end_time for r, tr in enumerate(plan.trajectories) if r != arm), default=0.0)
    if not _escape_certified(ctx.checker, plan, arm, settings):  # it was only checked at instants, and it stays
        raise PlanningError(ctx.task.name, a.name, "the fallback's way to rest along the old escape path does not "
                            f"keep the clearance ({settings.clearance_m * 1000:g} mm)")

    def leg(k, seg, work, t_cur, q_cur):
        q_to = seg.q if seg is not None else a.rest
        what = f"the {seg.kind} pose" if seg is not None else "the rest pose"
        carry = ctx.carry(seg)
        exempt = seg.exempt if seg is not None else NO_EXEMPT
        world = PlanWorld(ctx.checker, work, arm, carry=carry, resolution_m=settings.resolution_m, exempt=exempt)
        if not world.states_free(q_to[None], np.array([t_cur]))[0]:
            raise PlanningError(ctx.task.name, a.name, f"{what} is in collision even with every other arm parked")
        world = world.refined(settings.final_resolution_m)
        straight = np.vstack([q_cur, q_to])
        path = straight if seg is not None and seg.straight else None
        if path is None and ctx.paths is not None:
            path = ctx.paths.path(arm, q_cur, q_to, carry, _layout(work, t_cur, carry))
        if path is not None and not (seg is not None and seg.straight):
            n = len(path) - 1
            if not world.motions_free(path[:-1], np.full(n, t_cur), path[1:], np.full(n, t_cur)).all():
                path = None
        if path is None:
            # a millimetre more than the clearance, so that the certified check below passes
            roomy = PlanWorld(ctx.checker.with_clearance(settings.clearance_m + GUIDE_MARGIN_M), work, arm,
                              carry=carry, resolution_m=settings.final_resolution_m, exempt=exempt)
            path = plan_static(roomy, t_cur, q_cur, q_to, a.model.lower, a.model.upper, ctx.rng, settings.static)
        if path is None:
            raise PlanningError(ctx.task.name, a.name,
                                f"no collision-free path to {what} even with every other arm parked")
        path = path[np.concatenate([[True], np.abs(np.diff(path, axis=0)).max(axis=1) > 1e-12])]
        times = path_times(path, a.limits, t_cur)
        if seg is not None and k == len(segs) - 1 and times[-1] < ctx.t_min:
            times = times + (ctx.t_min - times[-1])
        hold = seg.hold_s if seg is not None else 0.0
        if len(path) > 1 and not _certified(ctx, world, rest_to_rest(times, path, a.limits), hold, seg is None):
            raise PlanningError(ctx.task.name, a.name, f"the way to {what} does not keep the clearance "
                                f"({settings.clearance_m * 1000:g} mm) even with every other arm parked")
        return times, path

    t_cur = max(traj.end_time, others_end, plan.end_time)
    # from where the old path ends: the rest pose after an escape (as the method has it)
    full, finish, events, spans, carries = _legs(ctx, plan, traj, t_cur, traj.end, leg)
    t_start = plan.escape_from[arm] if plan.escape_from[arm] is not None else 0.0
    record = TaskRecord(ctx.task.name, a.name, t_start, finish, tuple(events), fallback=True, contacts=spans)
    return plan.with_arm(arm, full, escape_from=finish, task=record, carries=carries), record


def _escape_certified(checker: CollisionChecker, plan: Plan, arm: int, settings: PlannerSettings) -> bool:
    """Whether arm `arm`'s trailing escape (from `plan.escape_from`) keeps the clearance
    over continuous time, the rest pose for good after it."""
    t0 = plan.escape_from[arm]
    if t0 is None:
        return True
    world = PlanWorld(checker, plan, arm, resolution_m=settings.resolution_m)
    return world.certified(plan.trajectories[arm].since(t0), forever=True, step_m=settings.certify_step_m).ok


def certify_escapes(plan: Plan, checker: CollisionChecker, settings: PlannerSettings, rng: np.random.Generator,
                    paths: StaticPaths | None = None) -> Plan:
    """The plan with every arm's trailing escape certified (`PlanWorld.certified`): the
    escapes a sequence's evaluation planned with `defer_escape` were checked at instants
    only, and the last one of each arm is executed. One that fails is planned again, among
    everything else as it stands, and certified; `PlanningError` when that fails too."""
    for arm, t0 in enumerate(plan.escape_from):
        if _escape_certified(checker, plan, arm, settings):
            continue
        a = checker.scene.arms[arm]
        traj = plan.trajectories[arm]
        last = next((rec.task for rec in reversed(plan.tasks) if rec.robot == a.name), "-")
        ctx = _Pair(plan, checker, None, arm, (), None, None, rng, 0.0, settings, paths, _Counts())
        world = PlanWorld(checker, plan.with_arm(arm, traj.until(t0), escape_from=None), arm,
                          resolution_m=settings.final_resolution_m)
        m = _Motion(traj.at(t0), t0, a.rest, 0.0, 0.0, True, "the escape to the rest pose")
        try:
            found = _solve(ctx, world, m, tree=True)
        except _Failed as exc:
            raise PlanningError(last, a.name, exc.reason) from None
        plan = plan.with_arm(arm, traj.until(t0).then(rest_to_rest(*found, a.limits)), escape_from=t0)
    return plan
