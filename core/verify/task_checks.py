"""The verifier's task checks: every task done once, at its poses, at rest and for its dwell,
in the order of its events; objects that neither jump when grasped or released nor end
away from their goals."""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from core.model.polyline import drawn_along
from core.model.tasks import PEN_TILT_TOL_RAD, STROKE_TOL_M
from core.verify.report import Violation

Positions = Callable[[np.ndarray], tuple[np.ndarray, ...]]
"""times (T,) -> per arm (T, n_r) joint positions."""
REST_SPEED_TOL = 1e-3
"""|joint velocity| [rad/s] up to which an arm counts as at rest at a task pose."""


def check_tasks(plan, tasks, out, pos_tol, ang_tol, positions: Positions, at_rest: bool):
    scene = plan.scene
    by_name = {t.name: t for t in tasks}
    done: dict[str, int] = {}
    for rec in plan.tasks:
        done[rec.task] = done.get(rec.task, 0) + 1
        task = by_name.get(rec.task)
        if task is None:
            out.append(Violation("task", rec.finish_s, f"the plan does a task '{rec.task}' that is not in the problem"))
            continue
        r = scene.arm_index(rec.robot)
        arm = scene.arms[r]
        kinds = [k for k, _ in rec.events]
        want = list(task.events)
        who = (rec.robot,)
        if kinds != want:
            out.append(Violation("task", rec.finish_s, f"{task.name}: events {kinds}, expected {want}", who))
            continue
        alts = task.targets()
        ev_t = np.array([t for _, t in rec.events])
        tcp = arm.tcp_pose(positions(ev_t)[r])
        if not any(all(_pose_ok(T, tgt, pos_tol, ang_tol) for T, tgt in zip(tcp, alt)) for alt in alts):
            out.append(Violation("task", rec.events[0][1], f"{task.name}: {rec.robot}'s tool does not reach the task "
                                 f"pose(s) within {pos_tol * 1000:.1f} mm / {np.degrees(ang_tol):.1f} deg", who))
        else:
            _held(arm, r, task, rec, positions, tcp, pos_tol, out, at_rest)
            if task.kind == "stroke":
                _drawn(arm, r, task, rec, positions, tcp, out)
        if rec.finish_s < rec.events[-1][1] - 1e-9:
            out.append(Violation("task", rec.finish_s, f"{task.name}: finishes before its last event", who))
        if task.object is not None:
            _object_ok(plan, task, rec, r, out, pos_tol, positions)
    for t in tasks:
        if done.get(t.name, 0) == 0:
            out.append(Violation("task", None, f"{t.name} is not done by any robot"))
        elif done[t.name] > 1:
            out.append(Violation("task", None, f"{t.name} is done {done[t.name]} times"))


def _held(arm, r, task, rec, positions, tcp, pos_tol, out, at_rest: bool) -> None:
    """The tool stays at each task pose for the task's dwell, and (`at_rest`) arrives there
    at rest: a pen moving over the paper draws a line, not a dot, and a gripper closes on a
    still object. Every lower bound of the search relies on this."""
    for (kind, t_e), T in zip(rec.events, tcp):
        ts = t_e + np.linspace(0.0, float(task.dwell_s), max(2, int(task.dwell_s / 0.005) + 1))
        drift = np.linalg.norm(arm.tcp_pose(positions(ts)[r])[:, :3, 3] - T[:3, 3], axis=1).max()
        if drift > pos_tol:
            out.append(Violation("task", t_e, f"{task.name}: {rec.robot}'s tool leaves the {kind} pose during the "
                                 f"{task.dwell_s:g} s dwell ({drift * 1000:.1f} mm)", (rec.robot,)))
        if at_rest:
            d = 1e-4
            v = (positions(np.array([t_e + d]))[r] - positions(np.array([t_e - d]))[r])[0] / (2 * d)
            if np.abs(v).max() > REST_SPEED_TOL:
                out.append(Violation("task", t_e, f"{task.name}: {rec.robot} is not at rest at the {kind} pose "
                                     f"(joint speed {np.abs(v).max():.3g} rad/s)", (rec.robot,)))


