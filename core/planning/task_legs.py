"""The legs of a task: to each task pose through its approach pose, straight down and back
up, each with the designed contacts it has in force (`core.model.contacts`); and the walk
along them that turns planned legs into the arm's trajectory, events and contact spans."""
from __future__ import annotations

import numpy as np

from core.collision.checker import CollisionChecker, Exempt
from core.model.contacts import ContactSpan, supports_of, surfaces_under_all
from core.model.plan import Plan
from core.model.timing import rest_to_rest
from core.model.trajectory import Trajectory
from core.model.transforms import invert
from core.planning.ik import TaskGoal
from core.planning.pair_context import (
    MotionFailed,
    PairContext,
    Segment,
    carries_of,
)


def task_legs(checker: CollisionChecker, task, goal: TaskGoal, arm: int, plan: Plan):
    """The legs of a task: to each task pose (through its approach pose, when it has one),
    with the designed contacts each leg has in force; the object moved and the grasp."""
    a = checker.scene.arms[arm]
    if task.object is not None:
        q_pick, q_place = goal.configurations
        grasp = invert(a.tcp_pose(q_pick)) @ task.start
        obj = checker.scene.object_index(task.object)
        if not goal.approaches:
            return ([Segment(q_pick, task.dwell_s, "pick", False), Segment(q_place, task.dwell_s, "place", True)],
                    obj, grasp)
        hand = checker.exempt_pairs(arm=arm, links=a.touch_links, target=("object", obj))
        resting = [None if m == obj else p for m, p in enumerate(_resting_poses(plan))]
        lift = hand | _support(checker, obj, task.start, resting)
        lower = hand | _support(checker, obj, task.goal, resting)
        pre_pick, pre_place = goal.approaches
        return ([Segment(pre_pick, 0.0, "approach", False),
                 Segment(q_pick, task.dwell_s, "pick", False, True, hand),
                 Segment(pre_pick, 0.0, "retreat", True, True, lift),
                 Segment(pre_place, 0.0, "approach", True),
                 Segment(q_place, task.dwell_s, "place", True, True, lower),
                 Segment(pre_place, 0.0, "retreat", False, True, hand)], obj, grasp)
    q = goal.configurations[0]
    pen = frozenset().union(*[checker.exempt_pairs(arm=arm, links=a.touch_links, target=("static", k))
                              for k in surfaces_under_all(checker.scene, task.paper_points())])
    if goal.stroke is not None:  # down at one end, along the line, up at the other
        q_end = goal.configurations[-1]
        draw = Segment(q_end, task.dwell_s, "lift", False, True, pen, goal.stroke.motion)
        if not goal.approaches:
            return [Segment(q, task.dwell_s, "touch", False), draw], None, None
        pre, post = goal.approaches[0], goal.approaches[-1]
        return ([Segment(pre, 0.0, "approach", False), Segment(q, task.dwell_s, "touch", False, True, pen), draw,
                 Segment(post, 0.0, "retreat", False, True, pen)], None, None)
    if not goal.approaches:
        return [Segment(q, task.dwell_s, "touch", False)], None, None
    pre = goal.approaches[0]
    return ([Segment(pre, 0.0, "approach", False), Segment(q, task.dwell_s, "touch", False, True, pen),
             Segment(pre, 0.0, "retreat", False, True, pen)], None, None)


def _support(checker: CollisionChecker, obj: int, pose: np.ndarray, resting) -> Exempt:
    """The pairs of object `obj` resting at `pose` and what it rests on there."""
    return frozenset().union(*[checker.exempt_pairs(obj=obj, target=t)
                               for t in supports_of(checker.scene, obj, pose, resting)])


def _resting_poses(plan: Plan) -> list[np.ndarray]:
    """Per object, where it rests once the plan so far is done."""
    return [track.resting_pose_at(np.inf) for track in plan.objects]


def walk_legs(ctx: PairContext, work: Plan, traj, t_cur: float, q_cur: np.ndarray, leg):
    """The one segment loop: each task segment, then the escape to rest (`seg` None).

    `leg(k, seg, work, t_cur, q_cur)` returns the waypoint times and configurations of leg k
    (stopping at each), or its trajectory (`Trajectory`, passing some waypoints without
    stopping); this loop adds the dwells, records the events and the designed-contact
    spans, chains the moves and, once the object is released, hands it over. A `MotionFailed`
    from leg k is tagged with k. Returns the whole trajectory, the finish time, the events,
    the spans and the carries.
    """
    a, segs = ctx.a, ctx.segs
    events, spans, t_pick, carries, finish, down = [], [], None, {}, t_cur, None
    for k, seg in enumerate(list(segs) + [None]):
        try:
            found = leg(k, seg, work, t_cur, q_cur)
        except MotionFailed as exc:
            raise MotionFailed(exc.reason, k) from None
        piece = found if isinstance(found, Trajectory) else rest_to_rest(*found, a.limits)
        if seg is not None and seg.event:
            events.append((seg.kind, piece.end_time))
            if seg.straight and down is None:  # the way down: the pose's designed contacts begin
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
            carries = carries_of(a, ctx.arm, ctx.obj, ctx.grasp, t_pick, t_cur, segs)
            work = work.with_arm(ctx.arm, traj, carries=carries)
        if seg.kind == "retreat" and down is not None:  # back up: they end
            spans.append(ContactSpan(down[0], down[1], t_cur))
            down = None
        if k == len(segs) - 1:
            finish = t_cur
    return traj, finish, events, tuple(spans), carries
