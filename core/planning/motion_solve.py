"""One motion of a pair among the moving arms: direct motions and ST-RRT* (`plan_motion`),
stepping back along the old escape, passing waypoints without stopping, and the certified
check every returned motion passes (planned again at the final resolution when it fails)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from core.collision.worlds import PlanWorld
from core.model.timing import path_times, rest_to_rest
from core.model.trajectory import Trajectory
from core.motion.direct import Candidates
from core.motion.nonstop import nonstop_leg
from core.motion.planner import plan_motion
from core.motion.query import GoalRegion, SpaceTimeQuery
from core.motion.shortcut import shortcut
from core.planning.pair_context import (
    Motion,
    MotionFailed,
    PairContext,
    layout_at,
)


def back_along_escape(ctx: PairContext, world: PlanWorld, t_start: float, m: Motion, stops: int = 8):
    """Head back along the old escape path towards the rest pose (the others have kept clear
    of it, and of the rest pose after it), stopping at the first of `stops` points along it
    (the last one: rest) from which waiting and a direct motion work. A step back usually
    lets the other arm pass: far sooner than the whole way to rest and out again. The step
    back is a motion of its own (from rest to rest at the stop), timed under the limits and
    checked like any other."""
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
        found = solve_motion(ctx, world, replace(m, q0=path[-1], t0=float(times[-1]), one_off=True), tree=False,
                       midway=False)
        if found is None:
            continue
        if certified_motion(ctx, world, rest_to_rest(times, path, limits)):
            return np.concatenate([times, found[0][1:]]), np.vstack([path, found[1][1:]])
    return None


def nonstop(ctx: PairContext, world: PlanWorld, found: tuple[np.ndarray, np.ndarray], m: Motion):
    """The motion `found` passing its interior waypoints without stopping where that is free
    and sooner (`core.motion.nonstop`), else as found."""
    if not ctx.settings.nonstop:
        return found
    a = ctx.a
    def final_ok(tr: Trajectory) -> bool:
        return (certified_motion(ctx, world, tr, m.hold_s, m.forever)
                and (m.then is None or bool(m.then(tr.end_time)[0])))

    leg = nonstop_leg(world, final_ok, *found, a.limits, a.model.lower, a.model.upper, t_min=m.t_min)
    if leg is None:
        return found
    ctx.counts.nonstop += 1
    return leg


def solve_motion(ctx: PairContext, world: PlanWorld, m: Motion, *, tree: bool = True, midway: bool = True,
           certify: bool = True):
    """Space-time motion (times, positions), shortcut; with tree=False only the direct
    motions are tried and None is returned when they fail.

    The search checks motions at instants `settings.resolution_m` apart; the motion it
    returns must then pass the certified check (`PlanWorld.certified`: free over
    continuous time, with the clearance, the goal's hold included). One that does not is
    planned again at the finer `settings.final_resolution_m`, and certified again
    (`certify` False: the motion as the search found it, certified later by the caller)."""
    found = _attempt(ctx, world, m, tree, midway)
    if found is None or not certify or certified_motion(ctx, world, timed_found(ctx, found), m.hold_s, m.forever):
        return found
    ctx.counts.refined += 1
    fine = world.refined(ctx.settings.final_resolution_m)
    for deeper in (False, True) if tree else (False,):
        again = _attempt(ctx, fine, m, deeper, midway)
        if again is not None and certified_motion(ctx, fine, timed_found(ctx, again), m.hold_s, m.forever):
            return again
    if tree:
        raise MotionFailed(f"{m.what}: no motion found keeps the clearance over its whole way")
    return None


def timed_found(ctx: PairContext, found) -> Trajectory:
    """A motion (times, positions, stopping at each) as the arm executes it."""
    return rest_to_rest(found[0], found[1], ctx.a.limits)


def certified_motion(ctx: PairContext, world: PlanWorld, traj: Trajectory, hold_s: float = 0.0,
                     forever: bool = False) -> bool:
    """Whether the arm following `traj`, then holding its end, provably keeps the clearance."""
    return world.certified(traj, hold_s, forever, step_m=ctx.settings.certify_step_m).ok


def _attempt(ctx: PairContext, world: PlanWorld, m: Motion, tree: bool, midway: bool):
    a, arm, paths, settings = ctx.a, ctx.arm, ctx.paths, ctx.settings
    q0, t0, q1, carry = m.q0, m.t0, m.q1, m.carry
    guides, detours = [], []
    if paths is not None and not m.straight:  # static paths, planned (once, cached) only when the planner gets to them
        def guide(t):
            return lambda: paths.path(arm, q0, q1, carry, layout_at(world.plan, t, carry), one_off=m.one_off)

        def via_rest():
            layout = layout_at(world.plan, max(t0, world.horizon), carry)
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
        raise MotionFailed(f"{m.what}: {res.reason}")
    if res.direct:  # a straight or static-guide motion after a wait: nothing left to cut
        return res.times, res.positions
    return shortcut(world, res.times, res.positions, a.limits, rng=ctx.rng, iterations=settings.shortcut_iterations,
                    t_min=m.t_min, goal_valid=goal.valid)
