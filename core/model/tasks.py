"""The kinds of work an arm can be given, each behind one interface: the tool poses it asks
for (`targets`), its events at those poses, the object it moves (None), where it is on the
table, and its designed contacts in a plan. Adding a kind is a class here with these.

A task does not know which arm will do it; `ik.solve_task` turns it into joint goals for one arm.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from core.model.transforms import rot_z

GRASP_DEPTH_M = 0.02
"""How far below an object's top face the grasp centre sits (fingers hold the top part)."""
DRAW_SPEED_M_S = 0.1
"""How fast the pen tip moves along a stroke unless the scenario says otherwise [m/s]
(where the arm cannot do that within its joint limits it draws slower)."""
STROKE_TOL_M = 0.001
"""While drawing, the pen tip stays within this of its stroke [m]."""
PEN_TILT_TOL_RAD = 0.01
"""While drawing, the pen stays within this of perpendicular to the paper [rad]."""


@dataclass(frozen=True)
class ToolTarget:
    """A tool-centre-point target: position, and either a full orientation or only the tool
    axis (tool z pointing down) with the rotation about it left free."""

    position: np.ndarray
    """(3,) world position [m]."""
    rotation: np.ndarray
    """(3, 3) desired world orientation of the TCP frame."""
    free_yaw: bool = False
    """True: only the TCP z axis must match `rotation[:, 2]`."""


@dataclass(frozen=True)
class Stipple:
    """Touch the pen tip to a dot on the paper, pen perpendicular to the paper."""

    name: str
    point: np.ndarray
    """(3,) world position of the dot [m]."""
    dwell_s: float = 0.0
    """Time the pen stays on the paper [s]."""

    kind: ClassVar[str] = "stipple"
    label: ClassVar[str] = "dots"
    """What the app calls a set of these."""
    events: ClassVar[tuple[str, ...]] = ("touch",)
    """The event at each task pose, in order (`TaskRecord.events`)."""
    object: ClassVar[None] = None
    """The object it moves: none."""

    def table_points(self) -> np.ndarray:
        """(2, 2) where the task is on the table, where it starts and where it ends (x, y)."""
        p = np.asarray(self.point, float)[:2]
        return np.array([p, p])

    def paper_points(self) -> np.ndarray:
        """(P, 3) where the pen touches the paper."""
        return np.asarray(self.point, float)[None]

    def contacts_in(self, plan, rec, arm: int, spans: dict) -> list:
        """Its designed contacts in a plan (`contacts.designed_contacts`): the pen's touch
        links on the surfaces under the dot, for the touch span."""
        return _pen_contacts(self, plan, arm, spans)

    def targets(self) -> list[list[ToolTarget]]:
        """Alternatives, each a list of poses to reach in order (here: one pose)."""
        down = np.diag([1.0, -1.0, -1.0])  # tool z along world -z
        return [[ToolTarget(np.asarray(self.point, float), down, free_yaw=True)]]


@dataclass(frozen=True)
class PickPlace:
    """Grasp an object from above, carry it, release it at its goal pose."""

    name: str
    object: str
    """Name of the object in the scene."""
    start: np.ndarray
    """(4, 4) object pose before the task."""
    goal: np.ndarray
    """(4, 4) object pose after the task."""
    size: np.ndarray
    """(3,) object extents [m] (decides where the fingers close)."""
    dwell_s: float = 0.0
    """Time spent at the pick and again at the place (closing / opening the gripper) [s]."""

    kind: ClassVar[str] = "pick_place"
    label: ClassVar[str] = "objects to move"
    events: ClassVar[tuple[str, ...]] = ("pick", "place")

    def table_points(self) -> np.ndarray:
        """(2, 2) where the object is picked and where it is placed (x, y)."""
        return np.array([np.asarray(self.start, float)[:2, 3], np.asarray(self.goal, float)[:2, 3]])

    def contacts_in(self, plan, rec, arm: int, spans: dict) -> list:
        """Its designed contacts in a plan (`contacts.designed_contacts`): the hand on the
        object from the way down to the pick until back up from the place, and the object
        on what it rests on while it is lifted and while it is set down."""
        from core.model.contacts import DesignedContact, resting_at, supports_of

        if "pick" not in spans or "place" not in spans:
            return []
        scene = plan.scene
        m = scene.object_index(self.object)
        pick, place = spans["pick"], spans["place"]
        links = scene.arms[arm].touch_links
        out = [DesignedContact("hand-on-object", self.name, arm, links, m, ("object", m), pick.t0, place.t1)]
        carry = next((c for c in plan.objects[m].carries if c.arm == arm and pick.t0 <= c.t_pick <= pick.t1), None)
        if carry is None:
            return out
        # the others where they rest when it leaves (the pick's start) and arrives (the place's end)
        for span, pose, t_rest in ((pick, plan.objects[m].resting_pose_at(pick.t0), pick.t0),
                                   (place, carry.place_pose, place.t1)):
            out += [DesignedContact("object-on-support", self.name, arm, (), m, target, span.t0, span.t1)
                    for target in supports_of(scene, m, pose, resting_at(plan, t_rest))]
        return out

    def targets(self) -> list[list[ToolTarget]]:
        """Four grasp alternatives (fingers closing across one pair of faces, two ways each);
        each gives a pick pose and the place pose that keeps the same grasp."""
        out = []
        top_offset = np.array([0.0, 0.0, self.size[2] / 2 - min(GRASP_DEPTH_M, self.size[2] / 2)])
        down = np.diag([1.0, -1.0, -1.0])
        for k in range(4):
            grasp_in_object = np.eye(4)
            grasp_in_object[:3, :3] = rot_z(k * np.pi / 2) @ down
            grasp_in_object[:3, 3] = top_offset
            pick = self.start @ grasp_in_object
            place = self.goal @ grasp_in_object
            out.append([ToolTarget(pick[:3, 3], pick[:3, :3]), ToolTarget(place[:3, 3], place[:3, :3])])
        return out

    def grasp_in_tcp(self, alternative: int) -> np.ndarray:
        """(4, 4) object pose in the TCP frame while carried, for a grasp alternative."""
        from core.model.transforms import invert

        pick_tcp = np.eye(4)
        t = self.targets()[alternative][0]
        pick_tcp[:3, :3], pick_tcp[:3, 3] = t.rotation, t.position
        return invert(pick_tcp) @ self.start


