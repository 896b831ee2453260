import numpy as np

from core.motion.ompl_bridge import plan_space_time_ompl, plan_static_ompl
from core.motion.query import SpaceTimeQuery

from .toy_world import LIMITS, ToyWorld, path_ok

DOOR = [(4.5, 5.5, -1.0, 11.0, 0.0, 7.0)]


def test_ompl_rrt_in_space_time_respects_the_door():
    w = ToyWorld(DOOR, horizon=7.0)
    q = SpaceTimeQuery(np.array([1.0, 5.0]), 0.0, np.array([9.0, 5.0]), LIMITS, np.zeros(2), np.full(2, 10.0))
    res = plan_space_time_ompl(w, q, time_limit_s=10.0)
    assert res.ok, res.reason
    assert path_ok(w, res.times, res.positions)  # every edge a feasible rest-to-rest move
    assert res.arrival_s >= 11.5 - 1e-6


def test_ompl_rrt_connect_static():
    w = ToyWorld([(4.5, 5.5, -1.0, 8.0, 0.0, 1e9)], horizon=0.0)
    p = plan_static_ompl(w, 0.0, np.array([1.0, 5.0]), np.array([9.0, 5.0]), np.zeros(2), np.full(2, 10.0))
    assert p is not None
    assert w.motions_free(p[:-1], np.zeros(len(p) - 1), p[1:], np.zeros(len(p) - 1)).all()
