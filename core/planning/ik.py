"""Inverse kinematics: turn a task into joint goals for one arm.

Batched damped least squares from many seeds at once (the rest pose first, then random
configurations from the caller's seed), projected onto the joint limits each step. Among
the converged, collision-free solutions the one the arm reaches soonest from its rest pose
is kept, so the same seed always gives the same goal. With `options`, a few other
solutions are kept beside it (`TaskGoal.options`): each differs from those before it by
`OPTION_SEPARATION_RAD` in some joint and costs at most `OPTION_EXTRA_S` more, so the
planner has another elbow or grasp to turn to where another arm is in the way.

Every task pose also gets an approach pose: the same tool pose backed off along the tool's
axis (`core.model.contacts.approach_height`), solved next to the pose's configuration so
that the straight joint move between them keeps the tool on its axis. The tool arrives
there, goes straight down to the task pose, and comes back up: only on that axis may it
touch what the task touches (`core.model.contacts`).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from core.collision.checker import NO_EXEMPT, CollisionChecker, WorldBatch
from core.model.contacts import ZONE_M, approach_height, supports_of, surfaces_under_all
from core.model.errors import UnreachableError
from core.model.inverse_kinematics import solve_target
from core.model.scene import Arm, Scene
from core.model.tasks import Task, ToolTarget
from core.planning.stroke_path import StrokePath, trace

OPTION_SEPARATION_RAD = 0.4
"""An option differs from every goal kept before it by at least this in some joint of some pose."""
OPTION_EXTRA_S = 0.5
"""An option's home -> task -> home chain is at most this slower than the best one's."""
STROKE_STARTS = 4
"""Distinct IK solutions at a stroke's first end its path is traced from."""
APPROACH_TRIES = 4
"""Approach heights tried per pose: `approach_height`, then 2, 3 and 4 times it, until the
approach pose keeps the clearance."""


@dataclass(frozen=True)
class TaskGoal:
    """Joint goals of one task on one arm."""

    task: str
    arm: str
    configurations: tuple[np.ndarray, ...]
    """One (n,) configuration per pose of the task, in order (stipple: dot; pick-place: pick, place)."""
    alternative: int = 0
    """Which grasp alternative of the task was chosen (pick-place)."""
    options: tuple[TaskGoal, ...] = ()
    """Other ways to do the task on this arm (another IK branch, another grasp), best
    first; the planner tries them when this one is blocked by the other arms."""
    approaches: tuple[np.ndarray, ...] = ()
    """Per pose, the (n,) configuration of its approach pose (empty: the task is done
    without approaching, as a bare move to each pose)."""
    stroke: StrokePath | None = None
    """A stroke's way from its first pose to its second, pen down (`configurations` are
    its ends)."""

    def turned(self) -> TaskGoal:
        """A stroke's goal drawn from its other end: the same path backwards, the task's
        other alternative, without options."""
        return TaskGoal(self.task, self.arm, self.configurations[::-1], 1 - self.alternative,
                        approaches=self.approaches[::-1], stroke=self.stroke.reversed())

    def turns(self, other: TaskGoal) -> bool:
        """Whether this is `other` stroke's goal from its other end (`turned`)."""
        return (self.stroke is not None and self.alternative != other.alternative
                and np.array_equal(self.configurations[0], other.configurations[-1]))

    def choices(self) -> tuple[TaskGoal, ...]:
        """This goal, then its options."""
        return (self,) + self.options

    def chain(self) -> tuple[tuple[np.ndarray, ...], tuple[bool, ...]]:
        """The configurations the arm goes through, in order, and for each whether it is a
        task pose (where the dwell is spent): approach, pose, approach again, per pose. A
        stroke: its first approach, its path's knots (`StrokePath.knots`), its last approach."""
        if self.stroke is not None:
            knots = self.stroke.knots()
            inner = (True,) + (False,) * (len(knots) - 2) + (True,)
            if not self.approaches:
                return knots, inner
            return (self.approaches[0],) + knots + (self.approaches[-1],), (False,) + inner + (False,)
        if not self.approaches:
            return self.configurations, (True,) * len(self.configurations)
        confs, poses = [], []
        for q, a in zip(self.configurations, self.approaches):
            confs += [a, q, a]
            poses += [False, True, False]
        return tuple(confs), tuple(poses)

    def duration(self, dwell_s: float, move: Callable[[int, np.ndarray, np.ndarray], float]) -> float:
        """The task's own time through this goal: the moves along `chain()`, move k timed by
        `move(k, a, b)`, and a dwell at every task pose (the one place this sum is written:
        the bound, the estimate and the planner's checks all time tasks with it)."""
        confs, poses = self.chain()
        moves = range(len(confs) - 1)
        if self.stroke is not None:  # the moves along its knots are the drawing, timed as drawn
            ends = 1 if self.approaches else 0
            moves = [k for k in moves if k < ends or k >= len(confs) - 1 - ends]
        t = sum(move(k, confs[k], confs[k + 1]) for k in moves)
        if self.stroke is not None:
            t += self.stroke.duration_s
        return t + dwell_s * sum(poses)


