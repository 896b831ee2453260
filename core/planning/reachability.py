"""Which arm can do which task, and whether the rest poses keep out of each other's way.

This is what `python -m core check` prints, and what the search needs before it can build
a feasible sequence: a task no arm reaches is reported, not silently dropped.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from core.collision.checker import CollisionChecker, WorldBatch
from core.io.scenario import Scenario
from core.model.errors import UnreachableError
from core.model.scene import Scene
from core.planning.ik import TaskGoal, TaskSolver


@dataclass(frozen=True)
class Reachability:
    goals: dict[tuple[int, int], TaskGoal]
    """(task index, arm index) -> goal configurations, for every reachable pair."""
    reasons: dict[tuple[int, int], str]
    """(task index, arm index) -> why the arm cannot do the task."""
    rest_conflicts: list[str] = field(default_factory=list)
    """Human-readable conflicts between one arm's rest pose and the others' rests or goals."""

    def arms_for(self, task: int) -> list[int]:
        return sorted(a for (t, a) in self.goals if t == task)

    def unreachable_tasks(self, n_tasks: int) -> list[int]:
        return [t for t in range(n_tasks) if not self.arms_for(t)]

    def why(self, task: int, arm_names: Sequence[str]) -> str:
        """Why each arm cannot do `task`, one clause per arm: 'left: out of reach; right: ...'
        (the one wording the CLI, the app and the search's error use)."""
        return "; ".join(f"{name}: {self.reasons[(task, a)]}" for a, name in enumerate(arm_names)
                         if (task, a) in self.reasons)


def analyse(scenario: Scenario, *, seed: int = 0, memo: dict | None = None, posture: bool = False,
            options: int = 1, clearance_m: float = 0.0) -> Reachability:
    """Solve IK for every task on every arm and check the rest poses.

    Args:
        memo: a dict kept by the caller across calls (the app, while the user edits): an
            (arm, task) pair already solved in an identical scene is not solved again. Its
            goal may then come from another task index's IK seeds, so the search builds its
            own (`sequence.Problem`) rather than reusing these.
        posture: re-solve each arm's tasks near one working posture (`_consistent_goals`),
            as the search does: far shorter motions between neighbouring tasks.
        options: goals kept per task and arm (`TaskGoal.options`); those of them that run
            into another arm at rest are dropped.
        clearance_m: how far goals and rest poses keep from everything (designed contacts
            aside).
    """
    scene = scenario.scene
    solver = TaskSolver(scene, seed=seed, options=options, clearance_m=clearance_m)
    statics = repr((seed, [(b.name, b.size.tolist(), b.pose.tolist()) for b in scene.obstacles + scene.objects]))
    goals, reasons = {}, {}
    for t, task in enumerate(scenario.tasks):
        for a, arm in enumerate(scene.arms):
            key = (statics, arm.model.urdf_path, arm.base.tobytes(), arm.rest.tobytes(), arm.tcp_link, repr(task),
                   options, clearance_m)
            if memo is None or key not in memo:
                try:
                    found: TaskGoal | str = solver.solve(task, a, t)
                except UnreachableError as exc:
                    found = exc.reason
                if memo is not None:
                    memo[key] = found
            else:
                found = memo[key]
            if isinstance(found, str):
                reasons[(t, a)] = found
            else:
                goals[(t, a)] = found
    if posture:
        goals = _consistent_goals(scenario, solver, goals)
    checker = CollisionChecker(scene, clearance_m=clearance_m)
    if options > 1:
        goals = _options_clear_of_rests(scenario, goals, _arms_only(checker))
    return Reachability(goals, reasons, rest_conflicts(scenario, goals, checker))


def _arms_only(checker: CollisionChecker) -> CollisionChecker:
    """A checker of the arms alone (a goal's own contacts with the table or its object are
    the task's, not a conflict with the other arms' rests)."""
    return CollisionChecker(Scene(checker.scene.arms), clearance_m=checker.clearance_m)


def _options_clear_of_rests(scenario: Scenario, goals: dict, checker: CollisionChecker) -> dict:
    """Each goal with only the options that keep clear of every other arm at rest (the
    planner's escapes end there: an option in the way of a resting arm is no way out)."""
    rests = scenario.scene.rest_configurations()
    out = {}
    for (t, a), goal in goals.items():
        clear = tuple(o for o in goal.options if not checker.check(_among_rests(rests, a, o), focus=a).any())
        out[(t, a)] = replace(goal, options=clear) if goal.options else goal
    return out


def _among_rests(rests, arm: int, goal: TaskGoal) -> WorldBatch:
    """Arm `arm` at each configuration of `goal` (approach poses too), every other arm at its rest pose."""
    Q = np.stack(goal.chain()[0])
    return WorldBatch(tuple(Q if r == arm else np.broadcast_to(rests[r], (len(Q), len(rests[r])))
                            for r in range(len(rests))))


def _consistent_goals(scenario: Scenario, solver: TaskSolver, goals: dict) -> dict:
    """Re-solve every task near one working posture per arm (the per-joint median of its
    first goals), so that neighbouring tasks get neighbouring configurations: short hops
    between them instead of changes of IK branch."""
    out = dict(goals)
    for a in range(len(scenario.scene.arms)):
        mine = [(t, g) for (t, b), g in goals.items() if b == a]
        if len(mine) < 2:
            continue
        posture = np.median(np.stack([g.configurations[0] for _, g in mine]), axis=0)
        for t, _g in mine:
            try:
                out[(t, a)] = solver.solve(scenario.tasks[t], a, t, posture=posture)
            except UnreachableError:
                pass  # keep the first goal
    return out


def rest_conflicts(scenario: Scenario, goals: dict[tuple[int, int], TaskGoal],
                   checker: CollisionChecker | None = None) -> list[str]:
    """Every arm at rest must be collision-free with the others at rest, and must not touch
    another arm standing at any of its task goals (objects at rest)."""
    scene = scenario.scene
    checker = checker if checker is not None else CollisionChecker(scene)
    rests = scene.rest_configurations()
    out = []
    for c in checker.check_configuration(rests):
        out.append(f"rest poses collide: {c}")
    arms = _arms_only(checker)
    for (t, a), goal in sorted(goals.items()):
        batch = _among_rests(rests, a, goal)
        if arms.check(batch, focus=a).any():
            for c in arms.contacts(batch, focus=a):
                if c.kind == "robot-robot":
                    out.append(
                        f"task '{scenario.tasks[t].name}' on {scene.arms[a].name}: {c} (a rest pose is in the way)"
                    )
                    break
    return out


def format_table(scenario: Scenario, result: Reachability) -> str:
    """A task x arm table: 'yes' or the reason it is unreachable."""
    arms = [a.name for a in scenario.scene.arms]
    width = max(8, *(len(n) for n in arms))
    name_w = max(6, *(len(t.name) for t in scenario.tasks))
    lines = [f"{'task':<{name_w}}  " + "  ".join(f"{n:<{width}}" for n in arms)]
    for t, task in enumerate(scenario.tasks):
        cells = ["yes" if (t, a) in result.goals else "-" for a in range(len(arms))]
        lines.append(f"{task.name:<{name_w}}  " + "  ".join(f"{c:<{width}}" for c in cells))
    return "\n".join(lines)
