"""The contacts the tasks are made of, and only those: where two geometries may come closer
than the clearance, and touch.

Every pair of geometries keeps the clearance at every instant (`core.collision.certify`,
`core.verify`), except these designed contacts, each an explicit pair for an explicit span
of time, written by the planner into the task records (`TaskRecord.contacts`):

- **pen-on-paper**: from the moment the pen starts down from its approach pose above a dot
  until it is back up there, the arm's tool links and the surface the dot lies on;
- **hand-on-object**: from the moment the hand starts down onto an object until it is back
  up after letting go at the goal, the arm's touch links (hand and fingers) and that object
  (while it is held, this is the grip);
- **object-on-support**: while an object is lifted off where it rested and while it is set
  down at its goal, that object and what it rests on there (the table, another object).

During a span the tool moves only along its approach axis (straight down to the task pose
and back up, `approach_height` long), which the verifier checks, so an exemption cannot
hide a pen dragged across the paper or a hand sweeping through a bin. Two more rules are
not contacts: links welded to the table (a base) are not checked against the static boxes,
and an object resting where it is does not collide with boxes that never move.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from core.model.scene import Scene

DEFAULT_CLEARANCE_M = 0.005
"""How far every arm keeps from the other arms, the obstacles and the objects unless the
scenario or the user says otherwise [m]: the millimetres a real cell loses to base
calibration, tracking error and the meshes' approximation, each of which is a millimetre
or two. The makespan it costs is measured in `benchmarks/bench_clearance.py`."""
SUPPORT_TOL_M = 1e-3
"""An object rests on a box when its bottom face is within this of the box's top face
above it; a dot lies on a surface within this of it [m]."""
APPROACH_MIN_M = 0.01
"""The shortest approach: how far above (along the tool axis) a task pose the tool stops
before it goes down to it, and goes back to after [m]."""
APPROACH_MARGIN_M = 0.005
"""The approach pose keeps at least the clearance plus this from the surface it leaves [m]."""
ZONE_M = 0.002
"""During a span the tool centre point stays within this of the approach axis [m] (a
straight joint move over a centimetre bends less than a tenth of that)."""
KINDS = ("pen-on-paper", "hand-on-object", "object-on-support")


def approach_height(clearance_m: float) -> float:
    """How far the tool backs off a task pose along its axis [m]: at least
    `APPROACH_MIN_M`, and the clearance plus `APPROACH_MARGIN_M`."""
    return max(APPROACH_MIN_M, float(clearance_m) + APPROACH_MARGIN_M)


@dataclass(frozen=True)
class ContactSpan:
    """One task pose's designed-contact span, as the planner records it."""

    event: str
    """'touch' | 'pick' | 'place': the task pose it belongs to."""
    t0: float
    """When the tool starts down from the approach pose [s]."""
    t1: float
    """When it is back up there [s]."""


@dataclass(frozen=True)
class DesignedContact:
    """A pair allowed to touch during [t0, t1]: the links `links` of arm `arm` (or, for
    object-on-support, object `obj`) against `target`."""

    kind: str
    """One of `KINDS`."""
    task: str
    arm: int
    """The arm doing the task."""
    links: tuple[int, ...]
    """The arm's links in contact (pen-on-paper, hand-on-object); () for object-on-support."""
    obj: int
    """The object in contact (hand-on-object: the one held; object-on-support: the one
    resting), -1 for pen-on-paper."""
    target: tuple[str, int]
    """('static', obstacle index) or ('object', object index)."""
    t0: float
    t1: float

    def describe(self, scene: Scene) -> str:
        who = (scene.arms[self.arm].name if self.kind != "object-on-support" else scene.objects[self.obj].name)
        kind, k = self.target
        what = scene.obstacles[k].name if kind == "static" else scene.objects[k].name
        return f"{self.kind} ({self.task}): {who} on {what}, {self.t0:.3f}-{self.t1:.3f} s"


def surfaces_under(scene: Scene, point: np.ndarray) -> tuple[int, ...]:
    """Indices of the static boxes a point lies on (within `SUPPORT_TOL_M`)."""
    p = np.asarray(point, float)
    out = []
    for k, box in enumerate(scene.obstacles):
        local = (p - box.pose[:3, 3]) @ box.pose[:3, :3]
        excess = np.maximum(np.abs(local) - np.asarray(box.size, float) / 2, 0.0)
        if float(np.linalg.norm(excess)) <= SUPPORT_TOL_M:
            out.append(k)
    return tuple(out)


def surfaces_under_all(scene: Scene, points: np.ndarray) -> tuple[int, ...]:
    """Indices of the static boxes any of `points` (P, 3) lies on."""
    return tuple(sorted({k for p in np.atleast_2d(points) for k in surfaces_under(scene, p)}))


def supports_of(scene: Scene, obj: int, pose: np.ndarray, resting: Sequence[np.ndarray | None] = ()
                ) -> tuple[tuple[str, int], ...]:
    """What object `obj` rests on at `pose`: static boxes and resting objects (`resting`:
    per object its resting pose, None when it is not resting) whose top face is within
    `SUPPORT_TOL_M` below the object's bottom face, with the bottom face's centre over them."""
    size = np.asarray(scene.objects[obj].size, float)
    bottom = _z_range(pose, size)[0]
    centre = pose[:3, :3] @ np.array([0.0, 0.0, -size[2] / 2]) + pose[:3, 3]
    out = []
    boxes = [("static", k, b.pose, b.size) for k, b in enumerate(scene.obstacles)]
    boxes += [("object", m, resting[m], scene.objects[m].size) for m in range(len(resting))
              if m != obj and resting[m] is not None]
    for kind, k, P, s in boxes:
        s = np.asarray(s, float)
        top = _z_range(P, s)[1]
        local = (centre - P[:3, 3]) @ P[:3, :3]
        over = np.all(np.abs(local[:2]) <= s[:2] / 2 + SUPPORT_TOL_M)
        if over and abs(bottom - top) <= SUPPORT_TOL_M:
            out.append((kind, k))
    return tuple(out)


def _z_range(pose: np.ndarray, size: np.ndarray) -> tuple[float, float]:
    """Lowest and highest world z of a box."""
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * size / 2
    z = (corners @ pose[:3, :3].T + pose[:3, 3])[:, 2]
    return float(z.min()), float(z.max())


def designed_contacts(plan, tasks) -> tuple[DesignedContact, ...]:
    """Every designed contact of a plan, from its task records' spans (`TaskRecord.contacts`),
    as each kind of task has them (`contacts_in`)."""
    by_name = {t.name: t for t in tasks}
    out: list[DesignedContact] = []
    for rec in plan.tasks:
        task = by_name.get(rec.task)
        if task is None or not rec.contacts:
            continue
        out += task.contacts_in(plan, rec, plan.scene.arm_index(rec.robot), {s.event: s for s in rec.contacts})
    return tuple(out)


def resting_at(plan, t: float) -> list[np.ndarray | None]:
    """Per object, where it rests at time t (None while it is carried)."""
    out = []
    for track in plan.objects:
        held = any(c.t_pick <= t < c.t_place for c in track.carries)
        out.append(None if held else track.resting_pose_at(t))
    return out
