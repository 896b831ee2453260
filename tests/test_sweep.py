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
    on = Search(word64, SearchSettings(max_evaluations=3, time_limit_s=600, workers=1), seed=0).run()
    off = Search(word64, SearchSettings(max_evaluations=1, time_limit_s=600, workers=1, sweep_starts=0), seed=0).run()
    assert on.evaluations == 3 and off.evaluations == 1
    assert on.best.makespan < off.best.makespan
