import numpy as np
import pytest

from core.collision.checker import CollisionChecker
from core.model.plan import Plan
from core.model.timing import follow, min_duration, rest_to_rest
from core.motion.static_paths import StaticPaths
from core.motion.strrt import STRRTSettings
from core.planning.ik import TaskSolver
from core.planning.task_planner import PlannerSettings, PlanningError, plan_task
from core.verify.verifier import verify


@pytest.fixture(scope="module")
def g2(grid2):
    return grid2, CollisionChecker(grid2.scene), TaskSolver(grid2.scene, seed=0)


def _occupy(scene, arm, q_goal, t_arrive_hold):
    """arm goes from rest to q_goal as quickly as it can, holds until t_arrive_hold, goes back
    (q_goal: an approach pose, just above a dot, where it blocks the dot without touching it)."""
    a = scene.arms[arm]
    d = float(min_duration(q_goal - a.rest, a.limits))
    t = [0.0, d, t_arrive_hold, t_arrive_hold + d]
    return rest_to_rest(np.array(t), np.vstack([a.rest, q_goal, q_goal, a.rest]), a.limits)


def test_arm_waits_while_the_other_occupies_its_dot(g2):
    sc, chk, solver = g2
    task = sc.tasks[5]
    other = _occupy(sc.scene, 1, solver.solve(task, 1, 5).approaches[0], 3.0)
    plan = Plan.initial(sc.scene).with_arm(1, other)
    out = plan_task(plan, chk, task, solver.solve(task, 0, 5), 0, rng=np.random.default_rng(0),
                    paths=StaticPaths(sc.scene, seed=0))
    (touch,) = [t for k, t in out.record.events if k == "touch"]
    assert touch > 3.0  # the dot is only free once the other arm has left
    rep = verify(out.plan, [task])
    assert rep.ok, rep.summary()
    assert not out.stats.fallback


def test_tree_search_alone_plans_the_wait(g2):
    sc, chk, solver = g2
    task = sc.tasks[5]
    other = _occupy(sc.scene, 1, solver.solve(task, 1, 5).approaches[0], 2.0)
    plan = Plan.initial(sc.scene).with_arm(1, other)
    settings = PlannerSettings(direct_motions=False, strrt=STRRTSettings(max_iterations=3000, improve_iterations=30,
                                                   wall_cap_s=60.0), fallback=False)
    out = plan_task(plan, chk, task, solver.solve(task, 0, 5), 0, rng=np.random.default_rng(3), settings=settings)
    # the tree plans the way to the approach pose and the escape; the ways down and up are straight
    assert out.stats.direct == 2 and out.stats.iterations > 0
    assert out.record.events[0][1] > 2.0
    rep = verify(out.plan, [task])
    assert rep.ok, rep.summary()


def test_four_tasks_alternating_drop_escape_paths_and_verify(g2):
    sc, chk, solver = g2
    plan = Plan.initial(sc.scene)
    rng = np.random.default_rng(0)
    paths = StaticPaths(sc.scene, seed=0)
    t_lb = 0.0
    tasks = [sc.tasks[i] for i in (0, 15, 3, 12)]
    for k, task in enumerate(tasks):
        i = sc.tasks.index(task)
        out = plan_task(plan, chk, task, solver.solve(task, k % 2, i), k % 2, rng=rng, t_min=t_lb, paths=paths)
        assert out.record.finish_s >= t_lb
        assert out.record.start_s == pytest.approx(plan.escape_from[k % 2] or 0.0)
        plan, t_lb = out.plan, out.record.finish_s
    rep = verify(plan, tasks)
    assert rep.ok, rep.summary()
    for r, arm in enumerate(sc.scene.arms):
        np.testing.assert_allclose(plan.trajectories[r].end, arm.rest)  # parked at the end
    assert plan.makespan == pytest.approx(t_lb)


def test_same_seed_same_plan(g2):
    sc, chk, solver = g2
    task = sc.tasks[5]
    other = _occupy(sc.scene, 1, solver.solve(task, 1, 5).approaches[0], 3.0)
    plans = []
    for _ in range(2):
        plan = Plan.initial(sc.scene).with_arm(1, other)
        out = plan_task(plan, chk, task, solver.solve(task, 0, 5), 0, rng=np.random.default_rng(7),
                        paths=StaticPaths(sc.scene, seed=7))
        plans.append(out.plan.trajectories[0])
    np.testing.assert_array_equal(plans[0].times, plans[1].times)
    np.testing.assert_array_equal(plans[0].positions, plans[1].positions)


