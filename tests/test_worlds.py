"""The motion sampling under every timed motion check, and the small helpers around it."""
import json

import numpy as np
import pytest

from core.collision.checker import CollisionChecker
from core.collision.worlds import PlanWorld, SoloWorld, carried_reach, motion_fractions, motion_profiles, moved
from core.model.plan import Plan
from core.model.timing import min_duration, rest_to_rest
from core.motion.shortcut import shortcut
from core.motion.space_time import hold_free

from .toy_world import LIMITS, ToyWorld, path_ok


def _edges(arm, n, rng, stretch=(1.0, 2.0)):
    m = arm.model
    qa = rng.uniform(m.lower, m.upper, (n, m.dof))
    qb = np.clip(qa + rng.normal(scale=0.8, size=qa.shape), m.lower, m.upper)
    dt = min_duration(qb - qa, arm.limits) * rng.uniform(*stretch, n)
    return qa, qb, dt


@pytest.mark.parametrize("resolution", [0.01, 0.0025])
def test_checked_instants_are_no_further_apart_than_the_resolution(grid2, resolution):
    """Between consecutive checked instants of a timed motion, no point of the arm's
    geometry moves more than the resolution (measured with FK; 2% for the curvature
    between the coarse points the refinement measures)."""
    arm = grid2.scene.arms[0]
    qa, qb, dt = _edges(arm, 120, np.random.default_rng(0))
    prof, feasible = motion_profiles(qa, np.zeros(len(qa)), qb, dt, arm.limits)
    assert feasible.all()
    lever, radii = carried_reach(arm)
    e, u, s = motion_fractions(arm.fk, lever, radii, qa, qb, resolution, prof=prof)
    for k in range(len(qa)):
        uk, sk = u[e == k], s[e == k]
        assert np.all(np.diff(uk) > 0) and uk[-1] == pytest.approx(1.0) and sk[-1] == pytest.approx(1.0)
        np.testing.assert_allclose(sk, prof.evaluate(np.full(len(uk), k), uk))  # the profile's own s(u)
        path = qa[k] + np.concatenate([[0.0], sk])[:, None] * (qb[k] - qa[k])
        assert moved(arm.fk(path), radii).max() <= resolution * 1.02


def test_motions_quicker_than_the_limits_are_not_feasible(grid2):
    arm = grid2.scene.arms[0]
    qa, qb, dt = _edges(arm, 20, np.random.default_rng(1))
    _, ok = motion_profiles(qa, np.zeros(20), qb, dt, arm.limits)
    quickest = min_duration(qb - qa, arm.limits)
    _, quick = motion_profiles(qa, np.zeros(20), qb, quickest * 0.99, arm.limits)
    _, frozen = motion_profiles(qa, np.ones(20), qb, np.ones(20), arm.limits)  # ta == tb: a frozen world
    assert ok.all() and not quick.any() and frozen.all()


def test_moved_is_origin_shift_plus_radius_times_angle():
    P = np.tile(np.eye(4), (2, 2, 1, 1))
    P[1, 0, :3, 3] = [0.3, 0.4, 0.0]  # link 0 shifts by 0.5
    c, s = np.cos(0.2), np.sin(0.2)
    P[1, 1, :3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]  # link 1 turns by 0.2 rad
    assert moved(P, np.array([0.0, 1.0]))[0] == pytest.approx(0.5)
    assert moved(P, np.array([0.0, 3.0]))[0] == pytest.approx(0.6)


def test_carried_reach_grows_with_the_object(bin2):
    arm, obj = bin2.scene.arms[0], bin2.scene.objects[0]
    lever, radii = carried_reach(arm)
    grasp = np.eye(4)
    grasp[2, 3] = 0.1
    lever_c, radii_c = carried_reach(arm, obj, grasp)
    reach = 0.1 + np.linalg.norm(obj.size) / 2
    assert np.all(lever_c >= lever + reach) and radii_c[arm.tcp_link] >= reach
    assert np.array_equal(np.delete(radii_c, arm.tcp_link), np.delete(radii, arm.tcp_link))


def test_plan_world_and_solo_world_agree_when_the_other_arm_is_far(grid2):
    """With the other arm parked out of the way, a motion is free among the plan exactly when
    it is free in the static scene alone."""
    checker = CollisionChecker(grid2.scene)
    world = PlanWorld(checker, Plan.initial(grid2.scene), 0)
    solo = SoloWorld(grid2.scene, 0)
    arm = grid2.scene.arms[0]
    rng = np.random.default_rng(3)
    m = arm.model
    qa = np.broadcast_to(arm.rest, (40, m.dof)).copy()
    qb = np.clip(qa + rng.normal(scale=0.5, size=qa.shape), m.lower, m.upper)
    free_plan = world.motions_free(qa, np.zeros(40), qb, np.zeros(40))
    free_solo = solo.motions_free(qa, np.zeros(40), qb, np.zeros(40))
    assert 0 < free_solo.sum() < 40  # some run into the table
    assert np.array_equal(free_plan <= free_solo, np.ones(40, bool))  # the other arm only adds obstacles


