import numpy as np
import pytest

from core.errors import CoreError
from core.trajectory import Trajectory


def test_linear_interpolation_holds_before_and_after():
    tr = Trajectory(np.array([1.0, 2.0, 4.0]), np.array([[0.0, 0.0], [1.0, 2.0], [1.0, 0.0]]))
    np.testing.assert_allclose(tr.at(0.0), [0.0, 0.0])
    np.testing.assert_allclose(tr.at(1.5), [0.5, 1.0])
    np.testing.assert_allclose(tr.at(3.0), [1.0, 1.0])
    np.testing.assert_allclose(tr.at(9.0), [1.0, 0.0])
    np.testing.assert_allclose(tr.at(np.array([0.0, 1.5, 9.0])), [[0, 0], [0.5, 1.0], [1.0, 0.0]])
    np.testing.assert_allclose(tr.velocity_at(np.array([0.5, 1.5, 3.0, 5.0])), [[0, 0], [1, 2], [0, -1], [0, 0]])
    np.testing.assert_allclose(tr.peak_speed(), [1.0, 2.0])
    np.testing.assert_allclose(tr.segment_speeds(), [2.0, 1.0])
    np.testing.assert_allclose(tr.segment_speeds(np.array([1.0, 0.5])), [2.0, 0.5])


def test_quadratic_segments_match_their_knot_velocities():
    # accelerate from rest at 2 rad/s^2 for 1 s, then decelerate: q = t^2, then symmetric
    t = np.array([0.0, 1.0, 2.0])
    q = np.array([[0.0], [1.0], [2.0]])
    v = np.array([[0.0], [2.0], [0.0]])
    tr = Trajectory(t, q, v)
    np.testing.assert_allclose(tr.at(0.5), [0.25])
    np.testing.assert_allclose(tr.at(1.5), [1.75])
    np.testing.assert_allclose(tr.velocity_at(0.5), [1.0])
    with pytest.raises(CoreError, match="inconsistent"):
        Trajectory(t, q, np.array([[0.0], [1.0], [0.0]]))


def test_mixed_linear_and_quadratic_intervals():
    t = np.array([0.0, 1.0, 2.0])
    q = np.array([[0.0], [1.0], [3.0]])
    v = np.array([[0.0], [2.0], [0.0]])  # inconsistent on the second interval, which stays linear
    tr = Trajectory(t, q, v, np.array([False, True]))
    np.testing.assert_allclose(tr.at(1.5), [2.0])
    np.testing.assert_allclose(tr.velocity_at(1.5), [2.0])
    np.testing.assert_allclose(tr.peak_speed(), [2.0])


def test_until_then_and_bad_input():
    tr = Trajectory.through([0.0, 1.0, 1.0, 2.0], [[0.0], [1.0], [1.0], [2.0]])
    assert len(tr.times) == 3
    cut = tr.until(1.5)
    assert cut.end_time == 1.5 and cut.end[0] == pytest.approx(1.5)
    longer = cut.then(Trajectory(np.array([2.0, 3.0]), np.array([[1.5], [0.0]])))
    assert longer.at(1.75)[0] == pytest.approx(1.5)  # waits in between
    with pytest.raises(CoreError):
        cut.then(Trajectory(np.array([1.0, 3.0]), np.array([[1.5], [0.0]])))
    with pytest.raises(CoreError):
        cut.then(Trajectory(np.array([2.0, 3.0]), np.array([[0.0], [0.0]])))
    with pytest.raises(CoreError):
        Trajectory(np.array([0.0, 0.0]), np.array([[0.0], [1.0]]))
