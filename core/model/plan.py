"""A multi-arm plan: one trajectory per arm, what each object does over time, and which
task was done by whom and when. Pure data plus the queries planner and verifier share:
"where is everything at these instants"."""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from core.model.contacts import ContactSpan
from core.model.scene import Scene
from core.model.trajectory import Trajectory


@dataclass(frozen=True)
class Carry:
    """An object rigidly attached to an arm's tool from `t_pick` to `t_place`."""

    arm: int
    t_pick: float
    t_place: float
    grasp_in_tcp: np.ndarray
    """(4, 4) object pose in the TCP frame while carried."""
    place_pose: np.ndarray
    """(4, 4) world pose where the object rests after `t_place`."""


@dataclass(frozen=True)
class ObjectTrack:
    """An object's life: resting at `initial_pose`, then carried and placed, in time order."""

    initial_pose: np.ndarray
    carries: tuple[Carry, ...] = ()

    def with_carry(self, carry: Carry) -> ObjectTrack:
        return replace(self, carries=self.carries + (carry,))

    def resting_pose_at(self, t: float) -> np.ndarray:
        pose = self.initial_pose
        for c in self.carries:
            if t >= c.t_place:
                pose = c.place_pose
        return pose


@dataclass(frozen=True)
class TaskRecord:
    """Who did a task and when."""

    task: str
    robot: str
    start_s: float
    """When the arm set off for the task."""
    finish_s: float
    """When the task was complete: the pen back up at its approach pose, or the hand back
    up after releasing the object."""
    events: tuple[tuple[str, float], ...] = ()
    """('touch' | 'pick' | 'place', time the TCP is at the task pose)."""
    fallback: bool = False
    """True when the planner's safe fallback (park, wait, static path) produced this task."""
    contacts: tuple[ContactSpan, ...] = ()
    """Per task pose, the span of its designed contacts (`core.model.contacts`): from the
    tool starting down from its approach pose to its being back up there."""


