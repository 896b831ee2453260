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


def test_quickest_static_is_quicker_than_one_rrt_run_and_free():
    from core.motion.static_planner import quickest_static

    from .toy_world import LIMITS

    w = ToyWorld([(4.5, 5.5, -1.0, 8.0, 0.0, 1e9)], horizon=0.0)  # over a wall
    qa, qb, lo, hi = np.array([1.0, 1.0]), np.array([9.0, 1.0]), np.zeros(2), np.full(2, 10.0)
    one = [plan_static(w, 0.0, qa, qb, lo, hi, np.random.default_rng(s)) for s in range(4)]
    best = quickest_static(w, 0.0, qa, qb, lo, hi, np.random.default_rng(0), LIMITS)
    np.testing.assert_allclose(best[[0, -1]], [qa, qb])
    assert w.motions_free(best[:-1], np.zeros(len(best) - 1), best[1:], np.zeros(len(best) - 1)).all()
    assert path_times(best, LIMITS)[-1] < min(path_times(p, LIMITS)[-1] for p in one) - 0.5
    # the first of its runs, polished: never slower than that run
    none = quickest_static(w, 0.0, qa, qb, lo, hi, np.random.default_rng(0), LIMITS,
                           StaticSettings(restarts=1, polish_iterations=0))
    assert path_times(best, LIMITS)[-1] <= path_times(none, LIMITS)[-1]


def test_a_path_planned_without_objects_serves_every_layout_it_is_free_in(bin2):
    from core.planning.ik import TaskSolver

    solver = TaskSolver(bin2.scene, seed=0)
    a = bin2.scene.arms[0]
    goal = solver.solve(bin2.tasks[0], 0, 0).configurations[0]
    paths = StaticPaths(bin2.scene, seed=0)
    bare = paths.path(0, a.rest, goal)
    resting = tuple(o.pose for o in bin2.scene.objects)
    # every cube where it starts, but the one to be picked (the planner leaves that out)
    layout = tuple(None if m == bin2.scene.object_index(bin2.tasks[0].object) else p for m, p in enumerate(resting))
    assert paths.path(0, a.rest, goal, None, layout) is bare and paths.planned == 1
    # a cube where the hand passes a third of the way along the bare path: a path of its own
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(bare, axis=0), axis=1))])
    k = min(int(np.searchsorted(cum, cum[-1] / 3)) - 1, len(bare) - 2)
    q = bare[k] + (cum[-1] / 3 - cum[k]) / (cum[k + 1] - cum[k]) * (bare[k + 1] - bare[k])
    blocked = tuple(a.tcp_pose(q) if m == 0 else None for m in range(len(resting)))
    own = paths.path(0, a.rest, goal, None, blocked)
    assert own is not None and own is not bare and paths.planned == 2
    w = paths.world(0, None, blocked)
    assert w.motions_free(own[:-1], None, own[1:], None).all()
    assert not w.motions_free(bare[:-1], None, bare[1:], None).all()
    # more cubes that the bare path misses: the path planned among just the one it hits serves
    more = tuple(blocked[0] if m == 0 else (resting[m] if m >= 4 else None) for m in range(len(resting)))
    wm = paths.world(0, None, more)
    assert wm.motions_free(own[:-1], None, own[1:], None).all()
    assert paths.path(0, a.rest, goal, None, more) is own and paths.planned == 2
    # the same answers asked in another order
    other = StaticPaths(bin2.scene, seed=0)
    np.testing.assert_array_equal(other.path(0, a.rest, goal, None, more), own)
    np.testing.assert_array_equal(other.path(0, a.rest, goal, None, blocked), own)
    np.testing.assert_array_equal(other.path(0, a.rest, goal, None, layout), bare)


def test_a_one_off_path_and_the_polished_one_do_not_depend_on_which_came_first(bin2):
    from core.planning.ik import TaskSolver

    a = bin2.scene.arms[0]
    goal = TaskSolver(bin2.scene, seed=0).solve(bin2.tasks[0], 0, 0).configurations[0]
    one, two = StaticPaths(bin2.scene, seed=0), StaticPaths(bin2.scene, seed=0)
    quick1, full1 = one.path(0, a.rest, goal, one_off=True), one.path(0, a.rest, goal)
    full2, quick2 = two.path(0, a.rest, goal), two.path(0, a.rest, goal, one_off=True)
    np.testing.assert_array_equal(quick1, quick2)
    np.testing.assert_array_equal(full1, full2)
    assert path_times(full1, a.limits)[-1] < path_times(quick1, a.limits)[-1]  # the polish did something


