"""The verifier's own geometry: every collision shape of the scene as its own FCL object with
a bounding sphere about its origin, the pairs the world rules check, where every shape is
at a set of instants, and how far its points can travel between two (the bounds on the
distances of pairs: `core.verify.pair_bounds`)."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import fcl
import numpy as np
from numba import njit

_NAMES = {  # owners of the two shapes -> (pair class, contact kind)
    frozenset({"robot", "static"}): ("arm-obstacle", "robot-environment"),
    frozenset({"robot", "object"}): ("arm-object", "robot-object"),
    frozenset({"object", "static"}): ("object-obstacle", "object-environment"),
    frozenset({"object"}): ("object-object", "object-object"),
}


@dataclass
class Shape:
    owner: str  # 'robot' | 'static' | 'object'
    index: int
    link: int
    name: str
    obj: fcl.CollisionObject
    local: np.ndarray  # (4, 4) in link frame / object frame / world
    radius: float  # bounding sphere about the local origin's position
    half: np.ndarray | None = None  # boxes (static, objects): half extents
    lever: np.ndarray | None = None  # robot shapes: (n,) per joint [m per rad or m]
    capsule: tuple[np.ndarray, np.ndarray, float] | None = None
    """A capsule that contains the shape: segment ends (3,) and (3,) in the shape's frame, radius."""
    box: tuple[np.ndarray, np.ndarray] | None = None
    """An oriented box that contains the shape: its (4, 4) pose in the shape's frame and (3,)
    half extents (the box itself for boxes; about the capsule for the others). The capsule
    and the box give `core.verify.pair_bounds` its tighter bounds."""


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


def _capsule(kind, size, vertices) -> tuple[np.ndarray, np.ndarray, float]:
    """A capsule containing the shape (segment along its long axis)."""
    z = np.zeros(3)
    if kind == "sphere":
        return z, z, float(size[0])
    if kind == "cylinder":
        h = np.array([0.0, 0.0, size[1] / 2])
        return -h, h, float(size[0])
    if kind == "box":
        size = np.asarray(size, float)
        a = int(np.argmax(size))
        h = np.zeros(3)
        h[a] = size[a] / 2
        return -h, h, float(np.linalg.norm(np.delete(size, a)) / 2)
    v = np.asarray(vertices, float)
    c = v.mean(axis=0)
    d = np.linalg.svd(v - c, full_matrices=False)[2][0]
    s = (v - c) @ d
    p0, p1 = c + s.min() * d, c + s.max() * d
    return p0, p1, float(segment_point_distance(p0, p1, v).max())


