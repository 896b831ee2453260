"""Non-stop passage through waypoints: the ruckig-timed chain (`core.model.passage`) and the
planner's use of it (`core.motion.nonstop`): within every limit, through every waypoint,
sooner than stopping, and only where the motion as executed is free."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.model.passage import pass_through, through_velocities
from core.model.timing import follow, path_times
from core.motion.nonstop import nonstop_leg, runs
from core.motion.space_time import hold_free
from tests.test_timing import PANDA
from tests.toy_world import LIMITS, ToyWorld

LOWER, UPPER = np.full(7, -2.8), np.full(7, 2.8)


def _within_limits(traj, limits, lower, upper):
    assert np.all(traj.peak_speed() <= limits.velocity * (1 + 1e-9))
    assert np.all(traj.peak_acceleration() <= limits.acceleration * (1 + 1e-9))
    assert np.all(traj.peak_jerk() <= limits.jerk * (1 + 1e-6))
    q = traj.at(np.linspace(traj.start_time, traj.end_time, 2001))
    assert np.all(q >= lower - 1e-9) and np.all(q <= upper + 1e-9)


def _passes(traj, path):
    """Every waypoint is a knot position of the trajectory, in order."""
    k = 0
    for p in path:
        hits = np.flatnonzero(np.abs(traj.positions[k:] - p).max(axis=1) < 1e-9)
        assert len(hits), f"waypoint {p} is never reached"
        k += int(hits[0])


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(3, 6), st.sampled_from([0.5, 1.0, 2.0]))
def test_pass_through_is_within_every_limit_and_reaches_every_waypoint(seed, k, scale):
    path = np.random.default_rng(seed).uniform(-1.0, 1.0, (k, 7))
    v = through_velocities(path, PANDA, scale)
    assert np.all(v[0] == 0) and np.all(v[-1] == 0) and np.all(np.abs(v) <= PANDA.velocity)
    traj = pass_through(path, v, PANDA, LOWER, UPPER, t0=1.5)
    assert traj is not None and traj.start_time == 1.5
    _within_limits(traj, PANDA, LOWER, UPPER)
    _passes(traj, path)
    assert np.allclose(traj.start, path[0]) and np.allclose(traj.end, path[-1])


def test_through_velocity_is_zero_where_a_joint_turns():
    path = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]])
    v = through_velocities(path, LIMITS)
    assert v[1, 0] > 0 and v[1, 1] == 0


def test_a_bent_chain_is_quicker_without_stopping():
    path = np.array([[0.0, 0.0, 0.0], [0.4, 0.2, 0.1], [0.9, 0.6, 0.1], [1.3, 0.7, 0.3]])
    lim = PANDA.__class__(PANDA.velocity[:3], PANDA.acceleration[:3], PANDA.jerk[:3])
    stop = follow(path, lim)
    go = pass_through(path, through_velocities(path, lim, 2.0), lim, LOWER[:3], UPPER[:3])
    assert go.end_time < 0.85 * stop.end_time


# ---------------------------------------------------------------------- the planner's use
PATH = np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 1.5], [3.0, 1.6]])
LO, HI = np.full(2, -10.0), np.full(2, 10.0)


def _timed(path=PATH, t0=0.0):
    return path_times(path, LIMITS, t0), path


def _free_as_sampled(world, traj):
    t = np.linspace(traj.start_time, traj.end_time, 4001)
    return bool(world.states_free(traj.at(t), t).all())


def _final(world, hold_s=0.0):
    """The caller's final check of a candidate leg: densely sampled, the goal's hold included."""
    return lambda leg: _free_as_sampled(world, leg) and hold_free(world, leg.end, leg.end_time, hold_s)


def test_runs_are_back_to_back_quickest_moves():
    t, q = _timed()
    assert runs(t, q, LIMITS) == [(0, 3)]
    # a wait at the second waypoint splits the run (one move before it: no run); a slowed
    # last move ends it
    t2 = np.concatenate([t[:2], t[1:2] + 0.5, t[2:] + 0.5])
    q2 = np.vstack([q[:2], q[1:2], q[2:]])
    assert runs(t2, q2, LIMITS) == [(2, 4)]
    t3 = t.copy()
    t3[-1] += 0.2
    assert runs(t3, q, LIMITS) == [(0, 2)]


def test_nonstop_leg_is_sooner_and_free_among_moving_walls():
    world = ToyWorld([(1.4, 1.6, -5.0, 0.3, 0.0, 20.0)])  # a wall below the second move
    t, q = _timed()
    assert world.motions_free(q[:-1], t[:-1], q[1:], t[1:]).all()
    leg = nonstop_leg(world, _final(world), t, q, LIMITS, LO, HI)
    assert leg is not None and leg.end_time < t[-1] - 0.1
    assert leg.start_time == t[0] and np.allclose(leg.start, q[0]) and np.allclose(leg.end, q[-1])
    _passes(leg, q)
    _within_limits(leg, LIMITS, LO, HI)
    assert _free_as_sampled(world, leg)


def test_nonstop_leg_respects_the_earliest_arrival_and_the_hold():
    world = ToyWorld([])
    t, q = _timed()
    early = nonstop_leg(world, _final(world), t, q, LIMITS, LO, HI)
    t_min = (early.end_time + t[-1]) / 2
    leg = nonstop_leg(world, _final(world), t, q, LIMITS, LO, HI, t_min=t_min)
    assert leg is not None and t_min - 1e-9 <= leg.end_time < t[-1]
    # the goal is taken until just before the planned arrival: arriving any sooner is not allowed
    g = q[-1]
    blocked = ToyWorld([(g[0] - 0.01, g[0] + 0.01, g[1] - 0.01, g[1] + 0.01, 0.0, t[-1] - 1e-3)])
    assert nonstop_leg(blocked, _final(blocked), t, q, LIMITS, LO, HI) is None
    # taken again right after the sooner arrival: the dwell there would collide
    later = ToyWorld([(g[0] - 0.01, g[0] + 0.01, g[1] - 0.01, g[1] + 0.01, early.end_time + 0.05, 20.0)])
    assert nonstop_leg(later, _final(later, 0.2), t, q, LIMITS, LO, HI) is None


class _Corridor(ToyWorld):
    """Free only on the straight segments of PATH: any motion that leaves them collides."""

    def states_free(self, q, t):
        q = np.atleast_2d(q)
        a, b = PATH[:-1], PATH[1:]
        d = b - a
        s = np.clip(np.einsum("kej,ej->ke", q[:, None] - a[None], d) / (d * d).sum(axis=1), 0.0, 1.0)
        off = np.linalg.norm(q[:, None] - (a[None] + s[..., None] * d[None]), axis=2).min(axis=1)
        return off < 1e-6


def test_nonstop_leg_is_checked_as_executed_not_along_the_segments():
    world = _Corridor([])
    t, q = _timed()
    assert world.motions_free(q[:-1], t[:-1], q[1:], t[1:]).all()
    assert nonstop_leg(world, _final(world), t, q, LIMITS, LO, HI) is None


@pytest.mark.parametrize("keep", [True, False])
def test_nonstop_leg_around_a_wait_keeps_the_departure_or_moves_it(keep):
    # run, wait at waypoint 2, run: a wall sweeps over waypoint 2's neighbourhood just after the
    # planned departure from it, so leaving earlier is only free if the wall is not there
    t, q = _timed(np.vstack([PATH, PATH[-1:] + [1.0, 0.2], PATH[-1:] + [2.0, 0.9]]))
    t = np.concatenate([t[:4], t[3:] + 1.0])
    q = np.vstack([q[:4], q[3:]])
    assert runs(t, q, LIMITS) == [(0, 3), (4, 6)]
    walls = [] if not keep else [(3.2, 3.6, 1.5, 1.9, t[3] - 0.6, t[4] - 0.05)]
    world = ToyWorld(walls)
    assert world.motions_free(q[:-1], t[:-1], q[1:], t[1:]).all()
    leg = nonstop_leg(world, _final(world), t, q, LIMITS, LO, HI)
    assert leg is not None and leg.end_time < t[-1] - 0.05
    assert _free_as_sampled(world, leg)
    # where the arm is at the planned departure from the wait
    assert np.allclose(leg.at(t[4]), q[4]) == keep
