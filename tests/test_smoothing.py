import numpy as np
import pytest

from core.collision import CollisionChecker
from core.ik import TaskSolver
from core.plan import Plan
from core.smoothing import SmoothingSettings, peak_acceleration, smooth_plan, smooth_trajectory
from core.static_paths import StaticPaths
from core.task_planner import plan_task
from core.verify import verify


@pytest.fixture(scope="module")
def one_task_plan(grid2):
    chk = CollisionChecker(grid2.scene)
    task = grid2.tasks[2]
    out = plan_task(Plan.initial(grid2.scene), chk, task, TaskSolver(grid2.scene, seed=0).solve(task, 0, 2), 0,
                    rng=np.random.default_rng(0), paths=StaticPaths(grid2.scene, seed=0))
    return out.plan, task, chk


def test_smoothed_trajectory_respects_limits_and_anchors(grid2, one_task_plan):
    plan, task, _ = one_task_plan
    arm = grid2.scene.arms[0]
    tr = plan.trajectories[0]
    (touch,) = [t for _, t in plan.tasks[0].events]
    sm, why = smooth_trajectory(tr, [touch], arm.velocity_limits, arm.acceleration_limits, arm.model.lower,
                                arm.model.upper)
    assert sm is not None and why == ""
    assert np.all(np.abs(sm.velocities) <= arm.velocity_limits + 1e-9)
    acc = np.abs(np.diff(sm.velocities, axis=0)) / np.diff(sm.times)[:, None]
    assert np.all(acc <= arm.acceleration_limits + 1e-6)
    np.testing.assert_allclose(sm.at(touch), tr.at(touch), atol=1e-6)  # still touches the dot then
    np.testing.assert_allclose(sm.velocity_at(touch + 1e-9), 0.0, atol=1e-6)
    assert sm.end_time == pytest.approx(tr.end_time)
    assert peak_acceleration(sm).max() < peak_acceleration(tr).max() / 10


def test_smooth_plan_result_passes_the_verifier(grid2, one_task_plan):
    plan, task, chk = one_task_plan
    smoothed, report = smooth_plan(plan, [task], checker=chk)
    assert verify(smoothed, [task]).ok
    assert "left" in report.smoothed
    assert "smoothed" in report.message()


def test_impossible_acceleration_keeps_the_planned_motion(grid2, one_task_plan):
    plan, task, _ = one_task_plan
    slow = SmoothingSettings(acceleration_limits=np.full(7, 0.01))
    smoothed, report = smooth_plan(plan, [task], slow)
    assert report.smoothed == () and report.kept and report.kept[0][0] == "left"
    assert smoothed.trajectories[0] is plan.trajectories[0]
