"""Independent verification of a multi-arm plan.

Shares nothing with the planner's collision code beyond the URDF model and its FK: the plan
is sampled on a fine time grid (plus every knot and event), each shape gets its own
bounding sphere as a pre-filter, and every remaining pair goes to python-fcl. It reports
every collision (which robots, links or objects, and when), every joint-position or
velocity limit violation, and every task that was not done or whose pose was not reached.

The world rules it checks are the project's: links of one arm never checked against each
other when the model disables the pair (adjacent, welded, SRDF); links welded to the table
are not checked against the static scene; a resting object counts 1 mm smaller per side
(so it may sit on its support); a held object moves with its holder's TCP and may touch
that holder's hand and fingers.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Sequence

import fcl
import numpy as np

from .plan import Plan
from .tasks import PickPlace, Stipple, Task

RESTING_SHRINK_M = 1e-3
DEFAULT_RESOLUTION_S = 0.005
DEFAULT_MAX_STEP_M = 0.005


@dataclass(frozen=True)
class Violation:
    kind: str
    """'collision' | 'joint-limit' | 'velocity-limit' | 'task' | 'object'."""
    time_s: float | None
    what: str

    def __str__(self) -> str:
        at = f" at t={self.time_s:.3f} s" if self.time_s is not None else ""
        return f"{self.kind}{at}: {self.what}"


@dataclass(frozen=True)
class VerificationReport:
    violations: tuple[Violation, ...]
    samples: int
    resolution_s: float
    seconds: float

    @property
    def ok(self) -> bool:
        return not self.violations

    def summary(self, limit: int = 10) -> str:
        if self.ok:
            return f"verified: no violation in {self.samples} samples at {self.resolution_s * 1000:.1f} ms"
        lines = [f"{len(self.violations)} violation(s):"] + [f"  {v}" for v in self.violations[:limit]]
        if len(self.violations) > limit:
            lines.append(f"  ... and {len(self.violations) - limit} more")
        return "\n".join(lines)


@dataclass
class _Shape:
    owner: str  # 'robot' | 'static' | 'object'
    index: int
    link: int
    name: str
    obj: fcl.CollisionObject
    local: np.ndarray  # (4, 4) in link frame / object frame / world
    radius: float  # bounding sphere about the local origin's position


def verify(plan: Plan, tasks: Sequence[Task], *, resolution_s: float = DEFAULT_RESOLUTION_S,
           max_step_m: float = DEFAULT_MAX_STEP_M, position_tol_m: float = 1e-3, angle_tol_rad: float = 1e-2,
           max_per_pair: int = 1) -> VerificationReport:
    """Check `plan` against the scene and the task list.

    Args:
        resolution_s: time step of the sampling grid [s].
        max_step_m: where arms move fast, extra samples keep every point of every arm within
            this distance of its position at the previous sample [m].
        max_per_pair: collisions reported per pair of names (the first ones in time).
    """
    clock = time.perf_counter()
    out: list[Violation] = []
    end = plan.end_time
    grid = np.arange(0.0, end + resolution_s, resolution_s)
    knots = np.concatenate([tr.times for tr in plan.trajectories] + [np.array([end])])
    events = np.array([t for rec in plan.tasks for _, t in rec.events] + [rec.finish_s for rec in plan.tasks])
    times = np.unique(np.concatenate([grid, knots, events]))
    times = times[(times >= 0) & (times <= end + 1e-12)]
    times = _refine(plan, times, max_step_m)
    q = plan.configurations_at(times)
    _limits(plan, q, times, out)
    _collisions(plan, q, times, out, max_per_pair)
    _tasks(plan, tasks, out, position_tol_m, angle_tol_rad)
    return VerificationReport(tuple(out), len(times), resolution_s, time.perf_counter() - clock)


def _refine(plan, times, max_step_m):
    """Extra samples where any arm's geometry moves more than `max_step_m` between two
    samples (measured with FK: link origin shift plus link radius times rotation angle)."""
    q = plan.configurations_at(times)
    step = np.zeros(len(times) - 1)
    for r, arm in enumerate(plan.scene.arms):
        radii = arm.model.link_radii.copy()
        for m, track in enumerate(plan.objects):  # a carried object moves with the TCP link
            for c in track.carries:
                if c.arm == r:
                    reach = np.linalg.norm(c.grasp_in_tcp[:3, 3]) + np.linalg.norm(plan.scene.objects[m].size) / 2
                    radii[arm.tcp_link] = max(radii[arm.tcp_link], reach)
        P = arm.fk(q[r])
        shift = np.linalg.norm(np.diff(P[:, :, :3, 3], axis=0), axis=2)
        cos = (np.einsum("tlij,tlij->tl", P[:-1, :, :3, :3], P[1:, :, :3, :3]) - 1.0) / 2.0
        step = np.maximum(step, (shift + radii * np.arccos(np.clip(cos, -1, 1))).max(axis=1))
    n = np.maximum(1, np.ceil(step / max_step_m)).astype(int)
    extra = [times[k] + (times[k + 1] - times[k]) * np.arange(1, n[k]) / n[k] for k in np.flatnonzero(n > 1)]
    return np.unique(np.concatenate([times] + extra)) if extra else times


# ---------------------------------------------------------------------- limits
def _limits(plan, q, times, out):
    for r, (arm, tr) in enumerate(zip(plan.scene.arms, plan.trajectories)):
        m = arm.model
        lo_bad = q[r] < m.lower - 1e-9
        hi_bad = q[r] > m.upper + 1e-9
        for j in range(m.dof):
            bad = lo_bad[:, j] | hi_bad[:, j]
            if bad.any():
                k = int(np.argmax(bad))
                out.append(Violation("joint-limit", float(times[k]),
                                     f"{arm.name}/{m.joint_names[j]} at {q[r][k, j]:.4f} outside "
                                     f"[{m.lower[j]:.4f}, {m.upper[j]:.4f}]"))
        vmax = arm.velocity_limits * (1 + 1e-6) + 1e-9
        if len(tr.times) > 1:
            v, t_at = tr.interval_speeds(), tr.times[:-1]
            bad = v > vmax
            for j in np.flatnonzero(bad.any(axis=0)):
                k = int(np.argmax(bad[:, j]))
                out.append(Violation("velocity-limit", float(t_at[k]),
                                     f"{arm.name}/{m.joint_names[j]} at {v[k, j]:.3f} rad/s, limit "
                                     f"{arm.velocity_limits[j]:.3f} rad/s"))


# ---------------------------------------------------------------------- collisions
def _fcl_geometry(kind, size, vertices, faces):
    if kind == "box":
        return fcl.Box(*size)
    if kind == "cylinder":
        return fcl.Cylinder(size[0], size[1])
    if kind == "sphere":
        return fcl.Sphere(size[0])
    verts = np.asarray(vertices, float)
    tris = np.asarray(faces, np.int64)
    flat = np.concatenate([np.full((len(tris), 1), 3), tris], axis=1).ravel()
    return fcl.Convex(verts, len(tris), flat)


def _radius(kind, size, vertices) -> float:
    if kind == "box":
        return float(np.linalg.norm(size) / 2)
    if kind == "cylinder":
        return float(np.hypot(size[0], size[1] / 2))
    if kind == "sphere":
        return float(size[0])
    return float(np.linalg.norm(vertices, axis=1).max())


def _shapes(scene) -> list[_Shape]:
    shapes = []
    for r, arm in enumerate(scene.arms):
        for s in arm.model.shapes:
            shapes.append(_Shape("robot", r, s.link, f"{arm.name}:{arm.model.link_names[s.link]}",
                                 fcl.CollisionObject(_fcl_geometry(s.kind, s.size, s.vertices, s.faces)),
                                 s.origin, _radius(s.kind, s.size, s.vertices) + 1e-4))
    for k, b in enumerate(scene.obstacles):
        shapes.append(_Shape("static", k, -1, b.name, fcl.CollisionObject(fcl.Box(*b.size)), b.pose,
                             float(np.linalg.norm(b.size) / 2)))
    for m, o in enumerate(scene.objects):
        size = np.maximum(np.asarray(o.size, float) - 2 * RESTING_SHRINK_M, 1e-4)
        shapes.append(_Shape("object", m, -1, o.name, fcl.CollisionObject(fcl.Box(*size)), np.eye(4),
                             float(np.linalg.norm(size) / 2)))
    return shapes


def _pairs(scene, shapes):
    """Candidate shape pairs under the project's world rules."""
    moving = [a.model.moving_links() for a in scene.arms]
    pairs = []
    for i, a in enumerate(shapes):
        for j in range(i + 1, len(shapes)):
            b = shapes[j]
            if a.owner == "robot" and b.owner == "robot":
                if a.index == b.index:
                    pair = (min(a.link, b.link), max(a.link, b.link))
                    if a.link == b.link or pair in scene.arms[a.index].model.disabled_pairs:
                        continue
                elif not moving[a.index][a.link] and not moving[b.index][b.link]:
                    continue
            elif a.owner == "robot" and b.owner == "static":
                if not moving[a.index][a.link]:
                    continue
            elif a.owner == "static" and b.owner == "static":
                continue
            pairs.append((i, j))
    return pairs