@dataclass(frozen=True)
class Stroke:
    """Draw a polyline on the paper: the pen goes down at one end, its tip follows the line
    to the other end while touching the paper, pen perpendicular to the paper (yaw free),
    and comes back up there."""

    name: str
    points: np.ndarray
    """(P, 3) world positions of the polyline's vertices, P >= 2 [m]."""
    draw_speed: float = DRAW_SPEED_M_S
    """Tip speed along the line [m/s], or slower where the joint limits ask for it."""
    either_way: bool = True
    """False: drawn from the first point to the last, never backwards."""
    dwell_s: float = 0.0
    """Time the pen rests on the paper before it sets off and again at the end [s]."""

    kind: ClassVar[str] = "stroke"
    label: ClassVar[str] = "strokes"
    events: ClassVar[tuple[str, ...]] = ("touch", "lift")
    """The pen touches down at the first end; it lifts at the other."""
    object: ClassVar[None] = None

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(np.diff(np.asarray(self.points, float), axis=0), axis=1).sum())

    def directions(self) -> list[np.ndarray]:
        """The polyline (P, 3) in each direction it may be drawn, forwards first."""
        p = np.asarray(self.points, float)
        return [p, p[::-1].copy()] if self.either_way else [p]

    def table_points(self) -> np.ndarray:
        """(2, 2) where the stroke starts and where it ends (x, y)."""
        p = np.asarray(self.points, float)
        return np.array([p[0, :2], p[-1, :2]])

    def paper_points(self) -> np.ndarray:
        """(P, 3) where the pen touches the paper (the vertices)."""
        return np.asarray(self.points, float)

    def contacts_in(self, plan, rec, arm: int, spans: dict) -> list:
        """The pen's touch links on the surfaces under the stroke, from the way down at its
        first end until back up at the other (`contacts.designed_contacts`)."""
        return _pen_contacts(self, plan, arm, spans)

    def pieces(self, longest_m: float) -> list[Stroke]:
        """This stroke cut into the fewest pieces of near-equal length no longer than
        `longest_m`, each a stroke of its own named `<name>.<k>` (one piece: the stroke
        itself). Neighbouring pieces share their cut point, so the ink is one line; each
        can go to another arm."""
        p = np.asarray(self.points, float)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        n = max(1, math.ceil(s[-1] / longest_m - 1e-9))
        if n == 1:
            return [self]
        cuts = s[-1] * np.arange(1, n) / n
        pts = [p[0]]
        out = []
        for a, b, sa, sb in zip(p[:-1], p[1:], s[:-1], s[1:]):
            for c in cuts[(cuts > sa) & (cuts <= sb)]:
                q = a + (b - a) * (c - sa) / (sb - sa)
                out.append(np.array(pts + [q]))
                pts = [q]
            if not np.allclose(b, pts[-1]):
                pts.append(b)
        out.append(np.array(pts))
        return [replace(self, name=f"{self.name}.{k + 1}", points=piece) for k, piece in enumerate(out)]

    def targets(self) -> list[list[ToolTarget]]:
        """Alternatives (forwards, and backwards unless fixed), each the pose where the pen
        touches down and the one where it lifts."""
        down = np.diag([1.0, -1.0, -1.0])
        return [[ToolTarget(p[0], down, free_yaw=True), ToolTarget(p[-1], down, free_yaw=True)]
                for p in self.directions()]


def stroke_problem(points: np.ndarray) -> str | None:
    """What is wrong with a polyline (P, 3) as a stroke, or None: fewer than two points,
    no length, or a line that crosses or retraces itself."""
    from shapely.geometry import LineString

    p = np.asarray(points, float)
    if p.ndim != 2 or len(p) < 2:
        return "needs at least two points"
    step = np.linalg.norm(np.diff(p, axis=0), axis=1)
    if float(step.sum()) <= 1e-6:
        return "has zero length (all its points are the same)"
    p = p[np.concatenate([[True], step > 1e-9])]
    if len(p) > 2 and not LineString(p[:, :2]).is_simple:
        return "crosses itself (split it into strokes that do not)"
    return None


def _pen_contacts(task, plan, arm: int, spans: dict) -> list:
    """The pen's touch links on the surfaces under the task's paper points, for its touch span."""
    from core.model.contacts import DesignedContact, surfaces_under_all

    if "touch" not in spans:
        return []
    s = spans["touch"]
    links = plan.scene.arms[arm].touch_links
    return [DesignedContact("pen-on-paper", task.name, arm, links, -1, ("static", k), s.t0, s.t1)
            for k in surfaces_under_all(plan.scene, task.paper_points())]


Task = Stipple | PickPlace | Stroke
