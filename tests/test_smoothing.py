import numpy as np
import pytest

from core.collision.checker import CollisionChecker
from core.model.limits import JointLimits
from core.model.plan import Plan, TaskRecord
from core.model.timing import min_duration, rest_to_rest
from core.motion.smoothing import SmoothingSettings, smooth_trajectory
from core.planning.ik import TaskSolver
from core.smooth_plan import smooth_plan
from core.verify.verifier import verify


@pytest.fixture(scope="module")
def detour_plan(grid2):
    """One arm to a dot through a waypoint (stopping there, as tree-search paths do), with
    time to spare: the stretch a smoother can improve."""
    arm = grid2.scene.arms[0]
    task = grid2.tasks[2]
    q_dot = TaskSolver(grid2.scene, seed=0).solve(task, 0, 2).configurations[0]
    mid = (arm.rest + q_dot) / 2 + np.array([0.2, 0.1, 0.0, 0.1, 0.0, 0.0, 0.0])
    path = np.vstack([arm.rest, mid, q_dot])
    d = min_duration(np.diff(path, axis=0), arm.limits) * 1.3
    t = np.concatenate([[0.0], np.cumsum(d)])
    touch = float(t[-1])
    back = float(min_duration(arm.rest - q_dot, arm.limits))
    tr = rest_to_rest(np.append(t, [touch + 0.1, touch + 0.1 + back]), np.vstack([path, q_dot, arm.rest]), arm.limits)
    rec = TaskRecord(task.name, arm.name, 0.0, touch + 0.1, (("touch", touch),))
    plan = Plan.initial(grid2.scene).with_arm(0, tr, escape_from=touch + 0.1, task=rec)
    return plan, task, CollisionChecker(grid2.scene), touch


def test_smoothed_trajectory_respects_every_limit_and_the_anchors(grid2, detour_plan):
    plan, task, _, touch = detour_plan
    arm = grid2.scene.arms[0]
    tr = plan.trajectories[0]
    sm, why = smooth_trajectory(tr, [touch, touch + 0.1], arm.limits, arm.model.lower, arm.model.upper)
    assert sm is not None, why
    tol = 1 + 1e-6
    assert np.all(sm.peak_speed() <= arm.velocity_limits * tol)
    assert np.all(sm.peak_acceleration() <= arm.acceleration_limits * tol)
    assert np.all(sm.peak_jerk() <= arm.jerk_limits * tol)
    np.testing.assert_allclose(sm.at(touch), tr.at(touch), atol=1e-6)  # still touches the dot then
    np.testing.assert_allclose(sm.velocity_at(touch), 0.0, atol=1e-6)
    assert sm.end_time == pytest.approx(tr.end_time)
    # it no longer stops at the waypoint
    t_mid = float(tr.times[tr.rest_knots()[1]])
    assert np.abs(sm.velocity_at(t_mid)).max() > 0.05
    # the quickest move back to rest is left as it is (nothing within the limits differs)
    ts = np.linspace(touch + 0.1, tr.end_time, 50)
    np.testing.assert_allclose(sm.at(ts), tr.at(ts), atol=1e-9)


def test_smooth_plan_result_passes_the_verifier(grid2, detour_plan):
    plan, task, chk, _ = detour_plan
    smoothed, report = smooth_plan(plan, [task], checker=chk)
    assert verify(smoothed, [task]).ok
    assert "left" in report.smoothed, report.message()
    assert "smoothed" in report.message()


def test_impossible_limits_keep_the_planned_motion(grid2, detour_plan):
    plan, task, _, _ = detour_plan
    slow = SmoothingSettings(limits=JointLimits(np.full(7, 0.01), np.full(7, 0.01), np.full(7, 0.1)))
    smoothed, report = smooth_plan(plan, [task], slow)
    assert report.smoothed == () and report.kept and report.kept[0][0] == "left"
    assert smoothed.trajectories[0] is plan.trajectories[0]


def test_a_path_along_a_joint_limit_is_smoothed_within_it(grid2):
    """Waypoints with the last joint at its upper limit: the smoothed cubic pieces between
    knots kept at the limit would pass beyond it unless the knots are held inside."""
    arm = grid2.scene.arms[0]
    top = arm.model.upper[6]
    q0 = arm.rest.copy()
    a, b = q0 + np.array([0.3, 0.2, 0.0, 0.2, 0.0, 0.0, 0.0]), q0 + np.array([0.6, 0.1, 0.0, 0.3, 0.0, 0.0, 0.0])
    a[6] = b[6] = top
    path = np.vstack([q0, a, b, q0])
    d = min_duration(np.diff(path, axis=0), arm.limits) * 1.3
    tr = rest_to_rest(np.concatenate([[0.0], np.cumsum(d)]), path, arm.limits)
    sm, why = smooth_trajectory(tr, [], arm.limits, arm.model.lower, arm.model.upper)
    assert sm is not None, why
    lo, hi = sm.position_range()
    assert np.all(hi <= arm.model.upper + 1e-9) and np.all(lo >= arm.model.lower - 1e-9)
    ts = np.linspace(tr.start_time, tr.end_time, 20001)
    assert sm.at(ts)[:, 6].max() <= top + 1e-9
    assert np.abs(sm.velocity_at(float(tr.times[tr.rest_knots()[1]]))).max() > 0.05  # still smoothed