def _drawn(arm, r, task, rec, positions, tcp, out, step_s: float = 0.002) -> None:
    """A stroke is drawn whole, once, on its line: from touch-down to lift the pen tip stays
    within `STROKE_TOL_M` of the line (between samples too: less what the tip can move in
    half a step), the pen within `PEN_TILT_TOL_RAD` of perpendicular, and its place along
    the line runs from one end to the other without going back or skipping."""
    who = (rec.robot,)
    t0, t1 = rec.events[0][1] + task.dwell_s, rec.events[1][1]
    length = task.length_m
    ts = np.linspace(t0, t1, max(2, int(np.ceil((t1 - t0) / step_s)) + 1))
    T = arm.tcp_pose(positions(ts)[r])
    tip = T[:, :3, 3]
    _, dist, along = drawn_along(tip, task.directions())
    moved = np.linalg.norm(np.diff(tip, axis=0), axis=1)
    slack = float(moved.max(initial=0.0)) / 2  # the farthest a point between two samples can be from both
    k = int(np.argmax(dist))
    if dist[k] + slack > STROKE_TOL_M:
        out.append(Violation("stroke", float(ts[k]), f"{task.name}: {rec.robot}'s pen tip is {dist[k] * 1000:.2f} mm "
                             f"off the line (at most {STROKE_TOL_M * 1000:.1f} mm, {slack * 1000:.2f} mm of it "
                             f"between samples)", who))
    tilt = np.arccos(np.clip(-T[:, 2, 2], -1.0, 1.0))
    k = int(np.argmax(tilt))
    if tilt[k] > PEN_TILT_TOL_RAD:
        out.append(Violation("stroke", float(ts[k]), f"{task.name}: {rec.robot}'s pen tilts "
                             f"{np.degrees(tilt[k]):.2f} deg from perpendicular while drawing (at most "
                             f"{np.degrees(PEN_TILT_TOL_RAD):.2f} deg)", who))
    back = np.maximum.accumulate(along) - along
    gap = np.diff(along).max(initial=0.0)
    if along[0] > STROKE_TOL_M or along[-1] < length - STROKE_TOL_M or gap > 2 * STROKE_TOL_M + slack:
        out.append(Violation("stroke", float(t1), f"{task.name}: drawn only from {along[0] * 1000:.1f} to "
                             f"{along[-1] * 1000:.1f} mm of its {length * 1000:.1f} mm"
                             + (f", skipping {gap * 1000:.1f} mm" if gap > 2 * STROKE_TOL_M + slack else ""), who))
    elif back.max() > STROKE_TOL_M:
        k = int(np.argmax(back))
        out.append(Violation("stroke", float(ts[k]), f"{task.name}: the pen goes back {back[k] * 1000:.1f} mm along "
                             "the line", who))


def _pose_ok(T, target, pos_tol, ang_tol) -> bool:
    if np.linalg.norm(T[:3, 3] - target.position) > pos_tol:
        return False
    if target.free_yaw:
        c = float(np.clip(T[:3, 2] @ target.rotation[:, 2], -1, 1))
        return np.arccos(c) <= ang_tol
    R = target.rotation.T @ T[:3, :3]
    c = float(np.clip((np.trace(R) - 1) / 2, -1, 1))
    return np.arccos(c) <= ang_tol


def _object_ok(plan, task, rec, r, out, pos_tol, positions: Positions):
    m = plan.scene.object_index(task.object)
    track = plan.objects[m]
    t_place = next((t for k, t in rec.events if k == "place"), rec.finish_s)
    carries = [c for c in track.carries if c.arm == r and t_place - 1e-6 <= c.t_place <= rec.finish_s + 1e-6]
    if len(carries) != 1:
        out.append(
            Violation("object", rec.finish_s, f"{task.name}: {task.object} is not carried by {rec.robot}", (rec.robot,))
        )
        return
    c = carries[0]
    arm = plan.scene.arms[r]
    before = track.resting_pose_at(c.t_pick - 1e-9)
    grasped = arm.tcp_pose(positions(np.array([c.t_pick]))[r][0]) @ c.grasp_in_tcp
    released = arm.tcp_pose(positions(np.array([c.t_place]))[r][0]) @ c.grasp_in_tcp
    if np.linalg.norm(grasped[:3, 3] - before[:3, 3]) > pos_tol:
        out.append(Violation("object", c.t_pick, f"{task.object} jumps when {rec.robot} grasps it", (rec.robot,)))
    if np.linalg.norm(released[:3, 3] - c.place_pose[:3, 3]) > pos_tol:
        out.append(Violation("object", c.t_place, f"{task.object} jumps when {rec.robot} releases it", (rec.robot,)))
    if np.linalg.norm(c.place_pose[:3, 3] - task.goal[:3, 3]) > pos_tol:
        out.append(
            Violation(
                "object",
                c.t_place,
                f"{task.object} ends {np.linalg.norm(c.place_pose[:3, 3] - task.goal[:3, 3]) * 1000:.1f} "
                f"mm from its goal",
            )
        )