def test_fallback_parks_waits_and_verifies(g2):
    sc, chk, solver = g2
    task = sc.tasks[5]
    other = _occupy(sc.scene, 1, solver.solve(task, 1, 5).approaches[0], 3.0)
    plan = Plan.initial(sc.scene).with_arm(1, other)
    hopeless = PlannerSettings(direct_motions=False, strrt=STRRTSettings(max_iterations=0))
    out = plan_task(plan, chk, task, solver.solve(task, 0, 5), 0, rng=np.random.default_rng(0), settings=hopeless)
    assert out.stats.fallback and out.record.fallback and "motion" in out.stats.fallback_reason
    assert out.record.events[0][1] > other.end_time  # moved only once the other arm had parked
    rep = verify(out.plan, [task])
    assert rep.ok, rep.summary()
    with pytest.raises(PlanningError) as e:
        plan_task(plan, chk, task, solver.solve(task, 0, 5), 0, rng=np.random.default_rng(0),
                  settings=PlannerSettings(direct_motions=False, strrt=STRRTSettings(max_iterations=0), fallback=False))
    assert e.value.task == task.name and e.value.robot == "left"


def test_goal_blocked_by_a_parked_arm_is_a_clear_error(g2):
    sc, chk, solver = g2
    task = sc.tasks[5]
    a1 = sc.scene.arms[1]
    q1 = solver.solve(task, 1, 5).configurations[0]
    parked_on_dot = follow(np.vstack([a1.rest, q1]), a1.limits)  # never leaves
    plan = Plan.initial(sc.scene).with_arm(1, parked_on_dot)
    with pytest.raises(PlanningError) as e:
        plan_task(plan, chk, task, solver.solve(task, 0, 5), 0, rng=np.random.default_rng(0))
    assert "parked" in e.value.reason and e.value.task == task.name


def test_pick_and_place_carries_the_object_to_its_goal(bin2):
    chk = CollisionChecker(bin2.scene)
    solver = TaskSolver(bin2.scene, seed=0)
    task = bin2.tasks[0]
    plan = Plan.initial(bin2.scene)
    out = plan_task(plan, chk, task, solver.solve(task, 0, 0), 0, rng=np.random.default_rng(0),
                    paths=StaticPaths(bin2.scene, seed=0))
    assert [k for k, _ in out.record.events] == ["pick", "place"]
    m = bin2.scene.object_index(task.object)
    (carry,) = out.plan.objects[m].carries
    np.testing.assert_allclose(carry.place_pose[:3, 3], task.goal[:3, 3], atol=1e-3)
    poses, holder = out.plan.objects_at(np.array([0.0, (carry.t_pick + carry.t_place) / 2, carry.t_place + 1]))
    assert list(holder[:, m]) == [-1, 0, -1]
    rep = verify(out.plan, [task])
    assert rep.ok, rep.summary()


def test_a_blocked_arm_steps_back_along_its_escape_instead_of_going_to_rest(grid2):
    """right stands at dot-14 where left's wrist passes on its way to dot-01: right must leave
    before its next dot is free. It follows its old escape path part way, waits, and goes
    on, arriving above the dot before it could even have reached its rest pose."""
    from core.search.sequence import Problem, pair_seed

    pb = Problem.build(grid2, seed=0)
    name = {t.name: i for i, t in enumerate(grid2.tasks)}
    seq = ((name["dot-04"], 0), (name["dot-14"], 1), (name["dot-01"], 0), (name["dot-15"], 1))
    plan, t_lb = Plan.initial(grid2.scene), 0.0
    for k, (t, r) in enumerate(seq):
        if k == 3:
            escape = plan.trajectories[1]
            t_rest = escape.end_time  # right back at rest along its escape path
        out = plan_task(plan, pb.checker, grid2.tasks[t], pb.reach.goals[(t, r)], r, rng=pair_seed(0, seq[: k + 1]),
                        t_min=t_lb, paths=pb.paths, settings=PlannerSettings(fallback=False))
        plan, t_lb = out.plan, out.record.finish_s
    assert out.record.contacts[0].t0 < t_rest  # above its dot sooner than it could be back at rest
    t = out.record.start_s + 0.05  # right retraces its old escape path at first
    np.testing.assert_allclose(plan.trajectories[1].at(t), escape.at(t), atol=1e-9)
    assert not np.allclose(plan.trajectories[1].at(t), plan.trajectories[1].at(out.record.start_s))
    rep = verify(plan, [grid2.tasks[t] for t, _ in seq])
    assert rep.ok, rep.summary()


