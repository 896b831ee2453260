"""Geometry-informed starts: each arm sweeps its own region the same way; the arms keep
apart, so the plan comes out at its estimate, far below greedy on a dense drawing."""
import numpy as np
import pytest
import yaml

from core.io import authoring
from core.io.scenario import from_dict, resolve
from core.io.stipple import picture_dots, word_image
from core.search.baselines import greedy_sequence
from core.search.descent import Search, SearchSettings
from core.search.estimate import DurationTable, estimate
from core.search.sequence import Problem, evaluate
from core.search.sweep import _segment_distance, crowding, sweep_starts, task_points


@pytest.fixture(scope="module")
def word64():
    dots = picture_dots(word_image("ROBOT"), 64, centre=(0.0, 0.35), width_m=0.45)
    with open(resolve("grid-2")) as f:
        data = authoring.with_dots(yaml.safe_load(f), dots)
    return Problem.build(from_dict(data), seed=0)


def test_a_sweep_plans_at_its_estimate_and_far_below_greedy(word64):
    pb = word64
    table = DurationTable.build(pb)
    starts = sweep_starts(pb, table, 2)
    assert starts and all(pb.feasible(s.sequence) for s in starts)
    best = starts[0]
    assert best.score == min(s.score for s in starts) and best.crowding_s <= 0.15 * best.estimate_s
    assert best.estimate_s == pytest.approx(estimate(table, best.sequence))
    # one region per arm: some line across the table separates the two arms' dots
    pts = task_points(pb)[:, 0]
    a = np.array([pts[t] for t, r in best.sequence if r == 0])
    b = np.array([pts[t] for t, r in best.sequence if r == 1])
    dirs = np.stack([np.cos(np.radians(np.arange(180))), np.sin(np.radians(np.arange(180)))], axis=1)
    pa, pb_ = a @ dirs.T, b @ dirs.T
    assert np.any((pa.max(axis=0) < pb_.min(axis=0)) | (pb_.max(axis=0) < pa.min(axis=0))), best.name
    planned = evaluate(pb, best.sequence)
    greedy = evaluate(pb, greedy_sequence(pb))
    assert planned.ok and planned.makespan <= 1.05 * best.estimate_s
    assert planned.makespan < 0.8 * greedy.makespan, (planned.makespan, greedy.makespan)


def test_crowding_counts_arms_working_close_at_the_same_time(word64):
    pb = word64
    table = DurationTable.build(pb)
    pts, bases = task_points(pb), np.array([a.base[:2, 3] for a in pb.scenario.scene.arms])
    x = pts[:, 0, 0]
    left, right = np.argsort(x)[:4], np.argsort(x)[-4:]
    apart = tuple((int(t), 0) for t in left) + tuple((int(t), 1) for t in right)
    centre = np.argsort(np.abs(x))[:8]
    together = tuple((int(t), k % 2) for k, t in enumerate(centre))
    assert crowding(pb, table, apart, pts, bases) == 0.0
    assert crowding(pb, table, together, pts, bases) > 0.2


def test_segment_distance():
    p0, p1 = np.array([[0.0, 0.0], [0.0, 0.0]]), np.array([[1.0, 0.0], [1.0, 0.0]])
    q0, q1 = np.array([[0.5, -1.0], [0.0, 1.0]]), np.array([[0.5, 1.0], [1.0, 1.0]])
    assert np.allclose(_segment_distance(p0, p1, q0, q1), [0.0, 1.0])


def test_the_search_plans_the_sweeps_with_its_first_start(word64):
    on = Search(word64, SearchSettings(max_evaluations=3, workers=1), seed=0).run()
    off = Search(word64, SearchSettings(max_evaluations=1, workers=1, sweep_starts=0), seed=0).run()
    assert on.evaluations == 3 and off.evaluations == 1
    assert on.best.makespan < off.best.makespan


def test_arms_level_along_an_axis_are_tried_in_every_order():
    """Bases level along the axis (arm0 and arm3 on one side, arm1 and arm2 on the other)
    give every order within each side, the order the bases sort in first; none level, one."""
    from core.search.sweep import _level_orders

    along = np.array([-0.5, 0.5, 0.5, -0.5])
    assert _level_orders((0, 3, 1, 2), along) == [(0, 3, 1, 2), (0, 3, 2, 1), (3, 0, 1, 2), (3, 0, 2, 1)]
    assert _level_orders((0, 1), np.array([-0.5, 0.5])) == [(0, 1)]


def test_a_probe_plans_the_first_pairs_and_the_full_plan_reuses_them(word64):
    from core.search.sequence import PrefixCache

    pb = word64
    seq = greedy_sequence(pb)
    cache = PrefixCache()
    part = evaluate(pb, seq, cache=cache, upto=10)
    assert part.status == "partial" and not part.ok and part.planned == 10 and len(part.plan.tasks) == 10
    assert part.makespan == pytest.approx(max(r.finish_s for r in part.plan.tasks))
    full = evaluate(pb, seq, cache=cache)
    assert full.ok and full.reused == 10
    assert full.makespan == pytest.approx(evaluate(pb, seq).makespan)


def test_the_probed_score_is_the_estimate_scaled_by_a_late_start(word64):
    from core.search.sweep import probed_score

    table = DurationTable.build(word64)
    sw = sweep_starts(word64, table, 1)[0]
    e = estimate(table, sw.sequence[:12])
    assert probed_score(table, sw, 2 * e, 12) == pytest.approx(2 * sw.estimate_s)
    assert probed_score(table, sw, 0.5 * e, 12) == pytest.approx(sw.estimate_s)  # never below the estimate
    assert probed_score(table, sw, float("inf"), 12) == float("inf")


def test_after_the_first_batch_the_best_probed_sweep_is_planned(word64):
    """The first batch plans the first start and the best sweep; then the next sweeps by
    score are planned over their first fifth, and the best of them by probed score, if it
    beats the batch, in full."""
    from core.search.sweep import choose, every_sweep

    settings = SearchSettings(max_evaluations=3, workers=1, sweep_starts=1, sweep_probes=3, probe_min_tasks=0)
    r = Search(word64, settings, seed=0).run()
    table = DurationTable.build(word64)
    first = sweep_starts(word64, table, 1)[0].sequence
    every = choose(every_sweep(word64, table), 3, crowded_share=None, ties=True)
    probed = [w for w, _ in r.probes]
    assert probed and first not in [w.sequence for w in probed]
    assert probed == [w for w in every if w.sequence != first]  # the next ones by score, crowded ones too
    assert all(score >= w.estimate_s for w, score in r.probes)  # a probe never scores below its estimate
    batch = [e for e in r.complete if e.sequence not in r.probe_picks]
    best_of_batch = min(e.makespan for e in batch)
    w_best, s_best = min(r.probes, key=lambda p: p[1])
    if s_best < best_of_batch:
        assert r.probe_picks == [w_best.sequence] and w_best.sequence in [e.sequence for e in r.complete]
    else:
        assert r.probe_picks == []