def _collisions(plan, q, times, out, max_per_pair):
    scene = plan.scene
    shapes = _shapes(scene)
    pairs = _pairs(scene, shapes)
    T = len(times)
    S = len(shapes)
    poses = np.empty((T, S, 4, 4))
    link_poses = [a.fk(q[r]) for r, a in enumerate(scene.arms)]
    obj_pose, holder = _object_states(plan, times, link_poses)
    for s, sh in enumerate(shapes):
        if sh.owner == "robot":
            poses[:, s] = link_poses[sh.index][:, sh.link] @ sh.local
        elif sh.owner == "static":
            poses[:, s] = sh.local
        else:
            poses[:, s] = obj_pose[:, sh.index]
    centre = poses[:, :, :3, 3]
    rad = np.array([sh.radius for sh in shapes])
    touch = [set(a.touch_links) for a in scene.arms]
    reported: dict[tuple[str, str], int] = {}
    req = fcl.CollisionRequest()
    for i, j in pairs:
        a, b = shapes[i], shapes[j]
        near = np.linalg.norm(centre[:, i] - centre[:, j], axis=1) <= rad[i] + rad[j]
        if not near.any():
            continue
        idx = np.flatnonzero(near)
        if a.owner == "robot" and b.owner == "object":  # the holder's hand may touch what it holds
            h = holder[idx, b.index]
            idx = idx[~((h == a.index) & (a.link in touch[a.index]))]
        for t in idx.tolist():
            key = (a.name, b.name)
            if reported.get(key, 0) >= max_per_pair:
                break
            a.obj.setTransform(fcl.Transform(poses[t, i, :3, :3], poses[t, i, :3, 3]))
            b.obj.setTransform(fcl.Transform(poses[t, j, :3, :3], poses[t, j, :3, 3]))
            if fcl.collide(a.obj, b.obj, req, fcl.CollisionResult()) > 0:
                reported[key] = reported.get(key, 0) + 1
                out.append(Violation("collision", float(times[t]), f"{_kind(a, b)}: {a.name} and {b.name}"))
    out.sort(key=lambda v: (v.kind != "collision", v.time_s if v.time_s is not None else 0.0))