def segment_point_distance(p0: np.ndarray, p1: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(N,) distance of points x (N, 3) from the segment p0-p1."""
    d = p1 - p0
    L2 = float(d @ d)
    t = np.clip((x - p0) @ d / L2, 0.0, 1.0) if L2 > 0 else np.zeros(len(x))
    return np.linalg.norm(x - (p0 + t[:, None] * d), axis=1)


def segment_distances(p0, p1, q0, q1) -> np.ndarray:
    """(...,) distance between segments p0-p1 and q0-q1 ((..., 3) each): the closest points
    with both parameters clamped to [0, 1], the clamped one solved again (exact). Compiled
    (`segment_distance`, one pair at a time)."""
    shape = np.broadcast_shapes(*(np.shape(x) for x in (p0, p1, q0, q1)))
    flat = [np.ascontiguousarray(np.broadcast_to(x, shape), float).reshape(-1, 3) for x in (p0, p1, q0, q1)]
    out = np.empty(len(flat[0]))
    _segment_distances(*flat, out)
    return out.reshape(shape[:-1])


@njit(cache=True)
def _segment_distances(p0, p1, q0, q1, out):  # pragma: no cover - compiled
    for n in range(out.shape[0]):
        out[n] = segment_distance(p0[n], p1[n], q0[n], q1[n])


@njit(cache=True)
def segment_distance(p0, p1, q0, q1):  # pragma: no cover - compiled
    """The distance between segments p0-p1 and q0-q1 ((3,) each), as `segment_distances`."""
    tiny = 1e-15
    a = e = f = c = b = 0.0
    for k in range(3):
        d1, d2, r = p1[k] - p0[k], q1[k] - q0[k], p0[k] - q0[k]
        a += d1 * d1
        e += d2 * d2
        f += d2 * r
        c += d1 * r
        b += d1 * d2
    den = a * e - b * b
    s_alone = min(max(-c / a, 0.0), 1.0) if a > tiny else 0.0  # q a point
    s = min(max((b * f - c * e) / den, 0.0), 1.0) if den > tiny else 0.0
    if not e > tiny:
        s = s_alone
    t = (b * s + f) / e if e > tiny else 0.0
    if t < 0:
        s = min(max(-c / a, 0.0), 1.0) if a > tiny else 0.0
    if t > 1:
        s = min(max((b - c) / a, 0.0), 1.0) if a > tiny else 0.0
    t = min(max(t, 0.0), 1.0)
    g2 = 0.0
    for k in range(3):
        g = (p0[k] + s * (p1[k] - p0[k])) - (q0[k] + t * (q1[k] - q0[k]))
        g2 += g * g
    return np.sqrt(g2)


def _levers(model, link: int, reach: float) -> np.ndarray:
    """(n,) how far a point within `reach` of link `link`'s origin moves per unit of each
    joint, in every configuration: a revolute joint moves it by at most its distance from
    the joint's origin per radian (the offsets down the chain, plus `reach`), a prismatic
    one by its travel."""
    out = np.zeros(len(model.joint_names))
    down, i = 0.0, link
    while i > 0:
        j = int(model.joint_source[i])
        prismatic = model.joint_type[i] == 2
        if j >= 0:
            out[j] += abs(float(model.joint_multiplier[i])) * (1.0 if prismatic else down + reach)
        down += float(np.linalg.norm(model.joint_origin[i][:3, 3]))
        if prismatic and j >= 0:
            down += max(abs(float(model.lower[j])), abs(float(model.upper[j]))) * abs(float(model.joint_multiplier[i]))
        i = int(model.parent[i])
    return out


def scene_shapes(scene) -> list[Shape]:
    shapes = []
    for r, arm in enumerate(scene.arms):
        for s in arm.model.shapes:
            rad = _radius(s.kind, s.size, s.vertices) + 1e-4
            reach = float(np.linalg.norm(s.origin[:3, 3])) + rad
            cap = _capsule(s.kind, s.size, s.vertices)
            box = (np.eye(4), np.asarray(s.size, float) / 2) if s.kind == "box" else _box_about(cap)
            shapes.append(Shape("robot", r, s.link, f"{arm.name}:{arm.model.link_names[s.link]}",
                                 fcl.CollisionObject(_fcl_geometry(s.kind, s.size, s.vertices, s.faces)),
                                 s.origin, rad, lever=_levers(arm.model, s.link, reach), capsule=cap, box=box))
    for k, b in enumerate(scene.obstacles):
        size = np.asarray(b.size, float)
        shapes.append(Shape("static", k, -1, b.name, fcl.CollisionObject(fcl.Box(*size)), b.pose,
                             float(np.linalg.norm(size) / 2), half=size / 2, box=(np.eye(4), size / 2)))
    for m, o in enumerate(scene.objects):
        size = np.asarray(o.size, float)
        shapes.append(Shape("object", m, -1, o.name, fcl.CollisionObject(fcl.Box(*size)), np.eye(4),
                             float(np.linalg.norm(size) / 2), half=size / 2, capsule=_capsule("box", size, None),
                             box=(np.eye(4), size / 2)))
    return shapes


def candidate_pairs(scene, shapes):
    """Candidate shape pairs under the project's world rules: links of one arm unless the
    model disables the pair, links welded to the table not against the static boxes, and
    never two boxes that do not move (obstacles; objects only meet while one is held)."""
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


def pair_names(a: Shape, b: Shape) -> tuple[str, str]:
    """(pair class, contact kind) of two shapes: 'arm-arm' / 'robot-robot', 'self', ..."""
    if a.owner == b.owner == "robot":
        return ("self", "self") if a.index == b.index else ("arm-arm", "robot-robot")
    return _NAMES[frozenset({a.owner, b.owner})]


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


class World:
    """Poses of every shape at any instants, and how far each can travel between two."""

    def __init__(self, plan, shapes, positions: Callable, speeds: Callable):
        self.plan, self.shapes = plan, shapes
        self.positions, self.speeds = positions, speeds
        scene = plan.scene
        self.obj_lever = {}  # (object, arm) -> (n,) while that arm holds it
        for m, track in enumerate(plan.objects):
            for c in track.carries:
                reach = float(np.linalg.norm(c.grasp_in_tcp[:3, 3]) + np.linalg.norm(scene.objects[m].size) / 2)
                arm = scene.arms[c.arm]
                self.obj_lever[(m, c.arm)] = _levers(arm.model, arm.tcp_link, reach)

    def poses(self, times: np.ndarray):
        """(T, S, 4, 4) shape poses and (T, M) holders."""
        q = self.positions(times)
        scene = self.plan.scene
        link_poses = [a.fk(q[r]) for r, a in enumerate(scene.arms)]
        obj_pose, holder = object_states(self.plan, times, link_poses)
        P = np.empty((len(times), len(self.shapes), 4, 4))
        for s, sh in enumerate(self.shapes):
            if sh.owner == "robot":
                P[:, s] = link_poses[sh.index][:, sh.link] @ sh.local
            elif sh.owner == "static":
                P[:, s] = sh.local
            else:
                P[:, s] = obj_pose[:, sh.index]
        return P, holder, link_poses

    def travel(self, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
        """(I, S) how far any point of each shape can move within [t0, t1] [m]."""
        dt = (t1 - t0)[:, None]
        v = [sp * dt for sp in self.speeds(t0, t1)]  # per arm (I, n): joint travel bounds
        out = np.zeros((len(t0), len(self.shapes)))
        for s, sh in enumerate(self.shapes):
            if sh.owner == "robot":
                out[:, s] = v[sh.index] @ sh.lever
            elif sh.owner == "object":
                for (m, arm), lev in self.obj_lever.items():
                    if m == sh.index:
                        held = self._held_during(m, arm, t0, t1)
                        out[:, s] = np.maximum(out[:, s], np.where(held, v[arm] @ lev, 0.0))
        return out

    def _held_during(self, m, arm, t0, t1):
        held = np.zeros(len(t0), bool)
        for c in self.plan.objects[m].carries:
            if c.arm == arm:
                held |= (t1 > c.t_pick) & (t0 < c.t_place)
        return held


def _box_about(capsule) -> tuple[np.ndarray, np.ndarray]:
    """The box about a capsule (segment p0-p1, radius r): pose (4, 4) and half extents (3,)."""
    p0, p1, r = capsule
    u = p1 - p0
    length = float(np.linalg.norm(u))
    x = u / length if length > 0 else np.array([1.0, 0.0, 0.0])
    y = np.cross(x, [0.0, 0.0, 1.0] if abs(x[2]) < 0.9 else [1.0, 0.0, 0.0])
    y /= np.linalg.norm(y)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, y, np.cross(x, y)])
    pose[:3, 3] = (p0 + p1) / 2
    return pose, np.array([length / 2 + r, r, r])