def test_the_first_free_timed_group_is_the_one_motions_free_would_pick(grid2):
    """Departures along a path, as direct motions try them: the first group (a candidate's
    motions) free by `motions_free` is the one `first_free_timed` names; motions too quick
    for the joint limits are never free in either."""
    checker = CollisionChecker(grid2.scene)
    arm = grid2.scene.arms[0]
    m = arm.model
    other = rest_to_rest(np.array([0.0, 1.0]), np.vstack([grid2.scene.arms[1].rest, grid2.scene.arms[1].rest
                                                           + np.array([0.8, 0.6, 0.0, 0.6, 0.0, 0.0, 0.0])]),
                         grid2.scene.arms[1].limits)
    world = PlanWorld(checker, Plan.initial(grid2.scene).with_arm(1, other), 0)
    rng = np.random.default_rng(8)
    for _ in range(12):
        C = int(rng.integers(2, 7))
        qa = np.clip(arm.rest + rng.normal(scale=0.4, size=(C, 2, m.dof)), m.lower, m.upper)
        qb = np.clip(qa + rng.normal(scale=0.5, size=qa.shape), m.lower, m.upper)
        ta = rng.uniform(0.0, 1.5, (C, 2))
        tb = ta + min_duration(qb - qa, arm.limits) * rng.choice([0.5, 1.0, 1.5], (C, 2))
        flat = [x.reshape(-1, *x.shape[2:]) for x in (qa, ta, qb, tb)]
        free = world.motions_free(*flat).reshape(C, 2).all(axis=1)
        expect = int(np.argmax(free)) if free.any() else -1
        assert world.first_free_timed(*flat, [(2 * c, 2 * c + 1) for c in range(C)]) == expect


def test_hold_free_sees_an_obstacle_arriving_during_the_dwell():
    w = ToyWorld([(4.5, 5.5, 4.5, 5.5, 3.0, 4.0)], horizon=4.0)
    q = np.array([5.0, 5.0])
    assert hold_free(w, q, 1.0, hold_s=1.5)
    assert not hold_free(w, q, 1.0, hold_s=2.5)
    assert not hold_free(w, q, 1.0, forever=True)
    assert hold_free(w, q, 4.0, forever=True)


def test_shortcut_never_arrives_later_and_stays_feasible():
    w = ToyWorld([(4.5, 5.5, -1.0, 8.0, 0.0, 1e9)], horizon=0.0)  # a wall with a gap above y = 8
    # a detour with needless zig-zags through the gap, each move slower than it needs to be
    q = np.array([[1.0, 5.0], [2.0, 9.0], [3.0, 6.0], [4.0, 8.5], [6.0, 8.5], [7.0, 6.0], [9.0, 5.0]])
    t = np.concatenate([[0.0], np.cumsum(2.0 * min_duration(np.diff(q, axis=0), LIMITS))])
    assert path_ok(w, t, q)
    goal_ok = (lambda t_arr: bool(w.states_free(q[-1][None], np.array([t_arr]))[0]))
    t2, q2 = shortcut(w, t, q, LIMITS, rng=np.random.default_rng(0), iterations=60, goal_valid=goal_ok)
    assert path_ok(w, t2, q2)
    np.testing.assert_array_equal(q2[0], q[0])
    np.testing.assert_array_equal(q2[-1], q[-1])
    assert t2[0] == t[0] and t2[-1] < t[-1] - 1.0 and len(t2) < len(t)


def test_shortcut_respects_the_earliest_arrival():
    w = ToyWorld([], horizon=0.0)
    q = np.array([[1.0, 5.0], [5.0, 5.0], [9.0, 5.0]])
    t = np.array([0.0, 10.0, 20.0])
    t2, _ = shortcut(w, t, q, LIMITS, rng=np.random.default_rng(1), iterations=20, t_min=15.0,
                     goal_valid=lambda _: True)
    assert t2[-1] >= 15.0 and t2[-1] < 20.0


