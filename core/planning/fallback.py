"""When a motion is not found in its budget: the method's safe fallback (the old escape to
rest, wait until every other arm has parked, static paths), and the certification of the
escapes a sequence's evaluation leaves in its plan."""
from __future__ import annotations

import numpy as np

from core.collision.checker import NO_EXEMPT, CollisionChecker
from core.collision.worlds import PlanWorld
from core.model.errors import PlanningError
from core.model.plan import Plan, TaskRecord
from core.model.timing import path_times, rest_to_rest
from core.motion.static_paths import GUIDE_MARGIN_M, StaticPaths
from core.motion.static_planner import plan_static
from core.planning.motion_solve import certified_motion, solve_motion
from core.planning.pair_context import (
    Counts,
    Motion,
    MotionFailed,
    PairContext,
    PlannerSettings,
    layout_at,
)
from core.planning.task_legs import walk_legs


def plan_fallback(ctx: PairContext):
    """Old escape path to rest, wait until everything is parked, then static paths (straight
    down to each task pose and back up, as always), each leg certified like any other."""
    a, arm, plan, settings, segs = ctx.a, ctx.arm, ctx.plan, ctx.settings, ctx.segs
    traj = plan.trajectories[arm]
    others_end = max((tr.end_time for r, tr in enumerate(plan.trajectories) if r != arm), default=0.0)
    if not escape_certified(ctx.checker, plan, arm, settings):  # it was only checked at instants, and it stays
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
            path = ctx.paths.path(arm, q_cur, q_to, carry, layout_at(work, t_cur, carry))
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
        if len(path) > 1 and not certified_motion(ctx, world, rest_to_rest(times, path, a.limits), hold, seg is None):
            raise PlanningError(ctx.task.name, a.name, f"the way to {what} does not keep the clearance "
                                f"({settings.clearance_m * 1000:g} mm) even with every other arm parked")
        return times, path

    t_cur = max(traj.end_time, others_end, plan.end_time)
    # from where the old path ends: the rest pose after an escape (as the method has it)
    full, finish, events, spans, carries = walk_legs(ctx, plan, traj, t_cur, traj.end, leg)
    t_start = plan.escape_from[arm] if plan.escape_from[arm] is not None else 0.0
    record = TaskRecord(ctx.task.name, a.name, t_start, finish, tuple(events), fallback=True, contacts=spans)
    return plan.with_arm(arm, full, escape_from=finish, task=record, carries=carries), record


def escape_certified(checker: CollisionChecker, plan: Plan, arm: int, settings: PlannerSettings) -> bool:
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
        if escape_certified(checker, plan, arm, settings):
            continue
        a = checker.scene.arms[arm]
        traj = plan.trajectories[arm]
        last = next((rec.task for rec in reversed(plan.tasks) if rec.robot == a.name), "-")
        ctx = PairContext(plan, checker, None, arm, (), None, None, rng, 0.0, settings, paths, Counts())
        world = PlanWorld(checker, plan.with_arm(arm, traj.until(t0), escape_from=None), arm,
                          resolution_m=settings.final_resolution_m)
        m = Motion(traj.at(t0), t0, a.rest, 0.0, 0.0, True, "the escape to the rest pose")
        try:
            found = solve_motion(ctx, world, m, tree=True)
        except MotionFailed as exc:
            raise PlanningError(last, a.name, exc.reason) from None
        plan = plan.with_arm(arm, traj.until(t0).then(rest_to_rest(*found, a.limits)), escape_from=t0)
    return plan
