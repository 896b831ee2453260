"""Turn-taking starts: the arms' tours scheduled with who is where, so that no two arms are
ever scheduled where they meet; from three arms on the search plans them first."""
import numpy as np
import pytest
import yaml

from core.io import authoring
from core.io.scenario import from_dict, resolve
from core.search.descent import Search, SearchSettings
from core.search.estimate import DurationTable
from core.search.sequence import Problem
from core.search.sweep import every_sweep
from core.search.turns import Footprints, schedule, turn_starts


@pytest.fixture(scope="module")
def crowded():
    """16 dots on a ring 0.36 m across between grid-4's four pens, in free order."""
    a = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    dots = np.stack([0.18 * np.cos(a), 0.18 * np.sin(a)], axis=1)
    with open(resolve("grid-4")) as f:
        data = authoring.with_dots(yaml.safe_load(f), dots)
    pb = Problem.build(from_dict(data), seed=0, serial=False)
    return pb, DurationTable.build(pb)


def _overlaps(pb, prints, turns):
    """Pairs of different arms scheduled at overlapping times at tasks where they meet."""
    out = []
    for x, ((i, a), (s1, f1)) in enumerate(zip(turns.sequence, turns.times)):
        for (j, b), (s2, f2) in list(zip(turns.sequence, turns.times))[x + 1:]:
            if a != b and s1 < f2 and s2 < f1 and prints.meet(a, prints.task_id(i), b, prints.task_id(j)):
                out.append((i, a, j, b))
    return out


def test_no_two_arms_are_scheduled_where_they_meet(crowded):
    pb, table = crowded
    prints = Footprints(pb)
    both = next(j for j in range(pb.n_tasks) if (j, 0) in pb.reach.goals and (j, 1) in pb.reach.goals)
    assert prints.meet(0, prints.task_id(both), 1, prints.task_id(both))  # two pens on one dot
    sweeps = [w for w in every_sweep(pb, table) if len({r for _, r in w.sequence}) == 4]
    tours = {}
    for j, r in sweeps[0].sequence:
        tours.setdefault(r, []).append(j)
    turns = schedule(pb, table, tours, prints, window=4)
    assert pb.feasible(turns.sequence) and len(turns.times) == pb.n_tasks
    assert turns.makespan_s == pytest.approx(max(f for _, f in turns.times))
    assert not _overlaps(pb, prints, turns)
    # the check is not empty: scheduled as if the arms never met, they do
    blind = schedule(pb, table, tours, Footprints(pb, margin_m=-10.0), window=4)
    assert _overlaps(pb, prints, blind)
    assert blind.makespan_s < turns.makespan_s


def test_four_arms_plan_their_turn_starts_first(crowded):
    pb, table = crowded
    plain = turn_starts(pb, table, every_sweep(pb, table), 2)
    best = turn_starts(pb, table, every_sweep(pb, table), 2, rng=np.random.default_rng([0, 11]))
    assert best and best[0].makespan_s <= best[-1].makespan_s
    assert best[0].makespan_s <= plain[0].makespan_s  # polished: never worse
    assert not _overlaps(pb, Footprints(pb), best[0])
    search = Search(pb, SearchSettings(max_evaluations=4, sweep_starts=1, turn_starts=2, sweep_probes=0), seed=0)
    seen = []
    plain = search.evaluator.evaluate
    search.evaluator.evaluate = lambda seq, *a, **k: (seen.append(tuple(seq)), plain(seq, *a, **k))[1]
    res = search.run()
    assert {t.sequence for t in best} <= set(seen[:4])
    assert res.best is not None and res.best.ok
