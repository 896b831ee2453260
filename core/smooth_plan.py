"""Smooth a whole plan, arm by arm, and keep only what the independent verifier accepts.

The smoothing QP itself is `core.motion.smoothing`; this is the accept/reject loop around
it, above both the motion layer and the verifier: a smoothed trajectory that makes the plan
fail verification goes back to the planned one, the robots the violations name first.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from core.collision.checker import CollisionChecker
from core.collision.worlds import PlanWorld
from core.model.budget import Deadline
from core.model.plan import Plan
from core.model.tasks import Task
from core.motion.smoothing import SmoothingSettings, smooth_trajectory
from core.verify.verifier import DEFAULT_RESOLUTION_S, VerificationReport, verify


@dataclass(frozen=True)
class SmoothingReport:
    smoothed: tuple[str, ...]
    """Robots whose smoothed trajectory is in the returned plan."""
    kept: tuple[tuple[str, str], ...]
    """(robot, why) for robots that keep the planned trajectory."""
    partial: tuple[tuple[str, str], ...] = ()
    """(robot, what) for smoothed robots with some stretches still as planned."""
    verification: VerificationReport | None = None
    """The verifier's report on the returned plan; None when nothing changed (the plan is
    the one given, whose report the caller has)."""

    def message(self) -> str:
        lines = [f"smoothed: {', '.join(self.smoothed) or 'none'}"]
        lines += [f"  {r}: {why}" for r, why in self.partial]
        lines += [f"kept as planned: {r} ({why})" for r, why in self.kept]
        return "\n".join(lines)


def smooth_plan(plan: Plan, tasks: Sequence[Task], settings: SmoothingSettings = SmoothingSettings(), *,
                checker: CollisionChecker | None = None, resolution_s: float = DEFAULT_RESOLUTION_S,
                deadline: Deadline = Deadline(), clearance_m: float = 0.0) -> tuple[Plan, SmoothingReport]:
    """Smooth every arm's trajectory, one arm at a time against the others as they are by
    then; keep a smoothed one only if the whole plan still passes the independent verifier
    (robots named in a violation go back to their shortcut trajectories, one at a time).

    Args:
        checker: the planner's collision checker for the same scene; with it, the tube is
            narrowed where a smoothed arm would touch something (far fewer rejections).
        deadline: after it no more stretches are smoothed.
        clearance_m: the clearance the verifier checks the smoothed plan for.
    """
    scene = plan.scene
    trajs = list(plan.trajectories)
    kept: list[tuple[str, str]] = []
    partial: list[tuple[str, str]] = []
    for r, arm in enumerate(scene.arms):
        name = arm.name
        anchors = [t for rec in plan.tasks if rec.robot == name for t in [rec.start_s, rec.finish_s]
                   + [e for _, e in rec.events]]
        anchors += [t for rec in plan.tasks if rec.robot == name for _, e in rec.events
                    for t in [e + _dwell(tasks, rec.task)]]
        # a designed contact's span is the tool going straight down its axis and back: kept as planned
        anchors += [t for rec in plan.tasks if rec.robot == name for c in rec.contacts for t in (c.t0, c.t1)]
        for track in plan.objects:
            anchors += [t for c in track.carries if c.arm == r for t in (c.t_pick, c.t_place)]
        limits = arm.limits if settings.limits is None else settings.limits
        collides = None
        if checker is not None:
            world = PlanWorld(checker, replace(plan, trajectories=tuple(trajs)), r, resolution_m=0.004)
            collides = _collides(world, plan, r)
        frozen = [(c.t0, c.t1) for rec in plan.tasks if rec.robot == name for c in rec.contacts]
        sm, why = smooth_trajectory(plan.trajectories[r], anchors, limits, arm.model.lower, arm.model.upper, settings,
                                    collides, deadline, frozen)
        if sm is None:
            kept.append((name, why))
        else:
            trajs[r] = sm
            if why:
                partial.append((name, why))
    candidate = replace(plan, trajectories=tuple(trajs))
    rep = None
    while any(trajs[r] is not plan.trajectories[r] for r in range(len(trajs))):
        rep = verify(candidate, tasks, resolution_s=resolution_s, clearance_m=clearance_m)
        if rep.ok:
            break
        blamed = [r for r, a in enumerate(scene.arms) if candidate.trajectories[r] is not plan.trajectories[r]
                  and any(a.name in v.robots for v in rep.violations)]
        if not blamed:
            blamed = [r for r in range(len(scene.arms)) if candidate.trajectories[r] is not plan.trajectories[r]]
        if not blamed:
            break
        r = blamed[0]
        trajs[r] = plan.trajectories[r]
        kept.append((scene.arms[r].name, f"smoothed trajectory failed verification: {rep.violations[0]}"))
        candidate = replace(plan, trajectories=tuple(trajs))
    smoothed = tuple(a.name for r, a in enumerate(scene.arms) if trajs[r] is not plan.trajectories[r])
    partial = [p for p in partial if p[0] in smoothed]
    if rep is None:
        candidate = plan  # nothing changed: the very plan given
    return candidate, SmoothingReport(smoothed, tuple(kept), tuple(partial), rep)


def _collides(world: PlanWorld, plan: Plan, r: int):
    """Collision flags of arm r's candidate positions at given times, carried objects included."""
    carries = [(m, c) for m, tr in enumerate(plan.objects) for c in tr.carries if c.arm == r]

    def check(t: np.ndarray, q: np.ndarray) -> np.ndarray:
        hit = np.zeros(len(t), bool)
        held = np.full(len(t), -1)
        for k, (_m, c) in enumerate(carries):
            held[(t >= c.t_pick) & (t < c.t_place)] = k
        for k in np.unique(held):
            sel = held == k
            w = (
                world
                if k < 0
                else PlanWorld(
                    world.checker,
                    world.plan,
                    r,
                    carry=(carries[k][0], carries[k][1].grasp_in_tcp),
                    resolution_m=world.resolution_m,
                )
            )
            idx = np.flatnonzero(sel)
            # consecutive samples as short straight motions, so nothing between them is skipped
            hit[idx] = ~w.samples_free(t[idx], q[idx])
        return hit

    return check


def _dwell(tasks, name) -> float:
    for t in tasks:
        if t.name == name:
            return float(t.dwell_s)
    return 0.0
