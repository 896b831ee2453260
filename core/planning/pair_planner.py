"""One pair of a sequence into a plan: `plan_task` to the goal that finishes first, and the
checks a pair needs beyond its own motions.

Options: when the other arms hold the task's first goal up (`held_up`), each of its other
goals (`TaskGoal.options`) is planned too and the soonest kept. Free order: an object may
be put down while arms planned before are still at work (they were planned with it where
it was); if one of them then meets it (`others_clear`), the pair is planned again to finish
after everything planned so far, as under the serial rule, where the others are only on
their escapes by then.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from core.collision.checker import CollisionChecker
from core.collision.worlds import PlanWorld
from core.model.limits import JointLimits
from core.model.plan import Plan
from core.model.tasks import Task
from core.model.timing import joint_min_duration, min_duration
from core.motion.static_paths import StaticPaths
from core.planning.ik import TaskGoal
from core.planning.pair_context import PlannerSettings, TaskOutcome
from core.planning.task_planner import plan_task

HELD_UP_S = 0.1
"""A pair finishing this much later than its arm alone could (`held_up`) tries its goal's options."""


def time_through(goal: TaskGoal, limits: JointLimits, dwell_s: float, q_from: np.ndarray,
                 timing=joint_min_duration, inner: float | None = None) -> tuple[float, np.ndarray]:
    """Time from the nearest row of q_from (m, n) through the goal's chain, dwells included,
    each move timed by `timing` (default: the quickest any motion can be), and the
    configuration it ends in.

    Args:
        inner: the chain's own time (`chain_time`), when the caller keeps it."""
    confs, _ = goal.chain()
    if inner is None:
        inner = chain_time(goal, limits, dwell_s, timing)
    return float(np.min(timing(confs[0][None] - q_from, limits))) + inner, confs[-1]


def chain_time(goal: TaskGoal, limits: JointLimits, dwell_s: float, timing=joint_min_duration) -> float:
    """The time of the goal's chain itself, from its first configuration, dwells included."""
    return goal.duration(dwell_s, lambda k, a, b: float(timing(b - a, limits)))


def set_off(plan: Plan, arm: int) -> tuple[float, np.ndarray]:
    """When and where arm `arm` may set off for its next task: where its escape begins (the
    escape is dropped then), or at rest at time 0."""
    e = plan.escape_from[arm]
    if e is None:
        return 0.0, plan.scene.arms[arm].rest
    return e, plan.trajectories[arm].at(e)


def plan_pair(plan: Plan, checker: CollisionChecker, task: Task, goal: TaskGoal, arm: int, *,
              rng: Callable[[], np.random.Generator], t_min: float, paths: StaticPaths | None,
              settings: PlannerSettings, serial: bool) -> TaskOutcome:
    """`plan_task` for (task, arm), to the goal that finishes first: `goal`, and when the
    other arms hold that one up, each of its options too.

    Args:
        rng: a fresh copy of the pair's random stream per call (each planning try starts
            from the same stream, so the result depends on the pair, not on the tries).
        serial: the sequence's serial rule (`Problem.serial`); without it a pair that puts
            an object down is checked against the arms still at work.
    """
    if goal.stroke is not None:
        goal = sooner_end(goal, plan, arm, task.dwell_s)
    out = _to_goal(plan, checker, task, goal, arm, rng, t_min, paths, settings, serial)
    if not goal.options:
        return out
    start, q = set_off(plan, arm)
    limits = plan.scene.arms[arm].limits
    if held_up(goal, limits, task.dwell_s, start, q, t_min, out.record.finish_s):
        best = out.record.finish_s
        for option in goal.options:
            # the arm's other tasks were solved near the first goal's branch: an option is
            # worth it only if it is sooner by more than the way back to that branch
            back = float(joint_min_duration(goal.chain()[0][-1] - option.chain()[0][-1], limits))
            if max(t_min, start + time_through(option, limits, task.dwell_s, q[None])[0]) + back >= best:
                continue  # not even its quickest motions would be
            other = _to_goal(plan, checker, task, option, arm, rng, t_min, paths, settings, serial)
            if other.record.finish_s + back < best - 1e-9:
                out, best = other, other.record.finish_s + back
    return out


def sooner_end(goal: TaskGoal, plan: Plan, arm: int, dwell_s: float) -> TaskGoal:
    """A stroke's goal, or the same stroke from its other end (`TaskGoal.turned`, one of its
    options) when the arm, from where it sets off, can be through that one sooner (its
    quickest motions; the drawing takes as long either way): the pen starts at the nearer
    end. The goal not taken becomes an option."""
    turned = next((o for o in goal.options if o.turns(goal)), None)
    if turned is None:
        return goal
    _, q = set_off(plan, arm)
    limits = plan.scene.arms[arm].limits
    if time_through(turned, limits, dwell_s, q[None])[0] < time_through(goal, limits, dwell_s, q[None])[0] - 1e-9:
        rest = tuple(o for o in goal.options if o is not turned)
        return replace(turned, options=rest + (replace(goal, options=()),))
    return goal


def _to_goal(plan, checker, task, goal, arm, rng, t_min, paths, settings, serial) -> TaskOutcome:
    def planned(finish_after: float):
        return plan_task(plan, checker, task, goal, arm, rng=rng(), t_min=finish_after, paths=paths,
                         settings=settings, defer_escape=True)

    out = planned(t_min)
    if serial or task.object is None or out.record.finish_s >= plan.makespan:
        return out
    if others_clear(checker, out.plan, arm, out.record.finish_s, settings.final_resolution_m):
        return out
    return planned(max(t_min, plan.makespan))


def held_up(goal: TaskGoal, limits: JointLimits, dwell_s: float, start: float, q: np.ndarray, t_min: float,
            finish: float) -> bool:
    """Whether the pair finished later than its arm alone, setting off at `start` from q and
    moving as its direct motions do (`timing.min_duration`), would (and than `t_min`), by
    more than `HELD_UP_S` and a quarter of that time: the other arms were in the way."""
    alone = time_through(goal, limits, dwell_s, q[None], timing=min_duration)[0]
    return finish > max(t_min, start + alone) + HELD_UP_S + 0.25 * alone


def others_clear(checker: CollisionChecker, plan: Plan, arm: int, t_place: float, resolution_m: float,
                 step_s: float = 0.01) -> bool:
    """Whether every other arm, from `t_place` on, keeps clear of the objects where `plan`
    has them (the one just put down included), sampled every `step_s` and on the way
    between samples, up to where it holds still for good."""
    for b, tr in enumerate(plan.trajectories):
        if b == arm:
            continue
        # after its last knot an arm holds that configuration for good: checked once
        times = np.append(np.arange(t_place, tr.end_time, step_s), max(tr.end_time, t_place))
        world = PlanWorld(checker, plan, b, resolution_m=resolution_m)
        if not world.samples_free(times, tr.at(times)).all():
            return False
    return True
