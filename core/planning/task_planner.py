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

import numpy as np

from core.collision.checker import CollisionChecker
from core.collision.worlds import PlanWorld
from core.model.errors import PlanningError
from core.model.plan import Plan, TaskRecord
from core.model.tasks import Task
from core.model.timing import min_duration
from core.model.trajectory import Trajectory
from core.motion.static_paths import StaticPaths
from core.planning.fallback import certify_escapes, plan_fallback
from core.planning.ik import TaskGoal
from core.planning.motion_solve import back_along_escape, certified_motion, nonstop, solve_motion
from core.planning.pair_context import (
    Counts,
    Motion,
    MotionFailed,
    PairContext,
    PlannerSettings,
    Segment,
    TaskOutcome,
    TaskStats,
    carries_of,
)
from core.planning.task_legs import task_legs, walk_legs

__all__ = ["PlannerSettings", "PlanningError", "TaskOutcome", "TaskStats", "certify_escapes", "plan_task"]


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
    segs, obj, grasp = task_legs(checker, task, goal, arm, plan)
    ctx = PairContext(plan, checker, task, arm, tuple(segs), obj, grasp, rng, t_min, settings, paths, Counts(),
                defer_escape)
    try:
        new_plan, record = _plan_normal(ctx)
        fb, why = False, ""
    except MotionFailed as e:
        if not settings.fallback:
            raise PlanningError(task.name, ctx.a.name, e.reason) from None
        new_plan, record = plan_fallback(ctx)
        fb, why = True, e.reason
    c = ctx.counts
    return TaskOutcome(new_plan, record, TaskStats(time.perf_counter() - clock, c.iterations, c.direct, c.motions,
                                                   fb, why, c.timed_out, c.refined,
                                                   c.nonstop))


def _plan_normal(ctx: PairContext):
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
        except MotionFailed as exc:
            failure = exc
            k = exc.segment or 0
            if k > 0 and extra[k - 1] == 0.0:
                q_next = segs[k].q if k < len(segs) else a.rest
                extra[k - 1] = float(min_duration(q_next - segs[k - 1].q, a.limits))
            elif not tree and passes and not passes[0]:
                passes.pop(0)  # nothing to ask of the motion before: the second direct pass would repeat the first
    raise MotionFailed(failure.reason)


def _plan_motions(ctx: PairContext, extra: list[float], tree: bool):
    a, arm, plan, settings = ctx.a, ctx.arm, ctx.plan, ctx.settings
    t_start = plan.escape_from[arm] if plan.escape_from[arm] is not None else 0.0
    traj = plan.trajectories[arm].until(t_start)
    work = plan.with_arm(arm, traj, escape_from=None)

    def leg(k, seg, work, t_cur, q_cur):
        if seg is None:  # the escape to the rest pose, from where the task finished
            world = PlanWorld(ctx.checker, work, arm, resolution_m=settings.resolution_m)
            return _escape(ctx, world, t_cur, q_cur, tree)
        carry = ctx.carry(seg)
        world = PlanWorld(ctx.checker, work, arm, carry=carry, resolution_m=settings.resolution_m, exempt=seg.exempt)
        tail, then = _dip(ctx, k, work, extra)
        # the task must finish no earlier than t_min: the last leg the arm can wait before
        # (not a straight one) arrives no earlier than that less the fixed moves after it
        last = k == max(i for i, s in enumerate(ctx.segs) if not s.straight)
        m = Motion(q_cur, t_cur, seg.q, ctx.t_min - tail if last else 0.0, seg.hold_s + extra[k], False,
                    _what(seg), carry, straight=seg.straight, then=then, memo={})
        if seg.straight:
            # at once, as the approach's arrival was chosen for (`_dip`); else after a wait
            now = seg.fixed_move(q_cur, t_cur, a.limits)
            proven = ctx.counts.proven.pop((k, t_cur), None)
            if proven is None and now.end_time > t_cur and now.end_time >= m.t_min:
                proven = _certified_dip(ctx, world, k, now, m.hold_s)
            if proven:
                ctx.counts.motions += 1
                ctx.counts.direct += 1
                return now
            if seg.path is not None:  # a stroke is drawn as it was traced, or not at all
                raise MotionFailed(f"{m.what}: blocked")
            found = solve_motion(ctx, world, m, tree=False, midway=False)
            if found is None:
                raise MotionFailed(f"{m.what}: blocked")
            return found
        has_escape = k == 0 and plan.escape_from[arm] is not None
        found = solve_motion(ctx, world, m, tree=False, midway=not has_escape)
        if found is None and k == 0:
            found = back_along_escape(ctx, world, t_start, m)
        if found is None and not tree:
            raise MotionFailed(f"{m.what}: no direct motion")
        return nonstop(ctx, world, found if found is not None else solve_motion(ctx, world, m), m)

    full, finish, events, spans, carries = walk_legs(ctx, work, traj, t_start, traj.at(t_start), leg)
    record = TaskRecord(ctx.task.name, a.name, t_start, finish, tuple(events), contacts=spans)
    return plan.with_arm(arm, full, escape_from=finish, task=record, carries=carries), record