def test_plan_round_trips_through_plan_json(grid2, tmp_path):
    from core.io.export import plan_from_dict, plan_to_dict
    from core.model.plan import TaskRecord

    arm = grid2.scene.arms[0]
    q = arm.rest + 0.2
    d = float(min_duration(q - arm.rest, arm.limits))
    tr = rest_to_rest(np.array([0.5, 0.5 + d, 0.7 + d, 0.7 + 2 * d]), np.vstack([arm.rest, q, q, arm.rest]),
                      arm.limits)
    plan = Plan.initial(grid2.scene).with_arm(0, tr, escape_from=0.7 + d,
                                              task=TaskRecord("dot-00", "left", 0.0, 0.7 + d, (("touch", 0.5 + d),)))
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(plan_to_dict(plan)))
    back = plan_from_dict(grid2.scene, json.loads(path.read_text()))
    for a, b in zip(plan.trajectories, back.trajectories):
        for name in ("times", "positions", "velocities", "accelerations"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert back.tasks == plan.tasks and back.escape_from == plan.escape_from
    t = np.linspace(0, 3, 301)
    np.testing.assert_array_equal(np.stack(plan.configurations_at(t)), np.stack(back.configurations_at(t)))


def test_coarse_to_fine_edges_give_the_same_verdicts_for_fewer_samples():
    from core.collision.edges import edges_free

    rng = np.random.default_rng(3)
    for _ in range(50):
        n = int(rng.integers(1, 12))
        counts = rng.integers(1, 40, n)
        edge = np.repeat(np.arange(n), counts)
        rng.shuffle(edge)  # samples of a motion need not be contiguous
        free = rng.random(len(edge)) > rng.choice([0.0, 0.02, 0.3])
        asked = []

        def free_at(i):
            asked.append(np.asarray(i))
            return free[i]

        ok = edges_free(edge, n, free_at)
        expect = np.ones(n, bool)
        np.logical_and.at(expect, edge, free)
        assert np.array_equal(ok, expect)
        seen = np.concatenate(asked)
        assert len(seen) == len(np.unique(seen))  # no sample checked twice
        # every sample of a free motion was checked; a blocked one stopped after its coarse pass
        for e in range(n):
            mine = np.flatnonzero(edge == e)
            if expect[e]:
                assert np.isin(mine, seen).all()
    # a motion blocked at its start costs its coarse samples only: 0, 8, 16, 24, 32 and the last
    asked = []
    free = np.ones(40, bool)
    free[0] = False
    assert not edges_free(np.zeros(40, np.int64), 1, lambda i: asked.append(i) or free[i])[0]
    assert sorted(np.concatenate(asked).tolist()) == [0, 8, 16, 24, 32, 39]
    # a motion already known blocked costs nothing
    asked = []
    edge = np.repeat([0, 1], 20)
    ok = edges_free(edge, 2, lambda i: asked.append(i) or np.ones(len(i), bool), known=np.array([False, True]))
    assert ok.tolist() == [False, True] and set(np.concatenate(asked).tolist()) == set(range(20, 40))




def test_the_first_free_group_is_the_one_a_full_check_would_pick_and_the_groups_after_it_go_unchecked():
    from core.collision.edges import first_free

    rng = np.random.default_rng(5)
    for _ in range(60):
        n = 2 * int(rng.integers(1, 9))
        counts = rng.integers(1, 40, n)
        edge = np.repeat(np.arange(n), counts)
        rng.shuffle(edge)
        free = rng.random(len(edge)) > rng.choice([0.0, 0.01, 0.05, 0.3])
        groups = [(j, n // 2 + j) for j in rng.permutation(n // 2)]  # a polish's candidates: two motions each
        asked = []

        def free_at(i):
            asked.append(np.asarray(i))
            return free[i]

        got = first_free(edge, n, free_at, groups)
        whole = np.ones(n, bool)
        np.logical_and.at(whole, edge, free)
        expect = next((i for i, g in enumerate(groups) if whole[list(g)].all()), -1)
        assert got == expect
        seen = np.concatenate(asked) if asked else np.zeros(0, np.int64)
        assert len(seen) == len(np.unique(seen))  # no sample checked twice
        if got >= 0:  # the groups after the one taken: their coarse samples at most
            later = [e for g in groups[got + 1:] for e in g if e not in groups[got]]
            for e in later:
                mine = np.flatnonzero(edge == e)
                assert np.isin(mine, seen).sum() <= -(-len(mine) // 8) + 1
def test_the_compiled_motion_bound_is_the_numpy_one(bin2):
    """How far an arm's geometry moves between samples, compiled and in numpy, on random short
    motions: the same up to the order of the sums (it only sets how densely motions are sampled)."""
    from core.collision.worlds import _moved_numpy

    arm = bin2.scene.arms[0]
    rng = np.random.default_rng(4)
    for _ in range(50):
        qa = rng.uniform(arm.model.lower, arm.model.upper)
        P = arm.fk(qa + np.linspace(0, 1, int(rng.integers(2, 30)))[:, None] * rng.normal(size=arm.model.dof) * 0.1)
        np.testing.assert_allclose(moved(P, arm.model.link_radii), _moved_numpy(P, arm.model.link_radii),
                                   rtol=0, atol=1e-12)