def reach_bound(arm: Arm) -> tuple[np.ndarray, float]:
    """An upper bound on how far the TCP can get from a fixed point of the arm.

    Returns the world position of the first moving link's origin (it lies on the first
    joint axis, so it never moves) and the sum of the joint offsets from there to the TCP.
    """
    model = arm.model
    moving = model.moving_links()
    chain = []
    i = arm.tcp_link
    while i > 0:
        chain.append(i)
        i = model.parent[i]
    chain.reverse()
    first = next(l for l in chain if moving[l])
    after = chain[chain.index(first) + 1 :]
    total = float(sum(np.linalg.norm(model.joint_origin[l][:3, 3]) for l in after))
    anchor = arm.fk(arm.rest)[first, :3, 3]
    return anchor, total


class TaskSolver:
    """Solves tasks for the arms of one scene, each arm checked alone with the static scene
    (obstacles and resting objects); conflicts between arms are the planner's business."""

    def __init__(self, scene: Scene, *, seed: int = 0, n_seeds: int = 48, options: int = 1,
                 clearance_m: float = 0.0, approach: bool = True):
        """Args:
            options: how many goals to keep per task and arm, the best one included.
            clearance_m: how far the goals keep from the static scene and the resting
                objects (the task's own contacts aside).
            approach: give every pose an approach pose (`TaskGoal.approaches`)."""
        self.scene = scene
        self.seed = seed
        self.n_seeds = n_seeds
        self.options = options
        self.clearance_m = clearance_m
        self.approach = approach
        self._solo = [CollisionChecker(Scene((a,), scene.obstacles, scene.objects), clearance_m=clearance_m)
                      for a in scene.arms]

    def solve(self, task: Task, arm_index: int, task_index: int = 0, *, posture: np.ndarray | None = None
              ) -> TaskGoal:
        """Joint goals of `task` for arm `arm_index`, or `UnreachableError` saying why.

        Args:
            posture: (n,) a working posture of the arm: the solution reached soonest from it
                (and back) is kept, and IK starts from it first. Without it, the rest pose.
        """
        arm = self.scene.arms[arm_index]
        home = arm.rest if posture is None else np.asarray(posture, float)
        rng = np.random.default_rng([self.seed, arm_index, task_index])
        first = [arm.rest] if posture is None else [home, arm.rest]
        seeds = np.vstack(first + [rng.uniform(arm.model.lower, arm.model.upper,
                                               (self.n_seeds - len(first), arm.model.dof))])
        anchor, reach = reach_bound(arm)
        alternatives = task.targets()
        for poses in alternatives:
            for t in poses:
                d = float(np.linalg.norm(t.position - anchor))
                if d > reach:
                    raise UnreachableError(
                        task.name,
                        arm.name,
                        f"the target is {d:.3f} m from the shoulder; the arm reaches at most {reach:.3f} m",
                    )
        found, reasons = [], []  # (cost, alternative, chain) of every solution
        vel = arm.velocity_limits
        strokes: dict[int, StrokePath] = {}  # id(chain) -> its path, for a stroke
        if task.kind == "stroke":
            found += self._strokes(task, arm_index, seeds, home, strokes, reasons)
            alternatives = []
        for alt, poses in enumerate(alternatives):
            sols = []
            for k, t in enumerate(poses):
                Q = solve_target(arm, t, seeds)
                if len(Q) == 0:
                    reasons.append("no IK solution within the joint limits")
                    break
                Q = self._collision_free(task, arm_index, Q, k, alt, reasons)
                if len(Q) == 0:
                    break
                sols.append(Q)
            if len(sols) != len(poses):
                continue
            # cheapest chain home -> pose 1 -> ... -> home, in the slowest joint's time, ending
            # in each solution of the last pose
            cost = np.zeros(1)
            prev = home[None]
            choice = []
            for Q in sols:
                step = np.max(np.abs(Q[None, :, :] - prev[:, None, :]) / vel, axis=2)  # (prev, new)
                total = cost[:, None] + step
                j = np.argmin(total, axis=0)
                choice.append(j)
                cost = total[j, np.arange(len(Q))]
                prev = Q
            back = cost + np.max(np.abs(prev - home) / vel, axis=1)
            for k in range(len(back)):
                path = [k]
                for j in reversed(choice[1:]):
                    path.append(int(j[path[-1]]))
                path.reverse()
                found.append((float(back[k]), alt, tuple(sols[i][path[i]] for i in range(len(sols)))))
        if not found:
            raise UnreachableError(task.name, arm.name, _summarize(reasons))
        found.sort(key=lambda f: f[0])  # stable: ties keep the alternative and IK order
        kept: list = []
        for f in found:
            if kept and (len(kept) >= self.options or f[0] > kept[0][0] + OPTION_EXTRA_S):
                break
            if any(max(np.abs(a - b).max() for a, b in zip(f[2], g[2])) <= OPTION_SEPARATION_RAD for g in kept):
                continue
            approaches = self._approaches(task, arm_index, f[1], f[2], reasons) if self.approach else ()
            if approaches is None:
                continue
            kept.append((f[0], f[1], f[2], approaches))
        if not kept:
            raise UnreachableError(task.name, arm.name, _summarize(reasons))
        goals = [TaskGoal(task.name, arm.name, chain, alt, approaches=app, stroke=strokes.get(id(chain)))
                 for _, alt, chain, app in kept]
        first = goals[0]
        if task.kind == "stroke" and len(task.directions()) == 2 and not any(g.turns(first) for g in goals):
            goals.insert(1, first.turned())  # either end first: the planner takes the one it reaches sooner
        return replace(goals[0], options=tuple(goals[1:]))

    def _strokes(self, task, arm_index, seeds, home, strokes, reasons) -> list:
        """(cost, alternative, chain) of every way to draw the stroke: from each distinct
        collision-free IK solution at its first end (at most `STROKE_STARTS`), the path
        traced along it (`stroke_path.trace`) that keeps the clearance all the way, pen on
        the paper, and, where the stroke may be drawn either way, the same path backwards
        (when no path starts at the first end, those traced from the last end, turned
        round). Each chain's path is put in `strokes`."""
        arm = self.scene.arms[arm_index]
        vel = arm.velocity_limits
        ways = task.directions()
        paths = []
        for end in range(len(ways)):
            paths = self._traced(task, arm_index, ways[end], task.targets()[end][0], seeds, reasons)
            if paths:
                paths = [p if end == 0 else p.reversed() for p in paths]  # forwards, whichever end they came from
                break
        out = []
        for path in paths:
            for alt, way in enumerate([path, path.reversed()][:len(ways)]):
                chain = (way.q[0], way.q[-1])
                cost = (float(np.max(np.abs(chain[0] - home) / vel)) + way.quickest_s  # timed once kept
                        + float(np.max(np.abs(chain[1] - home) / vel)))
                strokes[id(chain)] = way
                out.append((cost, alt, chain))
        return out

    def _traced(self, task, arm_index, line, target, seeds, reasons) -> list[StrokePath]:
        """The paths along `line` from the distinct collision-free solutions at `target`
        (its first point) that keep the clearance from the static scene, pen on the paper."""
        arm = self.scene.arms[arm_index]
        Q = solve_target(arm, target, seeds)
        if len(Q) == 0:
            reasons.append("no IK solution within the joint limits")
            return []
        Q = self._collision_free(task, arm_index, Q, 0, 0, reasons)
        out, tried = [], []
        for q0 in Q:
            if len(tried) >= STROKE_STARTS:
                break
            if any(np.abs(q0 - t).max() <= OPTION_SEPARATION_RAD for t in tried):
                continue
            tried.append(q0)
            path = trace(arm, line, q0, task.draw_speed)
            if isinstance(path, str):
                reasons.append(path)
            elif len(self._collision_free(task, arm_index, path.q, 0, 0, [])) < len(path.q):
                reasons.append("the arm collides while drawing the stroke")
            else:
                out.append(path)
        return out

    def _approaches(self, task, arm_index, alt, chain, reasons) -> tuple[np.ndarray, ...] | None:
        """The approach configuration of every pose of a goal, or None (with the reason)
        when a pose has none that keeps the clearance and its straight way down on the axis."""
        arm = self.scene.arms[arm_index]
        out = []
        base = approach_height(self.clearance_m)
        for k, q in enumerate(chain):
            T = arm.tcp_pose(q)
            found = None
            for h in base * np.arange(1, APPROACH_TRIES + 1):
                tgt = ToolTarget(T[:3, 3] - h * T[:3, 2], T[:3, :3])
                Q = solve_target(arm, tgt, q[None], enough=1)
                if not len(Q) or not _on_axis(arm, q, Q[0], T):
                    continue
                if len(self._collision_free(task, arm_index, Q[:1], k, alt, [], grasped_at=q)):
                    found = Q[0]
                    break
            if found is None:
                reasons.append("no approach pose above the task pose keeps the clearance")
                return None
            out.append(found)
        return tuple(out)

    def _collision_free(self, task, arm_index, Q, pose_index, alt, reasons, *, grasped_at: np.ndarray | None = None
                        ) -> np.ndarray:
        """The solutions Q (B, n) of pose `pose_index` that keep the clearance, the task's
        designed contacts at the pose aside (`core.model.contacts`).

        Args:
            grasped_at: for an approach pose, the configuration of its task pose. No contact
                is exempted there, and a pick-place approach is checked both ways the arm
                passes it: the object resting, and held (lifted with the tool)."""
        checker = self._solo[arm_index]
        hit = np.zeros(len(Q), bool)
        states = self._states(task, arm_index, pose_index, Q, grasped_at)
        for batch, exempt in states:
            hit |= checker.check(batch, exempt=exempt)
        if hit.all():
            batch, exempt = states[0]
            one = WorldBatch((batch.q[0][:1],), None if batch.object_poses is None else batch.object_poses[:1],
                             None if batch.holder is None else batch.holder[:1])
            c = checker.contacts(one, exempt=exempt)
            reasons.append(f"every IK solution collides ({c[0] if c else 'collision'})")
        return Q[~hit]

    def _states(self, task, arm_index, pose_index, Q, grasped_at):
        """[(world batch, exempted pairs)] the solutions Q of a pose are checked in."""
        scene, checker = self.scene, self._solo[arm_index]
        B, M = len(Q), len(scene.objects)
        rest = np.broadcast_to(np.stack([o.pose for o in scene.objects]), (B, M, 4, 4)).copy() if M else None
        free = np.full((B, M), -1, np.int64) if M else None
        if task.object is None:
            exempt = NO_EXEMPT
            if grasped_at is None:
                links = scene.arms[arm_index].touch_links
                exempt = frozenset().union(*[checker.exempt_pairs(arm=0, links=links, target=("static", k))
                                             for k in surfaces_under_all(scene, task.paper_points())])
            return [(WorldBatch((Q,), rest, free), exempt)]
        m = scene.object_index(task.object)
        where = task.start if pose_index == 0 else task.goal
        resting = rest.copy()
        resting[:, m] = where
        held = free.copy()
        held[:, m] = 0
        if grasped_at is None:  # at the pose: held where it rests, on its support
            others = [None if j == m else o.pose for j, o in enumerate(scene.objects)]
            exempt = frozenset().union(*[checker.exempt_pairs(obj=m, target=t)
                                         for t in supports_of(scene, m, where, others)])
            return [(WorldBatch((Q,), resting, held), exempt)]
        arm = scene.arms[arm_index]
        lifted = rest.copy()
        lifted[:, m] = arm.tcp_pose(Q) @ (np.linalg.inv(arm.tcp_pose(grasped_at)) @ where)
        return [(WorldBatch((Q,), resting, free), NO_EXEMPT), (WorldBatch((Q,), lifted, held), NO_EXEMPT)]


def _on_axis(arm: Arm, q_pose: np.ndarray, q_approach: np.ndarray, T: np.ndarray, samples: int = 11) -> bool:
    """Whether the straight joint move from the approach configuration to the pose keeps the
    tool centre point within half of `ZONE_M` of the tool axis through the pose (T)."""
    s = np.linspace(0.0, 1.0, samples)[:, None]
    p = arm.tcp_pose(q_approach + s * (q_pose - q_approach))[:, :3, 3] - T[:3, 3]
    axis = T[:3, 2]
    off = p - (p @ axis)[:, None] * axis
    return bool(np.linalg.norm(off, axis=1).max() <= ZONE_M / 2)


def _summarize(reasons: list[str]) -> str:
    seen = []
    for r in reasons:
        if r not in seen:
            seen.append(r)
    return "; ".join(seen) if seen else "no solution"

