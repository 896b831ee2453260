import numpy as np

from core.model.limits import JointLimits
from core.model.timing import path_times
from core.motion.static_paths import StaticPaths
from core.motion.static_planner import StaticSettings, plan_static

from .toy_world import ToyWorld

GAP = [(4.5, 5.5, -1.0, 8.0, 0.0, 1e9), (4.5, 5.5, 9.0, 11.0, 0.0, 1e9)]


def test_rrt_connect_goes_through_the_gap():
    w = ToyWorld(GAP, horizon=0.0)
    p = plan_static(w, 0.0, np.array([1.0, 5.0]), np.array([9.0, 5.0]), np.zeros(2), np.full(2, 10.0),
                    np.random.default_rng(0))
    assert p is not None
    np.testing.assert_allclose(p[0], [1, 5])
    np.testing.assert_allclose(p[-1], [9, 5])
    assert w.motions_free(p[:-1], np.zeros(len(p) - 1), p[1:], np.zeros(len(p) - 1)).all()
    quick = JointLimits(np.ones(2), np.full(2, 1e3), np.full(2, 1e6))
    t = path_times(p, quick, 2.0)
    assert t[0] == 2.0 and np.all(np.diff(t) > 0)
    np.testing.assert_allclose(np.diff(t), np.abs(np.diff(p, axis=0)).max(axis=1), rtol=0.01)  # ~ at full speed
    t_acc = path_times(p, JointLimits(np.ones(2), np.full(2, 2.0), np.full(2, 20.0)), 2.0)
    assert t_acc[-1] > t[-1]  # ramps take time


def test_walled_in_returns_none():
    w = ToyWorld([(4.5, 5.5, -1.0, 11.0, 0.0, 1e9)], horizon=0.0)
    s = plan_static(w, 0.0, np.array([1.0, 5.0]), np.array([9.0, 5.0]), np.zeros(2), np.full(2, 10.0),
                    np.random.default_rng(0), StaticSettings(
                        max_iterations=200))
    assert s is None


def test_cached_paths_do_not_depend_on_call_order(bin2):
    from core.planning.ik import TaskSolver

    solver = TaskSolver(bin2.scene, seed=0)
    a = bin2.scene.arms[0]
    goals = [solver.solve(bin2.tasks[i], 0, i).configurations[0] for i in (0, 1)]
    one, two = StaticPaths(bin2.scene, seed=4), StaticPaths(bin2.scene, seed=4)
    p1 = [one.path(0, a.rest, g) for g in goals]
    p2 = [two.path(0, a.rest, g) for g in reversed(goals)][::-1]
    assert all(p is not None and len(p) >= 2 for p in p1 + p2)  # found, so there is something to compare
    for x, y in zip(p1, p2):
        np.testing.assert_array_equal(x, y)
    assert one.path(0, a.rest, goals[0]) is p1[0] and one.hits == 1
