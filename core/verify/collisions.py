"""The verifier's own collision check: every shape of the scene as an FCL object with a
bounding sphere about its origin as the only pre-filter, every candidate pair under the
project's world rules, at every sampled instant. Nothing is shared with the planner's
checker (`core.collision`)."""
from __future__ import annotations

from dataclasses import dataclass

import fcl
import numpy as np

from core.verify.report import Violation

RESTING_SHRINK_M = 1e-3
"""A resting object counts this much smaller per side (it may sit on its support)."""


@dataclass
class _Shape:
    owner: str  # 'robot' | 'static' | 'object'
    index: int
    link: int
    name: str
    obj: fcl.CollisionObject
    local: np.ndarray  # (4, 4) in link frame / object frame / world
    radius: float  # bounding sphere about the local origin's position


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


def collisions(plan, q, times, max_per_pair: int) -> list[Violation]:
    """Every colliding pair at the sampled times (the first `max_per_pair` instants per pair
    of names), each a typed violation naming its robots and geometries."""
    out: list[Violation] = []
    scene = plan.scene
    shapes = _shapes(scene)
    pairs = _pairs(scene, shapes)
    T = len(times)
    S = len(shapes)
    poses = np.empty((T, S, 4, 4))
    link_poses = [a.fk(q[r]) for r, a in enumerate(scene.arms)]
    obj_pose, holder = object_states(plan, times, link_poses)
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
                robots = tuple(dict.fromkeys(scene.arms[x.index].name for x in (a, b) if x.owner == "robot"))
                out.append(Violation("collision", float(times[t]), f"{_kind(a, b)}: {a.name} and {b.name}", robots,
                                     (a.name, b.name)))
    return out


def object_states(plan, times, link_poses):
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
