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


def test_only_the_quickest_blocked_moves_from_a_task_get_static_paths(bin2_problem, monkeypatch):
    """A far move that runs into the scene is timed straight and 1.3x slower instead of
    planned: hundreds of dots would otherwise plan thousands of static paths."""
    import core.search.estimate as E
    from core.model.timing import min_duration

    pb = bin2_problem.with_fresh_paths()
    timing = E._StaticTiming(pb, 0)
    goals = [pb.reach.goals[(j, 0)] for j in range(pb.n_tasks) if (j, 0) in pb.reach.goals]
    ends = np.stack([g.chain()[0][-1] for g in goals])
    starts = np.stack([g.chain()[0][0] for g in goals])
    G = len(goals)
    qa, qb = np.repeat(ends, G, axis=0), np.tile(starts, (G, 1))
    straight = np.asarray(min_duration(qb - qa, timing.limits), float)
    blocked = (straight > 0) & ~timing._world(None).motions_free(qa, None, qb, None)
    rank = np.argsort(np.argsort(straight.reshape(G, G), axis=1, kind="stable"), axis=1).ravel()
    monkeypatch.setattr(E, "PLANNED_PER_ROW", 2)
    out = timing(qa, qb, rows=G)
    far, near = blocked & (rank >= 2), blocked & (rank < 2)
    assert far.any() and near.any()
    np.testing.assert_allclose(out[far], E.UNPLANNED_FACTOR * straight[far])
    assert np.all(out[near] > straight[near])  # along their static paths
    np.testing.assert_allclose(out[~blocked], straight[~blocked])
