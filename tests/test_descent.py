"""The anytime descent over sequences: feasible moves, determinism for any number of workers,
the stop, screening on the estimate and the rival start."""

import numpy as np

from core.search.baselines import greedy_sequence, single_arm_sequences
from core.search.descent import MOVES, Search, SearchSettings, neighbour, random_round_robin
from core.search.sequence import evaluate


def test_round_robin_and_neighbours_stay_feasible(five_dots):
    pb = five_dots
    rng = np.random.default_rng(0)
    seq = random_round_robin(pb, rng)
    assert pb.feasible(seq)
    robots = [r for _, r in seq]
    assert robots[:2] in ([0, 1], [1, 0])  # robots take turns
    seen = set()
    for _ in range(300):
        cand, move = neighbour(pb, seq, rng)
        assert pb.feasible(cand) and cand != seq
        seen.add(move)
        if move == "swap-robot":
            assert [t for t, _ in cand] == [t for t, _ in seq] and sum(a != b for a, b in zip(cand, seq)) == 1
        elif move == "swap-two":
            assert sorted(cand) == sorted(seq) and sum(a != b for a, b in zip(cand, seq)) == 2
        else:
            assert sorted(cand) == sorted(seq)
    assert seen == set(MOVES)


def test_search_is_deterministic_and_parallel_equals_serial(five_dots):
    s = SearchSettings(max_evaluations=12, patience=8)
    runs = [Search(five_dots, SearchSettings(**{**s.__dict__, "workers": w}), seed=4).run() for w in (1, 1, 2)]
    seqs = [r.best.sequence for r in runs]
    assert seqs[0] == seqs[1] == seqs[2]
    assert [p.makespan for p in runs[0].log] == [p.makespan for p in runs[2].log]
    assert runs[0].evaluations == 12 and runs[0].stopped == "evaluation budget"
    assert all(p.best >= runs[0].best.makespan for p in runs[0].log)


def test_stop_keeps_the_best(five_dots):
    search = Search(five_dots, SearchSettings(max_restarts=1000), seed=0)
    search.callback = lambda p: search.stop() if p.evaluation >= 3 else None
    res = search.run()
    assert res.stopped == "stopped" and res.best is not None and res.evaluations <= 7


def test_screening_plans_only_neighbours_whose_estimate_beats_the_current(five_dots):
    from core.search.estimate import estimate

    pb = five_dots
    (seq,) = [s for s in single_arm_sequences(pb) if s[0][1] == 0]
    current = evaluate(pb, seq).makespan
    search = Search(pb, SearchSettings(batch=4, screen_tries=8), seed=0)
    cands, skipped = search._neighbours(seq, current, np.random.default_rng(0), 4)
    assert cands and all(estimate(search.table, c) < current for c in cands)
    assert skipped == search.screened and len(cands) + skipped <= 32
    plain = Search(pb, SearchSettings(batch=4, screen=False), seed=0)
    cands, skipped = plain._neighbours(seq, current, np.random.default_rng(0), 4)
    assert len(cands) == 4 and skipped == 0


def test_the_first_descent_starts_from_the_rival_only_when_it_estimates_better(five_dots, monkeypatch):
    from core.search.estimate import estimate

    pb = five_dots
    search = Search(pb, SearchSettings(max_evaluations=1), seed=0)
    seqs = sorted([greedy_sequence(pb)] + single_arm_sequences(pb), key=lambda s: estimate(search.table, s))
    good, bad = seqs[0], seqs[-1]
    assert estimate(search.table, good) < estimate(search.table, bad)
    monkeypatch.setattr(Search, "_polished", lambda self, seq, rng: bad)
    first = Search(pb, SearchSettings(max_evaluations=1), seed=0, rival=good).run()
    assert first.complete[0].sequence == good
    monkeypatch.setattr(Search, "_polished", lambda self, seq, rng: good)
    kept = Search(pb, SearchSettings(max_evaluations=1), seed=0, rival=bad).run()
    assert kept.complete[0].sequence == good


def test_no_first_sequence_starts_that_would_end_after_the_deadline(five_dots):
    """Before any sequence is timed, the expected cost of one (the greedy baseline's planning
    time, in `solve`) decides: a budget shorter than that starts none, a longer one does."""
    from core.model.budget import Deadline

    short = Search(five_dots, SearchSettings(), seed=0, expected_s=60.0).run(Deadline.after(5.0))
    assert short.evaluations == 0 and short.stopped == "time limit"
    long = Search(five_dots, SearchSettings(), seed=0, expected_s=0.1).run(Deadline.after(5.0))
    assert long.evaluations > 0


