"""The motion model: jerk-limited rest-to-rest moves, their durations, and the bound."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.model.limits import JointLimits
from core.model.timing import joint_min_duration, min_duration, path_times, profiles, rest_to_rest, unit_phases

PANDA = JointLimits(np.array([2.175] * 4 + [2.61] * 3), np.array([15, 7.5, 10, 12.5, 15, 20, 20.0]),
                    np.array([7500, 3750, 5000, 6250, 7500, 10000, 10000.0]))


def _ruckig_duration(d, v, a, j):
    """Time-optimal rest-to-rest duration of one joint by ruckig (an independent solver)."""
    from ruckig import InputParameter, Result, Ruckig
    from ruckig import Trajectory as RTrajectory

    inp = InputParameter(1)
    inp.current_position, inp.target_position = [0.0], [d]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v], [a], [j]
    tr = RTrajectory(1)
    assert Ruckig(1).calculate(inp, tr) == Result.Working
    return tr.duration


@pytest.mark.parametrize("d", [1e-4, 0.01, 0.1, 0.5, 2.0, 6.0])
@pytest.mark.parametrize("v,a,j", [(2.0, 8.0, 200.0), (2.175, 7.5, 3750.0), (1.0, 40.0, 50.0)])
def test_unit_profile_is_time_optimal_as_ruckig_computes_it(d, v, a, j):
    tj, ta, tv = unit_phases(np.array(v / d), np.array(a / d), np.array(j / d))
    assert float(2 * ta + tv) == pytest.approx(_ruckig_duration(d, v, a, j), rel=1e-9)


def test_joint_bound_is_the_slowest_joints_time_optimal_move():
    rng = np.random.default_rng(3)
    for dq in rng.normal(size=(5, 7)):
        want = max(_ruckig_duration(abs(x), v, a, j) for x, v, a, j in zip(dq, PANDA.velocity, PANDA.acceleration,
                                                                           PANDA.jerk))
        assert joint_min_duration(dq, PANDA) == pytest.approx(want, rel=1e-9)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-2.5, 2.5), min_size=7, max_size=7), st.floats(1.0, 3.0))
def test_stretched_moves_stay_within_every_limit(dq, stretch):
    dq = np.array(dq)
    T = float(min_duration(dq, PANDA))
    if T == 0:
        return
    tr = rest_to_rest(np.array([0.0, T * stretch]), np.vstack([np.zeros(7), dq]), PANDA)
    tol = 1 + 1e-9
    assert np.all(tr.peak_speed() <= PANDA.velocity * tol)
    assert np.all(tr.peak_acceleration() <= PANDA.acceleration * tol)
    assert np.all(tr.peak_jerk() <= PANDA.jerk * tol)
    np.testing.assert_allclose(tr.end, dq, atol=1e-12)
    if stretch == 1.0:  # the quickest move uses some limit fully
        ratios = np.concatenate([tr.peak_speed() / PANDA.velocity, tr.peak_acceleration() / PANDA.acceleration,
                                 tr.peak_jerk() / PANDA.jerk])
        assert ratios.max() == pytest.approx(1.0, rel=1e-6)


def test_the_bound_never_exceeds_the_straight_move_and_is_tight_for_one_joint():
    rng = np.random.default_rng(0)
    dq = rng.normal(size=(500, 7))
    assert np.all(joint_min_duration(dq, PANDA) <= min_duration(dq, PANDA) + 1e-12)
    one = np.zeros((1, 7))
    one[0, 1] = 0.8
    assert joint_min_duration(one, PANDA)[0] == pytest.approx(min_duration(one, PANDA)[0])
    assert min_duration(np.zeros(7), PANDA) == 0.0


def test_profiles_evaluate_monotone_from_zero_to_one():
    dq = np.array([[0.3, 0, 0, 0, 0, 0, 0], [2.0, -1.0, 0.5, 0, 0, 0, 0]])
    dt = min_duration(dq, PANDA) * np.array([1.0, 1.7])
    p = profiles(dq, dt, PANDA)
    u = np.linspace(0, 1, 1001)
    for e in range(2):
        s = p.evaluate(np.full(len(u), e), u)
        assert s[0] == 0.0 and s[-1] == pytest.approx(1.0)
        assert np.all(np.diff(s) >= -1e-15)
        assert p.peak_slope[e] <= 2.0 + 1e-12
    _, feasible = profiles(dq, min_duration(dq, PANDA) * 0.9, PANDA, strict=False)
    assert not feasible.any()


def test_path_times_stop_at_each_waypoint():
    path = np.array([[0.0] * 7, [0.5] + [0.0] * 6, [0.5, 0.5] + [0.0] * 5])
    t = path_times(path, PANDA, 1.0)
    assert t[0] == 1.0
    np.testing.assert_allclose(np.diff(t), min_duration(np.diff(path, axis=0), PANDA))