def test_motions_are_checked_as_executed_forward_and_backward_in_time(g2):
    """A goal tree grows backward in time: the motion (qa, ta) -> (qb, tb) with tb < ta is
    the same executed move as (qb, tb) -> (qa, ta), and a move quicker than the limits is
    never free."""
    from core.collision.worlds import PlanWorld

    sc, chk, solver = g2
    other = _occupy(sc.scene, 1, solver.solve(sc.tasks[5], 1, 5).approaches[0], 1.5)
    world = PlanWorld(chk, Plan.initial(sc.scene).with_arm(1, other), 0)
    a = sc.scene.arms[0]
    rng = np.random.default_rng(0)
    qa = a.rest + rng.normal(scale=0.3, size=(24, 7))
    qb = qa + rng.normal(scale=0.4, size=(24, 7))
    ta = rng.uniform(0.0, 2.0, 24)
    tb = ta + min_duration(qb - qa, a.limits) * rng.uniform(1.0, 2.0, 24)
    fwd = world.motions_free(qa, ta, qb, tb)
    assert 0 < fwd.sum() < 24  # some blocked by the other arm, some free
    np.testing.assert_array_equal(fwd, world.motions_free(qb, tb, qa, ta))
    quick = ta + min_duration(qb - qa, a.limits) * 0.9
    assert not world.motions_free(qa, ta, qb, quick).any()


def test_a_pick_passes_its_guide_corners_without_stopping_and_verifies(bin2):
    """Rest -> into the bin -> over the wall: the guide's corners are passed at speed (fewer
    rests), sooner than stopping at each, and the plan still verifies."""
    chk = CollisionChecker(bin2.scene)
    solver = TaskSolver(bin2.scene, seed=0)
    task = bin2.tasks[0]
    goal = solver.solve(task, 1, 0)  # the right arm: its guides have corners it can pass
    out = {}
    for nonstop in (False, True):
        out[nonstop] = plan_task(Plan.initial(bin2.scene), chk, task, goal, 1, rng=np.random.default_rng(0),
                                 paths=StaticPaths(bin2.scene, seed=0), settings=PlannerSettings(nonstop=nonstop))
    assert out[False].stats.nonstop == 0 and out[True].stats.nonstop >= 1
    assert out[True].record.finish_s < out[False].record.finish_s - 0.05
    stops = {k: len(o.plan.trajectories[1].rest_knots()) for k, o in out.items()}
    assert stops[True] < stops[False]  # fewer places where the arm comes to rest
    rep = verify(out[True].plan, [task])
    assert rep.ok, rep.summary()


def test_with_a_hover_the_arm_stays_where_it_finished_before_its_escape(g2):
    sc, chk, solver = g2
    task = sc.tasks[5]
    goal = solver.solve(task, 0, 5)
    plain = plan_task(Plan.initial(sc.scene), chk, task, goal, 0, rng=np.random.default_rng(0))
    hover = plan_task(Plan.initial(sc.scene), chk, task, goal, 0, rng=np.random.default_rng(0),
                      settings=PlannerSettings(escape_hover_s=1.0))
    done, tr = hover.record.finish_s, hover.plan.trajectories[0]
    assert done == pytest.approx(plain.record.finish_s) and hover.plan.escape_from[0] == pytest.approx(done)
    held = tr.at(np.linspace(done, done + 1.0, 11))
    np.testing.assert_allclose(held, np.repeat(held[:1], 11, axis=0), atol=1e-12)
    assert not np.allclose(plain.plan.trajectories[0].at(done + 0.5), held[0])  # without it the arm is off home
    np.testing.assert_allclose(tr.end, sc.scene.arms[0].rest)
    rep = verify(hover.plan, [task])
    assert rep.ok, rep.summary()