def test_paths_shared_between_processes_are_taken_not_planned_again(bin2):
    """What one search worker planned, another takes from the shared store: the same path,
    nothing planned; a store whose process is gone is dropped and the path planned here."""
    import multiprocessing as mp

    from core.planning.ik import TaskSolver

    a = bin2.scene.arms[0]
    goal = TaskSolver(bin2.scene, seed=0).solve(bin2.tasks[0], 0, 0).configurations[0]
    manager = mp.get_context("fork").Manager()
    store = manager.dict()
    one, two = StaticPaths(bin2.scene, seed=0), StaticPaths(bin2.scene, seed=0)
    one.share(store)
    two.share(store)
    mine = one.path(0, a.rest, goal)
    theirs = two.path(0, a.rest, goal)
    assert one.planned == 1 and two.planned == 0 and two.shared_hits == 1
    np.testing.assert_array_equal(mine, theirs)
    manager.shutdown()
    three = StaticPaths(bin2.scene, seed=0)
    three.share(store)
    np.testing.assert_array_equal(three.path(0, a.rest, goal), mine)
    assert three.planned == 1 and three.shared is None


def test_over_a_bin_wall_the_lifted_guides_answer_without_a_tree_search(bin2, monkeypatch):
    """From a cube in one bin to its place in the other, the straight move runs into the
    walls; lifting both ends straight up gives a free way over them, so no RRT is grown,
    and the path (polished from the guide) is free at the final step and no slower than
    the guide it started from."""
    from core.motion import static_planner
    from core.motion.static_paths import LIFT_HEIGHTS_M
    from core.planning.ik import TaskSolver

    a = bin2.scene.arms[0]
    goal = TaskSolver(bin2.scene, seed=0).solve(bin2.tasks[0], 0, 0)
    pick, place = goal.approaches
    paths = StaticPaths(bin2.scene, seed=0, clearance_m=0.005)
    world = paths.world(0)
    assert not world.motions_free(pick[None], None, place[None], None)[0]
    lifted = paths.lifted(0, pick)
    assert len(lifted) == len(LIFT_HEIGHTS_M) and all(q is not None for q in lifted)
    z = a.tcp_pose(np.vstack([pick, *lifted]))[:, 2, 3]
    np.testing.assert_allclose(z[1:] - z[0], LIFT_HEIGHTS_M, atol=1e-3)
    guides = paths.guides(0, pick, place)
    assert guides and all(np.array_equal(g[0], pick) and np.array_equal(g[-1], place) for g in guides)

    def no_tree(*args, **kwargs):
        raise AssertionError("a tree search was started")

    monkeypatch.setattr(static_planner, "plan_static", no_tree)
    p = paths.path(0, pick, place)
    assert p is not None and len(p) >= 3
    fine = paths.world(0, resolution_m=paths.final_resolution_m)
    assert fine.motions_free(p[:-1], None, p[1:], None).all()
    free = [g for g in guides if world.motions_free(g[:-1], None, g[1:], None).all()]
    assert path_times(p, a.limits)[-1] <= min(path_times(g, a.limits)[-1] for g in free) + 1e-9


def test_the_objects_a_path_runs_into_are_those_that_block_it_each_alone(bin2):
    from core.planning.ik import TaskSolver

    a = bin2.scene.arms[0]
    goal = TaskSolver(bin2.scene, seed=0).solve(bin2.tasks[0], 0, 0).configurations[0]
    paths = StaticPaths(bin2.scene, seed=0)
    bare = paths.path(0, a.rest, goal)
    resting = tuple(o.pose for o in bin2.scene.objects)
    # cubes where the hand passes a third and half of the way, the others where they start
    on_path = {0: 1 / 3, 1: 1 / 2}
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(bare, axis=0), axis=1))])

    def hand_at(f):
        k = min(int(np.searchsorted(cum, cum[-1] * f)) - 1, len(bare) - 2)
        return a.tcp_pose(bare[k] + (cum[-1] * f - cum[k]) / (cum[k + 1] - cum[k]) * (bare[k + 1] - bare[k]))

    layout = tuple(hand_at(on_path[m]) if m in on_path else resting[m] for m in range(len(resting)))
    hit = paths._blocking(0, None, layout, bare)
    alone = [not paths._free(0, None, tuple(x if k == m else None for k, x in enumerate(layout)), bare)
             for m in range(len(layout))]
    assert [x is not None for x in hit] == alone
    assert alone[0] and alone[1]
    assert paths._blocking(0, None, tuple(None for _ in layout), bare) is None
