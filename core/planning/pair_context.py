"""What planning one (task, robot) pair works with: its settings, its context, the legs and
motions it plans, and what it reports."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from core.collision.checker import NO_EXEMPT, CollisionChecker, Exempt
from core.collision.worlds import CERTIFY_STEP_M, DEFAULT_RESOLUTION_M, FINAL_RESOLUTION_M
from core.model.plan import Carry, Plan, TaskRecord
from core.model.tasks import Task
from core.model.timing import min_duration, rest_to_rest
from core.model.trajectory import Trajectory
from core.motion.static_paths import StaticPaths
from core.motion.static_planner import StaticSettings
from core.motion.strrt import STRRTSettings

FREE_ORDER_HOVER_S = 1.5
"""`PlannerSettings.escape_hover_s` for free order: about a task and a wait of one arm, so
the pairs planned before its next task see it where the turn-taking starts
(`core.search.turns`) assumed it (four arms on a 128-dot drawing planned to their scheduled
makespan with it, and a quarter later without)."""


@dataclass(frozen=True)
class PlannerSettings:
    strrt: STRRTSettings = field(default_factory=STRRTSettings)
    direct_motions: bool = True
    """Try the direct motions (`core.motion.direct`) before growing trees; False leaves
    every motion to ST-RRT* (for tests and benchmarks)."""
    static: StaticSettings = field(default_factory=StaticSettings)
    shortcut_iterations: int = 30
    resolution_m: float = DEFAULT_RESOLUTION_M
    """Motion-check step of the search [m]."""
    final_resolution_m: float = FINAL_RESOLUTION_M
    """Step of the instant checks a motion is planned again at when it failed its
    certified check [m] (and of the guide paths' second look)."""
    certify_step_m: float = CERTIFY_STEP_M
    """First step of the certified check of every returned motion [m]."""
    clearance_m: float = 0.0
    """How far every arm keeps from the other arms, the obstacles and the objects, the
    designed contacts aside (`core.model.contacts`) [m]."""
    nonstop: bool = True
    """Pass the interior waypoints of a task's motions without stopping where that is free
    and sooner (`core.motion.nonstop`); False stops at every waypoint."""
    fallback: bool = True
    """False raises `PlanningError` instead of falling back (for tests and benchmarks)."""
    escape_hover_s: float = 0.0
    """An arm that has finished a task stays where it is this long before its escape to
    rest sets off, where that is free (the escape is dropped when the arm's next task is
    planned, so this only decides what the pairs planned in between must avoid: the arm
    where it is, or its way home)."""


@dataclass(frozen=True)
class TaskStats:
    seconds: float
    iterations: int
    """ST-RRT* iterations over all motions of the pair."""
    direct: int
    """Motions solved by a direct move, without growing trees."""
    motions: int
    fallback: bool
    fallback_reason: str = ""
    timed_out: bool = False
    """Some motion hit the wall-clock cap (then the result depends on machine speed)."""
    refined: int = 0
    """Motions planned again at the final resolution after failing their certified check."""
    nonstop: int = 0
    """Motions that pass some of their waypoints without stopping."""


@dataclass(frozen=True)
class TaskOutcome:
    plan: Plan
    record: TaskRecord
    stats: TaskStats


@dataclass(frozen=True)
class Segment:
    """One leg's goal: where the arm goes, how long it stays, what it holds on the way."""

    q: np.ndarray
    hold_s: float
    kind: str
    """'touch' | 'pick' | 'place' | 'lift' (a task pose), 'approach' or 'retreat' (its
    approach pose)."""
    carried: bool
    straight: bool = False
    """Down to a task pose or back up: one straight move (after a wait), nothing else."""
    exempt: Exempt = NO_EXEMPT
    """The designed contacts in force on the way and while there."""
    path: Trajectory | None = None
    """A fixed leg's own way there instead of the straight move (a stroke's drawing), from
    rest at t = 0."""

    @property
    def event(self) -> bool:
        return self.kind in ("touch", "pick", "place", "lift")

    def fixed_move(self, q_from: np.ndarray, t0: float, limits) -> Trajectory:
        """A fixed leg as the arm makes it from `q_from` at t0: its path, or the quickest
        straight move."""
        if self.path is not None:
            return self.path.shifted(t0 - self.path.start_time)
        d = float(min_duration(self.q - q_from, limits))
        if d <= 0:
            return Trajectory.hold(self.q, t0)
        return rest_to_rest(np.array([t0, t0 + d]), np.vstack([q_from, self.q]), limits)


@dataclass
class Counts:
    """What planning one pair took, added up over its motions."""

    iterations: int = 0
    direct: int = 0
    motions: int = 0
    refined: int = 0
    nonstop: int = 0
    timed_out: bool = False
    proven: dict = field(default_factory=dict)
    """(leg, start time) -> motion already proven free with the leg before it (a stipple's
    way up, certified together with its way down)."""


@dataclass(frozen=True)
class PairContext:
    """Everything planning one (task, robot) pair needs, fixed for the pair."""

    plan: Plan
    """The plan the pair is added to (every other arm a moving obstacle)."""
    checker: CollisionChecker
    task: Task
    arm: int
    segs: tuple[Segment, ...]
    obj: int | None
    """Index of the object a pick-and-place moves (None for stippling)."""
    grasp: np.ndarray | None
    """(4, 4) object pose in the TCP frame while carried."""
    rng: np.random.Generator
    t_min: float
    settings: PlannerSettings
    paths: StaticPaths | None
    counts: Counts
    defer_escape: bool = False
    """The escape is checked at instants only, its certified check left to the caller
    (`certify_escapes`): most escapes are dropped when the arm's next task is planned."""

    @property
    def a(self):
        return self.checker.scene.arms[self.arm]

    def carry(self, seg: Segment | None):
        return (self.obj, self.grasp) if seg is not None and seg.carried else None


@dataclass(frozen=True)
class Motion:
    """One motion to plan: from (q0, t0) to q1, arriving no earlier than t_min, the goal then
    free for hold_s (or for good: an escape)."""

    q0: np.ndarray
    t0: float
    q1: np.ndarray
    t_min: float
    hold_s: float
    forever: bool
    what: str
    """Names the motion in failures: 'the motion to the pick pose'."""
    carry: tuple | None = None
    one_off: bool = False
    """q0 is a point unlikely to come back (along an escape): its guide paths get less effort."""
    straight: bool = False
    """Only the straight move, after the shortest wait that works (down to a task pose or
    back up from it)."""
    then: object = None
    """Arrival times -> whether the fixed moves that follow each are free (`GoalRegion.then`)."""
    memo: dict | None = None
    """Shared by the queries for this motion from other starts (`GoalRegion` memo)."""


class MotionFailed(Exception):
    """A motion of the pair could not be planned; `segment` is the leg it belongs to (the
    number of segments for the escape), set by the segment loop."""

    def __init__(self, reason: str, segment: int | None = None):
        super().__init__(reason)
        self.reason = reason
        self.segment = segment


def layout_at(plan: Plan, t: float, carry) -> tuple[np.ndarray | None, ...] | None:
    """Where each object rests at time t (None: in some arm's hand, or the one `carry`ed)."""
    if not plan.objects:
        return None
    poses, holder = plan.objects_at(np.array([t]))
    return tuple(None if (holder[0, m] >= 0 or (carry is not None and m == carry[0])) else poses[0, m]
                 for m in range(len(plan.objects)))


def carries_of(a, arm, obj, grasp, t_pick, t_place, segs):
    """The object carried from t_pick to t_place and put down where the place pose holds it."""
    if obj is None:
        return {}
    place = next(s for s in segs if s.kind == "place")
    place_pose = a.tcp_pose(place.q) @ grasp
    return {obj: Carry(arm, float(t_pick), float(t_place), grasp, place_pose)}
