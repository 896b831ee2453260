import numpy as np
import pytest

from core.search.conflicts import ConflictEstimate
from core.search.descent import random_round_robin
from core.search.estimate import DurationTable, estimate


def test_waiting_only_ever_adds_time_and_does_where_the_arms_share_the_bins(bin2_problem):
    table, ce = DurationTable.build(bin2_problem), ConflictEstimate(bin2_problem)
    rng = np.random.default_rng(3)
    seqs = [random_round_robin(bin2_problem, rng) for _ in range(30)]
    plain = np.array([estimate(table, s) for s in seqs])
    waiting = np.array([ce(s) for s in seqs])
    assert np.all(waiting >= plain - 1e-9)
    assert np.mean(waiting > plain + 0.1) > 0.5  # two grippers in two shared bins: they mostly meet
    assert [ce(s) for s in seqs] == list(waiting)  # cached motions and meetings: the same answers


def test_one_arm_alone_waits_for_nobody(bin2_problem):
    table, ce = DurationTable.build(bin2_problem), ConflictEstimate(bin2_problem)
    seq = tuple((t, 1) for t in (2, 0, 5, 1, 4, 3))
    assert ce(seq) == pytest.approx(estimate(table, seq), abs=1e-9)


def test_the_later_pair_makes_way(bin2_problem):
    """Both arms start at once: the first pair of the sequence finishes as if alone, the
    second waits where their motions meet (so the order of two pairs matters here, not to
    the plain estimate)."""
    table, ce = DurationTable.build(bin2_problem), ConflictEstimate(bin2_problem)
    rng = np.random.default_rng(0)
    met = 0
    for _ in range(40):
        a, b = (int(x) for x in rng.choice(6, 2, replace=False))
        one, two = ((a, 0), (b, 1)), ((b, 1), (a, 0))
        assert estimate(table, one) == pytest.approx(estimate(table, two))
        solo_a, solo_b = estimate(table, ((a, 0),)), estimate(table, ((b, 1),))
        first, second = ce.finishes(one)
        assert first == pytest.approx(solo_a)
        assert second >= max(solo_a, solo_b) - 1e-9
        met += second > max(solo_a, solo_b) + 1e-9
    assert met > 0
