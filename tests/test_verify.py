import numpy as np
import pytest

from core.ik import TaskSolver
from core.plan import Plan, TaskRecord
from core.trajectory import Trajectory
from core.verify import verify


@pytest.fixture(scope="module")
def goals(grid2):
    solver = TaskSolver(grid2.scene, seed=0)
    return {(i, a): solver.solve(grid2.tasks[i], a, i).configurations[0] for i in (0, 5) for a in (0, 1)}


def _there_and_back(arm, q, t_go=0.0, hold=0.5):
    d = float(np.max(np.abs(q - arm.rest) / arm.velocity_limits))
    return Trajectory(np.array([t_go, t_go + d, t_go + d + hold, t_go + 2 * d + hold]),
                      np.vstack([arm.rest, q, q, arm.rest])), t_go + d


def test_a_correct_single_task_plan_passes(grid2, goals):
    a = grid2.scene.arms[0]
    tr, t_touch = _there_and_back(a, goals[(0, 0)])
    plan = Plan.initial(grid2.scene).with_arm(0, tr, task=TaskRecord("dot-00", "left", 0.0, t_touch,
                                                                     (("touch", t_touch),)))
    rep = verify(plan, [grid2.tasks[0]])
    assert rep.ok, rep.summary()
    assert rep.samples > 100


def test_two_arms_on_the_same_dot_collide_and_the_report_says_who_and_when(grid2, goals):
    arms = grid2.scene.arms
    tr0, t0 = _there_and_back(arms[0], goals[(5, 0)])
    tr1, t1 = _there_and_back(arms[1], goals[(5, 1)])
    plan = Plan.initial(grid2.scene).with_arm(0, tr0).with_arm(1, tr1)
    rep = verify(plan, [])
    hits = [v for v in rep.violations if v.kind == "collision" and "robot-robot" in v.what]
    assert hits and "left:" in hits[0].what and "right:" in hits[0].what
    assert 0.0 < hits[0].time_s <= max(t0, t1) + 0.5


def test_pen_through_the_table_is_reported(grid2, goals):
    a = grid2.scene.arms[0]
    q = goals[(0, 0)].copy()
    q[1] += 0.4  # lean further forward: the tool goes below the paper
    tr, _ = _there_and_back(a, q)
    rep = verify(Plan.initial(grid2.scene).with_arm(0, tr), [])
    assert any(v.kind == "collision" and "table" in v.what for v in rep.violations), rep.summary()


def test_speed_and_joint_limits_are_checked(grid2):
    a = grid2.scene.arms[0]
    fast = Trajectory(np.array([0.0, 0.1]), np.vstack([a.rest, a.rest + np.array([0.5, 0, 0, 0, 0, 0, 0])]))
    rep = verify(Plan.initial(grid2.scene).with_arm(0, fast), [])
    assert any(v.kind == "velocity-limit" and "left/" in v.what for v in rep.violations)
    beyond = a.rest.copy()
    beyond[6] = a.model.upper[6] + 0.1
    slow = Trajectory(np.array([0.0, 5.0]), np.vstack([a.rest, beyond]))
    rep = verify(Plan.initial(grid2.scene).with_arm(0, slow), [])
    assert any(v.kind == "joint-limit" for v in rep.violations)


def test_missing_or_unreached_tasks_are_reported(grid2, goals):
    a = grid2.scene.arms[0]
    rep = verify(Plan.initial(grid2.scene), [grid2.tasks[0]])
    assert any(v.kind == "task" and "not done" in v.what for v in rep.violations)
    tr, t_touch = _there_and_back(a, goals[(5, 0)])  # touches dot-05, claims dot-00
    plan = Plan.initial(grid2.scene).with_arm(0, tr, task=TaskRecord("dot-00", "left", 0.0, t_touch,
                                                                     (("touch", t_touch),)))
    rep = verify(plan, [grid2.tasks[0]])
    assert any(v.kind == "task" and "does not reach" in v.what for v in rep.violations)