def test_the_last_round_plans_one_neighbour_per_worker_instead_of_stopping(five_dots):
    """When a whole batch (two rounds of two workers) would probably end after the deadline but
    one round would not, the next batch is one round; when neither fits, the search stops."""
    from core.model.budget import Deadline
    from core.search.descent import Progress, SearchResult

    search = Search(five_dots, SearchSettings(workers=2, batch=4), seed=0)
    result = SearchResult(None, log=[Progress(0.0, 1, 0, 5.0, 5.0, "complete", 5.0, 0.0, 0, 0, 1.0)])
    search.deadline = Deadline.after(10.0)
    assert search._batch_size(result, 0.0) == 4
    search.deadline = Deadline.after(1.5)
    assert search._batch_size(result, 0.0) == 2
    search.deadline = Deadline.after(0.5)
    assert search._batch_size(result, 0.0) == 0
    search.deadline = Deadline.after(10.0)
    search.stop()
    assert search._batch_size(result, 0.0) == 0


def test_past_the_last_round_neighbours_are_planned_up_to_the_deadline_and_the_late_dropped(five_dots):
    """Where not even one round fits by the longest recent evaluation but the median one
    does, one neighbour per worker goes out, and what is not back by the deadline is dropped;
    not without workers, with an evaluation budget, or when the median does not fit either.
    Evaluations pruned before planning anything do not count as recent ones."""
    import time

    from core.model.budget import Deadline
    from core.search.descent import Progress, SearchResult

    def logged(*seconds):
        return SearchResult(None, log=[Progress(0.0, k, 0, 5.0, 5.0, "pruned", 5.0, 0.0, 0, 0, x)
                                       for k, x in enumerate(seconds)])

    class Slow:  # the first item comes back at once, the others never
        def __init__(self):
            self.waits = []

        def submit(self, item):
            first = not self.waits
            self.waits.append(None)

            def get(_, timeout=None):
                self.waits[-1] = timeout
                return (evaluate(five_dots, item[0]), 0, 0) if first else time.sleep(timeout)

            return type("P", (), {"get": get})()

    search = Search(five_dots, SearchSettings(workers=2, batch=4), seed=0)
    search.deadline = Deadline.after(1.0)
    result = logged(3.0, 0.4, 0.5, 0.001, 0.002, 0.003)  # longest 3 s, median 0.5 s
    assert search._batch_size(result, 0.0) == 0 and search._overtime_size(result, Slow()) == 2
    assert search._overtime_size(logged(3.0, 2.0, 2.5), Slow()) == 0  # the median does not fit either
    assert search._overtime_size(result, None) == 0
    assert Search(five_dots, SearchSettings(workers=2, max_evaluations=9), seed=0)._overtime_size(result, Slow()) == 0
    # eight evaluations pruned before planning anything do not let a long one start
    assert search._batch_size(logged(*([3.0] + [0.001] * 8)), 0.0) == 0
    seqs = [random_round_robin(five_dots, np.random.default_rng(k)) for k in range(2)]
    pool = Slow()
    t = time.perf_counter()
    got = search._evaluate(seqs, float("inf"), pool, until=Deadline.after(0.3))
    assert [e.sequence for e in got] == seqs[:1] and got[0].ok
    assert time.perf_counter() - t < 1.0 and all(w is not None and w <= 0.3 for w in pool.waits[1:])


def test_a_first_batch_without_sweep_starts_still_plans_two_starts(five_dots, monkeypatch):
    """Where no sweep or turn start applies (bin picking), the first batch plans
    `first_starts` distinct polished random starts and descends from the best: with one
    start alone a second worker would wait through the search's coldest evaluation."""
    monkeypatch.setattr(Search, "_sweeps", lambda self: [])
    batches = []
    evaluate = Search._evaluate

    def recorded(self, seqs, *args, **kwargs):
        batches.append(list(seqs))
        return evaluate(self, seqs, *args, **kwargs)

    monkeypatch.setattr(Search, "_evaluate", recorded)
    res = Search(five_dots, SearchSettings(max_evaluations=6), seed=0).run()
    assert len(batches[0]) == 2 and batches[0][0] != batches[0][1]
    first = res.log[:2]
    assert all(p.restart == 0 for p in first) and res.log[2].current == min(p.makespan for p in first)
