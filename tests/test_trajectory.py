import numpy as np
import pytest

from core.model.errors import CoreError
from core.model.limits import JointLimits
from core.model.timing import rest_to_rest
from core.model.trajectory import Trajectory

LIM = JointLimits(np.array([1.0, 2.0]), np.array([4.0, 4.0]), np.array([40.0, 40.0]))


def test_cubic_pieces_are_exact_and_hold_before_and_after():
    # from rest: jerk 6 for 1 s gives q = t^3, v = 3 t^2, a = 6 t; then jerk -6 back to rest
    t = np.array([1.0, 2.0, 3.0])
    q = np.array([[0.0], [1.0], [6.0]])
    v = np.array([[0.0], [3.0], [6.0]])
    a = np.array([[0.0], [6.0], [0.0]])
    with pytest.raises(CoreError, match="at rest"):
        Trajectory(t, q, v, a)  # ends moving
    # jerk +6, then -12, then +6: a rest-to-rest move over 3 s
    T = np.array([0.0, 1.0, 2.0, 3.0])
    J = np.array([6.0, -12.0, 6.0])
    Q, V, A = [0.0], [0.0], [0.0]
    for j in J:
        Q.append(Q[-1] + V[-1] + A[-1] / 2 + j / 6)
        V.append(V[-1] + A[-1] + j / 2)
        A.append(A[-1] + j)
    tr = Trajectory(T, np.array(Q)[:, None], np.array(V)[:, None], np.array(A)[:, None])
    assert abs(V[-1]) < 1e-12 and abs(A[-1]) < 1e-12
    np.testing.assert_allclose(tr.at(0.5), [0.5**3])  # q = t^3 on the first piece
    np.testing.assert_allclose(tr.velocity_at(0.5), [3 * 0.25])
    np.testing.assert_allclose(tr.acceleration_at(0.5), [3.0])
    np.testing.assert_allclose(tr.at(np.array([-1.0, 9.0])), [[0.0], [Q[-1]]])
    np.testing.assert_allclose(tr.velocity_at(np.array([-1.0, 9.0])), [[0.0], [0.0]])
    np.testing.assert_allclose(tr.peak_jerk(), [12.0])
    np.testing.assert_allclose(tr.peak_acceleration(), [6.0])
    # peak speed inside the middle piece (where a crosses zero), not at a knot
    ts = np.linspace(0, 3, 30001)
    assert tr.peak_speed()[0] == pytest.approx(np.abs(tr.velocity_at(ts)).max(), rel=1e-6)
    assert tr.peak_speed()[0] > np.abs(tr.velocities).max()


def test_inconsistent_knots_are_rejected():
    with pytest.raises(CoreError, match="inconsistent"):
        Trajectory(np.array([0.0, 1.0]), np.array([[0.0], [1.0]]))  # a jump with no velocity
    with pytest.raises(CoreError, match="increasing"):
        Trajectory(np.array([0.0, 0.0]), np.array([[0.0], [0.0]]))


def test_rest_to_rest_stops_at_every_waypoint_within_the_limits():
    W = np.array([[0.0, 0.0], [1.0, -0.5], [1.0, -0.5], [0.2, 1.5]])
    from core.model.timing import path_times
    t = path_times(W, LIM)
    t[2:] += 0.4  # a wait
    t[3] += 1.0  # the last move slower than it could be
    tr = rest_to_rest(t, W, LIM)
    np.testing.assert_allclose(tr.at(t), W, atol=1e-12)
    np.testing.assert_allclose(tr.velocity_at(t), 0.0, atol=1e-12)
    assert np.all(tr.peak_speed() <= LIM.velocity * (1 + 1e-9))
    assert np.all(tr.peak_acceleration() <= LIM.acceleration * (1 + 1e-9))
    assert np.all(tr.peak_jerk() <= LIM.jerk * (1 + 1e-9))
    # the moves are straight: between waypoints the joints stay on the segment
    ts = np.linspace(t[2], t[3], 50)
    normal = np.array([2.0, 0.8])  # perpendicular to W[3] - W[2] = (-0.8, 2.0)
    np.testing.assert_allclose((tr.at(ts) - W[2]) @ normal, 0.0, atol=1e-12)
    with pytest.raises(CoreError, match="needs"):
        rest_to_rest(np.array([0.0, 0.5]), W[:2], LIM)  # quicker than the limits allow


