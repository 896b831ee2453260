import numpy as np
import pytest

from core.collision.checker import CollisionChecker
from core.model.contacts import ZONE_M, approach_height
from core.model.errors import UnreachableError
from core.model.inverse_kinematics import POSITION_TOL_M
from core.model.scene import Scene
from core.model.tasks import PickPlace, Stipple
from core.planning.ik import TaskSolver, reach_bound


def test_stipple_goal_touches_the_dot_with_the_pen_vertical(grid2):
    """The pen's tip is on the dot (its only contact: the paper), and its approach pose is
    the same pen pose straight above, clear of everything, the way down on the axis."""
    solver = TaskSolver(grid2.scene, seed=1, clearance_m=0.005)
    arm = grid2.scene.arms[0]
    solo = CollisionChecker(Scene((arm,), grid2.scene.obstacles), clearance_m=0.001)
    roomy = CollisionChecker(Scene((arm,), grid2.scene.obstacles), clearance_m=0.005)
    for i in (0, 5, 15):
        task = grid2.tasks[i]
        goal = solver.solve(task, 0, i)
        (q,) = goal.configurations
        (pre,) = goal.approaches
        assert np.all(q >= arm.model.lower - 1e-12) and np.all(q <= arm.model.upper + 1e-12)
        T = arm.tcp_pose(q)
        assert np.linalg.norm(T[:3, 3] - task.point) < POSITION_TOL_M
        assert T[:3, 2] @ np.array([0.0, 0.0, -1.0]) > np.cos(1e-3)
        assert [(c.a, c.b) for c in solo.check_configuration([q])] == [("left:tool", "table")]
        assert roomy.check_configuration([pre]) == []
        P = arm.tcp_pose(pre)
        np.testing.assert_allclose(P[:3, 3], T[:3, 3] + np.array([0.0, 0.0, approach_height(0.005)]), atol=2e-4)
        way = arm.tcp_pose(q + np.linspace(0, 1, 11)[:, None] * (pre - q))[:, :3, 3]
        assert np.abs(way[:, :2] - T[:2, 3]).max() < ZONE_M / 2


def test_same_seed_same_goal_other_seeds_other_goals(grid2):
    task = grid2.tasks[7]
    goals = {}
    for seed in range(4):
        a = TaskSolver(grid2.scene, seed=seed).solve(task, 1, 7).configurations[0]
        b = TaskSolver(grid2.scene, seed=seed).solve(task, 1, 7).configurations[0]
        np.testing.assert_array_equal(a, b)  # deterministic per seed
        goals[seed] = a
    # the seed really drives the restarts: a 7-joint arm has many ways to touch one dot
    assert len({tuple(np.round(q, 6)) for q in goals.values()}) >= 3


def test_unreachable_dot_is_reported_with_robot_and_reason(grid2):
    far = Stipple("far-away", np.array([0.0, 1.6, 0.0]))
    with pytest.raises(UnreachableError) as e:
        TaskSolver(grid2.scene).solve(far, 0)
    assert e.value.task == "far-away" and e.value.robot == "left"
    assert "reaches at most" in str(e.value)


def test_dot_under_the_base_is_unreachable_not_a_bad_configuration(grid2):
    # inside the reach bound, but the pen cannot stand on a dot right beside the base column
    close = Stipple("at-base", np.array([-0.4, 0.05, 0.0]))
    with pytest.raises(UnreachableError, match="left"):
        TaskSolver(grid2.scene).solve(close, 0)


def test_pick_place_goals_keep_one_grasp(bin2):
    solver = TaskSolver(bin2.scene, seed=0)
    task = bin2.tasks[0]
    assert isinstance(task, PickPlace)
    goal = solver.solve(task, 1, 0)
    arm = bin2.scene.arms[1]
    pick, place = goal.configurations
    grasp = task.grasp_in_tcp(goal.alternative)
    # the object frame carried by the TCP lands exactly on the goal pose
    np.testing.assert_allclose(arm.tcp_pose(pick) @ grasp, task.start, atol=2e-3)
    np.testing.assert_allclose(arm.tcp_pose(place) @ grasp, task.goal, atol=2e-3)


def test_reach_bound_is_an_upper_bound(grid2):
    arm = grid2.scene.arms[0]
    anchor, reach = reach_bound(arm)
    q = np.random.default_rng(0).uniform(arm.model.lower, arm.model.upper, (3000, 7))
    d = np.linalg.norm(arm.tcp_pose(q)[:, :3, 3] - anchor, axis=1)
    assert d.max() <= reach + 1e-9


def test_options_are_other_solutions_of_the_same_task(grid2):
    """With options the first goal is the one a single goal would be, and each option also
    touches the dot with the pen vertical, within the joint limits, free of the static
    scene, and is another solution (some joint differs by the separation) from every goal
    kept before it."""
    from core.planning.ik import OPTION_SEPARATION_RAD

    arm = grid2.scene.arms[1]
    solo = CollisionChecker(Scene((arm,), grid2.scene.obstacles), clearance_m=0.001)
    counted = 0
    for i in (0, 7, 15):
        task = grid2.tasks[i]
        one = TaskSolver(grid2.scene, seed=2).solve(task, 1, i)
        many = TaskSolver(grid2.scene, seed=2, options=3).solve(task, 1, i)
        assert one.options == () and len(many.options) <= 2
        np.testing.assert_array_equal(one.configurations[0], many.configurations[0])
        kept = [many.configurations[0]]
        for option in many.options:
            (q,) = option.configurations
            T = arm.tcp_pose(q)
            assert np.linalg.norm(T[:3, 3] - task.point) < POSITION_TOL_M
            assert T[:3, 2] @ np.array([0.0, 0.0, -1.0]) > np.cos(1e-3)
            assert np.all(q >= arm.model.lower - 1e-12) and np.all(q <= arm.model.upper + 1e-12)
            assert [(c.a, c.b) for c in solo.check_configuration([q])] == [("right:tool", "table")]  # the tip
            assert solo.check_configuration([option.approaches[0]]) == []
            assert all(np.abs(q - k).max() > OPTION_SEPARATION_RAD for k in kept)
            kept.append(q)
        counted += len(many.options)
    assert counted > 0  # a 7-joint arm has other ways to touch a dot


def test_the_compiled_ik_takes_the_steps_of_the_numpy_one(bin2, grid2):
    """Full orientation (a grasp, near half a turn from some seeds) and free yaw (a pen):
    the same seeds converge, to the same configurations."""
    from core.model.inverse_kinematics import _solve_target_numpy, solve_target
    from core.model.tasks import ToolTarget
    from core.model.transforms import rot_z

    rng = np.random.default_rng(0)
    down = np.diag([1.0, -1.0, -1.0])
    for sc, free in ((bin2, False), (grid2, True)):
        arm = sc.scene.arms[0]
        seeds = rng.uniform(arm.model.lower, arm.model.upper, (24, arm.model.dof))
        base = arm.base[:3, 3]
        for k, (dx, dy, yaw) in enumerate(((0.4, 0.1, 0.0), (0.5, -0.2, 3.1), (0.3, 0.3, 1.0), (2.0, 0.0, 0.0))):
            target = ToolTarget(base + np.array([dx, dy, 0.1]), rot_z(yaw)[:3, :3] @ down, free)
            for enough in (1, 12):
                a = solve_target(arm, target, seeds, enough=enough)
                b = _solve_target_numpy(arm, target, seeds, enough=enough)
                assert a.shape == b.shape
                np.testing.assert_allclose(a, b, atol=1e-9)
                assert (len(a) > 0) == (k < 3)  # 2 m away: out of reach