def _escape(ctx: PairContext, world: PlanWorld, t_cur: float, q_cur: np.ndarray, tree: bool):
    """The escape to rest from where the task finished (stopping where it does: the next
    task's step back reads those stops), after `escape_hover_s` where the arm there is free
    that long (else at once)."""
    a, hover = ctx.a, ctx.settings.escape_hover_s
    for wait in ((hover, 0.0) if hover > 0 else (0.0,)):
        if wait > 0 and not certified_motion(ctx, world, Trajectory.hold(q_cur, t_cur, t_cur + wait)):
            continue
        m = Motion(q_cur, t_cur + wait, a.rest, 0.0, 0.0, True, "the escape to the rest pose")
        found = solve_motion(ctx, world, m, tree=tree and wait == 0.0, certify=not ctx.defer_escape)
        if found is not None:
            return found if wait == 0.0 else (np.concatenate([[t_cur], found[0]]), np.vstack([q_cur, found[1]]))
    raise MotionFailed("the escape to the rest pose: no direct motion")


def _certified_dip(ctx: PairContext, world: PlanWorld, k: int, down: Trajectory, hold_s: float) -> bool:
    """Certify the fixed leg k going at once (`down`) and its hold; when the next leg is
    fixed too in the same world (a stipple's way back up, a stroke's drawing), that one
    too, in one check, remembered for it."""
    segs, a = ctx.segs, ctx.a
    nxt = segs[k + 1] if k + 1 < len(segs) else None
    if nxt is None or not nxt.straight or nxt.exempt != segs[k].exempt or nxt.carried != segs[k].carried:
        return certified_motion(ctx, world, down, hold_s)
    dwell = segs[k].hold_s  # what the arm spends there (hold_s may ask the pose to stay free longer)
    t_up = down.end_time + dwell
    whole = down.then(Trajectory.hold(down.end, down.end_time, t_up)) if dwell > 0 else down
    whole = whole.then(nxt.fixed_move(segs[k].q, t_up, a.limits))
    if not certified_motion(ctx, world, whole, 0.0):
        return certified_motion(ctx, world, down, hold_s)
    ctx.counts.proven[(k + 1, t_up)] = True
    return True


def _dip(ctx: PairContext, k: int, work: Plan, extra: list[float]):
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
        piece = seg.fixed_move(q_prev, 0.0, a.limits)
        d = piece.end_time
        hold = seg.hold_s + extra[i]
        ts = np.linspace(0.0, d + hold, max(2, int(np.ceil((d + hold) / _DIP_STEP_S)) + 1))
        plan = work
        if ctx.obj is not None and not seg.carried and any(s.kind == "place" for s in segs[k + 1:i]):
            # back up after the place: the object rests at its goal from then on
            plan = work.with_arm(ctx.arm, work.trajectories[ctx.arm],
                                 carries=carries_of(a, ctx.arm, ctx.obj, ctx.grasp, -2.0, -1.0, segs))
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


def _what(seg: Segment) -> str:
    """How a leg is named in failures."""
    if seg.kind == "approach":
        return "the motion to the approach pose"
    if seg.kind == "retreat":
        return "the way back up to the approach pose"
    return f"the way down to the {seg.kind} pose" if seg.straight else f"the motion to the {seg.kind} pose"