def _object_states(plan, times, link_poses):
    """(T, M, 4, 4) object poses and (T, M) holders, straight from the object tracks."""
    M = len(plan.objects)
    poses = np.empty((len(times), M, 4, 4))
    holder = np.full((len(times), M), -1, np.int64)
    for m, track in enumerate(plan.objects):
        poses[:, m] = track.initial_pose
        for c in sorted(track.carries, key=lambda c: c.t_pick):
            held = (times >= c.t_pick) & (times < c.t_place)
            tcp = link_poses[c.arm][held, plan.scene.arms[c.arm].tcp_link]
            poses[held, m] = tcp @ c.grasp_in_tcp
            holder[held, m] = c.arm
            poses[times >= c.t_place, m] = c.place_pose
    return poses, holder


def _kind(a, b) -> str:
    kinds = {a.owner, b.owner}
    if kinds == {"robot"}:
        return "self" if a.index == b.index else "robot-robot"
    if kinds == {"robot", "static"}:
        return "robot-environment"
    if kinds == {"robot", "object"}:
        return "robot-object"
    if kinds == {"object", "static"}:
        return "object-environment"
    return "object-object"


# ---------------------------------------------------------------------- tasks
def _tasks(plan, tasks, out, pos_tol, ang_tol):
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
        want = ["touch"] if isinstance(task, Stipple) else ["pick", "place"]
        if kinds != want:
            out.append(Violation("task", rec.finish_s, f"{task.name}: events {kinds}, expected {want}"))
            continue
        alts = task.targets()
        tcp = [arm.tcp_pose(plan.trajectories[r].at(t)) for _, t in rec.events]
        if not any(all(_pose_ok(T, tgt, pos_tol, ang_tol) for T, tgt in zip(tcp, alt)) for alt in alts):
            out.append(Violation("task", rec.events[0][1], f"{task.name}: {rec.robot}'s tool does not reach the task "
                                 f"pose(s) within {pos_tol * 1000:.1f} mm / {np.degrees(ang_tol):.1f} deg"))
        if rec.finish_s < rec.events[-1][1] - 1e-9:
            out.append(Violation("task", rec.finish_s, f"{task.name}: finishes before its last event"))
        if isinstance(task, PickPlace):
            _object_ok(plan, task, rec, r, out, pos_tol)
    for t in tasks:
        if done.get(t.name, 0) == 0:
            out.append(Violation("task", None, f"{t.name} is not done by any robot"))
        elif done[t.name] > 1:
            out.append(Violation("task", None, f"{t.name} is done {done[t.name]} times"))


