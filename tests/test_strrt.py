import numpy as np

from core.model.timing import min_duration
from core.motion.planner import plan_motion
from core.motion.query import SpaceTimeQuery
from core.motion.strrt import STRRTSettings, STRRTStar

from .toy_world import LIMITS, ToyWorld, path_ok

LO, HI = np.array([0.0, 0.0]), np.array([10.0, 10.0])
# a full-height wall between start and goal that vanishes at t = 7 s
DOOR = [(4.5, 5.5, -1.0, 11.0, 0.0, 7.0)]
# a wall with a permanent gap at y in (8, 9)
GAP = [(4.5, 5.5, -1.0, 8.0, 0.0, 1e9), (4.5, 5.5, 9.0, 11.0, 0.0, 1e9)]


def query(**kw):
    base = dict(q_start=np.array([1.0, 5.0]), t_start=0.0, q_goal=np.array([9.0, 5.0]), limits=LIMITS, lower=LO,
                upper=HI)
    base.update(kw)
    return SpaceTimeQuery(**base)


def test_direct_motion_when_nothing_is_in_the_way():
    w = ToyWorld([], horizon=0.0)
    res = plan_motion(w, query(), np.random.default_rng(0))
    assert res.ok and res.direct
    # 8 at speed 1, plus the ramps at both ends
    assert res.arrival_s == min_duration(np.array([8.0, 0.0]), LIMITS)
    assert 8.0 < res.arrival_s < 8.5


def test_waits_for_the_door_with_direct_motions():
    w = ToyWorld(DOOR, horizon=7.0)
    res = plan_motion(w, query(), np.random.default_rng(0))
    assert res.ok and path_ok(w, res.times, res.positions)
    assert 11.5 + 0.125 - 1e-6 <= res.arrival_s <= 12.5  # 4.5 left at the door, plus the slow-down


def test_tree_search_alone_waits_for_the_door():
    w = ToyWorld(DOOR, horizon=7.0)
    settings = STRRTSettings(max_iterations=3000, improve_iterations=300, range=3.0)
    res = STRRTStar(w, settings).solve(query(), np.random.default_rng(1))
    assert res.ok and not res.direct and res.solutions >= 1
    assert path_ok(w, res.times, res.positions)
    assert res.arrival_s >= 11.5 + 0.125 - 1e-6  # nothing can cross before the door opens
    assert res.arrival_s < 20.0


def test_tree_search_finds_the_gap_and_improves():
    w = ToyWorld(GAP, horizon=0.0)
    settings = STRRTSettings(max_iterations=4000, improve_iterations=400, range=3.0)
    res = STRRTStar(w, settings).solve(query(), np.random.default_rng(2))
    assert res.ok and path_ok(w, res.times, res.positions)
    y_at_wall = np.interp(5.0, res.positions[:, 0], res.positions[:, 1])
    assert 8.0 < y_at_wall < 9.0
    # the optimum goes (1,5) -> (4.5,8) -> (5.5,8) -> (9,5): 3.5 + 1 + 3.5 = 8 s (L-inf metric)
    assert res.arrival_s < 16.0
    # ...and improves: later solutions arrive earlier than the first one
    assert res.solutions >= 2 and res.arrival_s < res.first_arrival_s - 0.1, (res.solutions, res.first_arrival_s)


def test_respects_the_lower_bound_on_arrival_and_the_hold():
    w = ToyWorld([(8.5, 9.5, 4.5, 5.5, 12.0, 13.0)], horizon=13.0)  # the goal is occupied 12-13 s
    res = plan_motion(w, query(t_min=11.5, hold_s=1.0), np.random.default_rng(0))
    assert res.ok and path_ok(w, res.times, res.positions)
    t = res.arrival_s
    assert t >= 11.5 and (t >= 13.0 or t + 1.0 < 12.0)


def test_escape_goal_must_stay_free_forever():
    # the goal is swept at t in [9, 9.5]; an arrival before that would be hit while parked
    w = ToyWorld([(8.5, 9.5, 4.5, 5.5, 9.0, 9.5)], horizon=9.5)
    res = plan_motion(w, query(hold_forever=True), np.random.default_rng(0))
    assert res.ok and res.arrival_s >= 9.5


def test_invalid_start_and_goal_are_named():
    w = ToyWorld([(0.5, 1.5, 4.5, 5.5, 0.0, 1e9)], horizon=0.0)
    res = plan_motion(w, query(), np.random.default_rng(0))
    assert res.status == "invalid-start" and "start" in res.reason
    w = ToyWorld([(8.5, 9.5, 4.5, 5.5, 0.0, 1e9)], horizon=0.0)
    res = plan_motion(w, query(), np.random.default_rng(0))
    assert res.status == "invalid-goal" and "goal" in res.reason


def test_same_seed_same_path():
    w = ToyWorld(GAP, horizon=0.0)
    s = STRRTSettings(max_iterations=2000, improve_iterations=100, range=3.0)
    a = STRRTStar(w, s).solve(query(), np.random.default_rng(5))
    b = STRRTStar(w, s).solve(query(), np.random.default_rng(5))
    np.testing.assert_array_equal(a.times, b.times)
    np.testing.assert_array_equal(a.positions, b.positions)


def test_gives_up_within_its_budget_when_walled_in():
    w = ToyWorld([(4.5, 5.5, -1.0, 11.0, 0.0, 1e9)], horizon=0.0)
    s = STRRTSettings(max_iterations=300)
    res = STRRTStar(w, s).solve(query(), np.random.default_rng(0))
    assert res.status == "no-solution" and res.iterations <= 300
