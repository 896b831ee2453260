"""The estimate: a sequence's makespan with collisions ignored, from a table of durations;
exact for one arm, optimistic where the arms meet, and routed along the static paths."""

import numpy as np
import pytest

from core.search.baselines import single_arm_sequences
from core.search.descent import random_round_robin
from core.search.sequence import evaluate


def test_estimate_is_exact_for_one_arm_and_optimistic_for_two(five_dots):
    """One arm alone moves straight wherever the static scene lets it, as the estimate
    times it: exact there. (A hop whose straight line would dip the pen into the paper goes
    along a guide path, which the planner polishes harder than the estimate.)"""
    from core.search.estimate import DurationTable, _StaticTiming, estimate

    pb = five_dots
    table = DurationTable.build(pb)
    exact = 0
    for seq in single_arm_sequences(pb):
        r = seq[0][1]
        timing = _StaticTiming(pb, r)
        confs = [pb.scenario.scene.arms[r].rest] + [q for t, _ in seq for q in pb.reach.goals[(t, r)].chain()[0]]
        if all(len(timing.path(a, b)) == 2 for a, b in zip(confs, confs[1:])):  # nothing in the way
            assert estimate(table, seq) == pytest.approx(evaluate(pb, seq).makespan, abs=1e-9)
            exact += 1
    assert exact >= 1
    rng = np.random.default_rng(5)
    for _ in range(4):
        seq = random_round_robin(pb, rng)
        assert estimate(table, seq) <= evaluate(pb, seq).makespan + 1e-9


def test_the_estimate_times_motions_blocked_by_the_bin_walls_along_static_paths(bin2_problem):
    """Straight from one bin to the other runs into the walls: the estimate takes the static
    path the planner's guide would, so a single arm's estimate comes near its plan."""
    from core.search.estimate import DurationTable, estimate

    pb = bin2_problem
    table = DurationTable.build(pb)
    straight = DurationTable.build(pb, bound=True)
    seq = single_arm_sequences(pb)[0]
    planned = evaluate(pb, seq).makespan
    # straight lines: far too optimistic (the ways down and up along the tool axis count in both)
    assert estimate(straight, seq) < 0.75 * planned
    assert 0.85 * planned < estimate(table, seq) <= planned
    assert pb.paths.planned > 0  # the static paths, shared with the planner