@dataclass(frozen=True)
class Plan:
    """Trajectories for every arm of a scene and the object tracks they imply."""

    scene: Scene
    trajectories: tuple[Trajectory, ...]
    objects: tuple[ObjectTrack, ...]
    tasks: tuple[TaskRecord, ...] = ()
    escape_from: tuple[float | None, ...] = field(default=())
    """Per arm, the time its trailing escape path starts (None: no task yet, it holds rest)."""

    @staticmethod
    def initial(scene: Scene) -> Plan:
        """Every arm at rest forever, every object at its initial pose."""
        return Plan(scene, tuple(Trajectory.hold(a.rest) for a in scene.arms),
                    tuple(ObjectTrack(o.pose) for o in scene.objects), (), tuple(None for _ in scene.arms))

    @property
    def makespan(self) -> float:
        """Time the last task is complete [s] (0 for an empty plan)."""
        return max((t.finish_s for t in self.tasks), default=0.0)

    @property
    def end_time(self) -> float:
        """Time after which nothing moves any more (every arm parked) [s]."""
        return max(max(tr.end_time for tr in self.trajectories), self.makespan)

    def configurations_at(self, times: np.ndarray) -> tuple[np.ndarray, ...]:
        """Per arm, (T, n_r) joint positions at `times` (T,)."""
        return tuple(tr.at(np.atleast_1d(times)) for tr in self.trajectories)

    def objects_at(self, times: np.ndarray, q: tuple[np.ndarray, ...] | None = None,
                   link_poses: tuple[np.ndarray, ...] | None = None
                   ) -> tuple[np.ndarray, np.ndarray] | tuple[None, None]:
        """Object poses (T, M, 4, 4) and holders (T, M) (-1 resting) at `times`.

        Args:
            q: per arm (T, n_r) positions at those times if the caller already has them.
            link_poses: per arm (T, L_r, 4, 4) link poses at those times, likewise.
        """
        M = len(self.objects)
        if M == 0:
            return None, None
        times = np.atleast_1d(np.asarray(times, float))
        T = len(times)
        poses = np.empty((T, M, 4, 4))
        holder = np.full((T, M), -1, np.int64)
        tcp_cache: dict[int, np.ndarray] = {}
        for m, track in enumerate(self.objects):
            poses[:, m] = track.initial_pose
            for c in track.carries:
                held = (times >= c.t_pick) & (times < c.t_place)
                after = times >= c.t_place
                poses[after, m] = c.place_pose
                if held.any():
                    if c.arm not in tcp_cache and link_poses is not None:
                        tcp_cache[c.arm] = link_poses[c.arm][:, self.scene.arms[c.arm].tcp_link]
                    elif c.arm not in tcp_cache:
                        qa = q[c.arm] if q is not None else self.trajectories[c.arm].at(times)
                        tcp_cache[c.arm] = self.scene.arms[c.arm].tcp_pose(qa)
                    poses[held, m] = tcp_cache[c.arm][held] @ c.grasp_in_tcp
                    holder[held, m] = c.arm
        return poses, holder

    def motion_speed_profile(self, exclude: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Breakpoints (P,) and, on each of the P-1 intervals between them, a bound on how fast
        any point of any arm but `exclude` moves [m/s] (zero outside). Lets a motion check
        sample only as densely as the moving obstacles need."""
        pts = [tr.times for r, tr in enumerate(self.trajectories) if r != exclude and len(tr.times) > 1]
        if not pts:
            return np.zeros(2), np.zeros(1)
        br = np.unique(np.concatenate(pts))
        speed = np.zeros(max(len(br) - 1, 1))
        mid = (br[:-1] + br[1:]) / 2
        for r, tr in enumerate(self.trajectories):
            if r == exclude or len(tr.times) == 1:
                continue
            seg = np.clip(np.searchsorted(tr.times, mid, side="right") - 1, 0, len(tr.times) - 2)
            inside = (mid >= tr.times[0]) & (mid < tr.times[-1])
            lever = self.scene.arms[r].model.lever_arms
            speed = np.maximum(speed, np.where(inside, tr.segment_speeds(lever)[seg], 0.0))
        return br, speed

    def on_clock(self, at, trajectories: tuple[Trajectory, ...] | None = None) -> Plan:
        """The plan with its task records and carries moved to another clock: `at(arm, t,
        leave)` is arm `arm`'s instant t there, `leave` True for a departure (a task's start,
        a contact's first instant, an escape's start), False for an arrival (everything
        else); with `trajectories`, those replace the plan's (already on that clock)."""
        index = {a.name: r for r, a in enumerate(self.scene.arms)}
        tasks = []
        for rec in self.tasks:
            r = index[rec.robot]
            tasks.append(replace(rec, start_s=at(r, rec.start_s, True), finish_s=at(r, rec.finish_s, False),
                                 events=tuple((k, at(r, x, False)) for k, x in rec.events),
                                 contacts=tuple(replace(c, t0=at(r, c.t0, True), t1=at(r, c.t1, False))
                                                for c in rec.contacts)))
        objects = tuple(replace(track, carries=tuple(replace(c, t_pick=at(c.arm, c.t_pick, False),
                                                             t_place=at(c.arm, c.t_place, False))
                                                     for c in track.carries))
                        for track in self.objects)
        escape = tuple(None if t is None else at(r, t, True) for r, t in enumerate(self.escape_from))
        return replace(self, tasks=tuple(tasks), objects=objects, escape_from=escape,
                       trajectories=self.trajectories if trajectories is None else trajectories)

    def with_arm(self, arm: int, trajectory: Trajectory, *, escape_from: float | None = None,
                 task: TaskRecord | None = None, carries: dict[int, Carry] | None = None) -> Plan:
        """A new plan with arm `arm`'s trajectory replaced (and a task and carries added)."""
        trajs = list(self.trajectories)
        trajs[arm] = trajectory
        esc = list(self.escape_from)
        esc[arm] = escape_from
        objs = list(self.objects)
        for m, c in (carries or {}).items():
            objs[m] = objs[m].with_carry(c)
        tasks = self.tasks + ((task,) if task is not None else ())
        return replace(self, trajectories=tuple(trajs), objects=tuple(objs), tasks=tasks, escape_from=tuple(esc))