def test_until_then_and_bad_input():
    W = np.array([[0.0], [1.0], [2.0]])
    lim = JointLimits(np.array([1.0]), np.array([4.0]), np.array([40.0]))
    tr = rest_to_rest(np.array([0.0, 2.0, 4.0]), W, lim)
    cut = tr.until(2.0)
    assert cut.end_time == 2.0 and cut.end[0] == pytest.approx(1.0)
    with pytest.raises(CoreError, match="moving"):
        tr.until(1.0)
    longer = cut.then(rest_to_rest(np.array([3.0, 5.0]), np.array([[1.0], [0.0]]), lim))
    assert longer.at(2.5)[0] == pytest.approx(1.0)  # waits in between
    assert longer.at(5.0)[0] == pytest.approx(0.0)
    with pytest.raises(CoreError):
        cut.then(rest_to_rest(np.array([1.0, 3.0]), np.array([[1.0], [0.0]]), lim))  # starts too early
    with pytest.raises(CoreError):
        cut.then(rest_to_rest(np.array([2.0, 4.0]), np.array([[0.0], [1.0]]), lim))  # starts elsewhere
    assert list(longer.rest_knots()) == [i for i in range(len(longer.times))
                                         if longer.times[i] in (0.0, 2.0, 3.0, 5.0)]


def test_a_hold_with_an_end_joins_two_motions():
    from core.model.trajectory import Trajectory as T

    q = np.array([0.3, -0.2])
    w = T.hold(q, 1.0, 2.5)
    assert list(w.times) == [1.0, 2.5] and np.allclose(w.at(1.7), q) and w.at_rest(1.7)
    assert len(T.hold(q, 1.0).times) == 1 and len(T.hold(q, 1.0, 1.0).times) == 1
    joined = T.hold(q, 0.0, 1.0).then(w)
    assert list(joined.times) == [0.0, 1.0, 2.5]


def test_variation_is_each_joints_path_length():
    """`Trajectory.variation` is exact: against a dense sum of |steps| on random intervals of
    a multi-move trajectory (joints turning back inside a piece included), never below it."""
    lim = JointLimits(np.array([1.0, 2.0]), np.array([4.0, 3.0]), np.array([40.0, 60.0]))
    W = np.array([[0.0, 0.0], [1.0, -0.5], [0.2, 0.4], [0.9, 0.4]])
    tr = rest_to_rest(np.array([0.0, 2.0, 3.5, 5.0]), W, lim)
    t = np.linspace(-0.5, 5.5, 600001)
    q = tr.at(t)
    cum = np.vstack([np.zeros((1, 2)), np.cumsum(np.abs(np.diff(q, axis=0)), axis=0)])
    rng = np.random.default_rng(1)
    i = rng.integers(0, len(t) - 1, 200)
    j = np.minimum(i + rng.integers(1, 200000, 200), len(t) - 1)
    exact = tr.variation(t[i], t[j])
    np.testing.assert_allclose(exact, cum[j] - cum[i], atol=1e-7)
    total = tr.variation(np.array([0.0]), np.array([5.0]))[0]
    np.testing.assert_allclose(total, np.abs(np.diff(W, axis=0)).sum(axis=0), atol=1e-9)