def _pose_ok(T, target, pos_tol, ang_tol) -> bool:
    if np.linalg.norm(T[:3, 3] - target.position) > pos_tol:
        return False
    if target.free_yaw:
        c = float(np.clip(T[:3, 2] @ target.rotation[:, 2], -1, 1))
        return np.arccos(c) <= ang_tol
    R = target.rotation.T @ T[:3, :3]
    c = float(np.clip((np.trace(R) - 1) / 2, -1, 1))
    return np.arccos(c) <= ang_tol


def _object_ok(plan, task, rec, r, out, pos_tol):
    m = plan.scene.object_index(task.object)
    track = plan.objects[m]
    carries = [c for c in track.carries if c.arm == r and abs(c.t_place - rec.finish_s) < 1e-6]
    if len(carries) != 1:
        out.append(Violation("object", rec.finish_s, f"{task.name}: {task.object} is not carried by {rec.robot}"))
        return
    c = carries[0]
    arm = plan.scene.arms[r]
    before = track.resting_pose_at(c.t_pick - 1e-9)
    grasped = arm.tcp_pose(plan.trajectories[r].at(c.t_pick)) @ c.grasp_in_tcp
    released = arm.tcp_pose(plan.trajectories[r].at(c.t_place)) @ c.grasp_in_tcp
    if np.linalg.norm(grasped[:3, 3] - before[:3, 3]) > pos_tol:
        out.append(Violation("object", c.t_pick, f"{task.object} jumps when {rec.robot} grasps it"))
    if np.linalg.norm(released[:3, 3] - c.place_pose[:3, 3]) > pos_tol:
        out.append(Violation("object", c.t_place, f"{task.object} jumps when {rec.robot} releases it"))
    if np.linalg.norm(c.place_pose[:3, 3] - task.goal[:3, 3]) > pos_tol:
        out.append(Violation("object", c.t_place, f"{task.object} ends {np.linalg.norm(c.place_pose[:3, 3] - task.goal[:3, 3]) * 1000:.1f} "
                             f"mm from its goal"))