def test_the_compiled_evaluation_is_the_numpy_one_to_the_bit(monkeypatch):
    """Positions, velocities, accelerations and jerks of a multi-stop motion, inside, at every
    knot and outside, compiled (`core.model.cubic_kernel`) and in numpy."""
    import core.model.trajectory as trajectory

    rng = np.random.default_rng(3)
    from core.model.timing import path_times

    W = rng.uniform(-1, 1, (4, 2))
    t = path_times(W, LIM)
    t[2:] += 0.3  # a wait and a slowed move: holds and stretched profiles too
    t[3] += 0.5
    tr = rest_to_rest(t, W, LIM)
    tt = np.concatenate([rng.uniform(-0.5, 3.3, 400), tr.times])
    for order in range(4):
        fast = tr._eval(tt, order), tr._eval(float(tt[0]), order)
        monkeypatch.setattr(trajectory, "_COMPILED", False)
        slow = tr._eval(tt, order), tr._eval(float(tt[0]), order)
        monkeypatch.setattr(trajectory, "_COMPILED", True)
        assert all(np.array_equal(a, b) for a, b in zip(fast, slow)), order


def test_shifted_and_reversed_keep_the_motion_and_its_limits():
    lim = JointLimits(np.array([1.0, 2.0]), np.array([4.0, 6.0]), np.array([40.0, 90.0]))
    tr = rest_to_rest(np.array([0.5, 1.5, 2.7]), np.array([[0.0, 0.0], [0.4, -0.3], [0.1, 0.5]]), lim)
    later = tr.shifted(2.0)
    ts = np.linspace(tr.start_time, tr.end_time, 57)
    np.testing.assert_allclose(later.at(ts + 2.0), tr.at(ts))
    back = tr.reversed()
    assert (back.start_time, back.end_time) == pytest.approx((tr.start_time, tr.end_time))
    np.testing.assert_allclose(back.at(tr.start_time + tr.end_time - ts), tr.at(ts), atol=1e-12)
    for f in ("peak_speed", "peak_acceleration", "peak_jerk"):
        np.testing.assert_allclose(getattr(back, f)(), getattr(tr, f)())


def test_position_range_is_exact_between_knots():
    """A piece that overshoots both of its knots: the range is where its velocity is zero."""
    tr = _free_cubic(0.5, np.random.default_rng(3).normal(size=(6, 3)) * 10.0)
    dense = tr.at(np.linspace(tr.start_time, tr.end_time, 300001))
    lo, hi = tr.position_range()
    np.testing.assert_allclose(lo, dense.min(axis=0), atol=1e-9)
    np.testing.assert_allclose(hi, dense.max(axis=0), atol=1e-9)
    knots_lo, knots_hi = tr.positions.min(axis=0), tr.positions.max(axis=0)
    assert np.any(hi > knots_hi + 1e-3) or np.any(lo < knots_lo - 1e-3)  # the knots alone would miss it


def _integrate(h: float, jerks: np.ndarray):
    """Knots (K,), positions, velocities and accelerations (K, n) of constant jerks (K-1, n)
    from rest at 0."""
    q, v, a = [np.zeros(jerks.shape[1])], [np.zeros(jerks.shape[1])], [np.zeros(jerks.shape[1])]
    for j in jerks:
        q.append(q[-1] + h * (v[-1] + h * (a[-1] / 2 + h * j / 6)))
        v.append(v[-1] + h * (a[-1] + h * j / 2))
        a.append(a[-1] + h * j)
    return h * np.arange(len(jerks) + 1), np.array(q), np.array(v), np.array(a)


def _free_cubic(h: float, jerks: np.ndarray) -> Trajectory:
    """A trajectory of (about) the given jerks that ends at rest: the jerks projected onto
    those whose final velocity and acceleration are zero (both linear in the jerks)."""
    K = len(jerks)
    ends = np.array([[_integrate(h, np.eye(K)[:, [k]])[m][-1, 0] for k in range(K)] for m in (2, 3)])  # (2, K)
    null = np.linalg.svd(ends)[2][2:].T  # (K, K-2) jerks that end at rest
    return Trajectory(*_integrate(h, null @ (null.T @ jerks)))
