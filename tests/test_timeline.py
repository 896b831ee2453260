"""The finish rule, defined once (`core.search.timeline`): the serial rule, free order with
the user's precedence, and every arm on its own; and the evaluation, its optimistic bound,
the estimate, the conflict estimate and the sweeps' timelines agreeing on it."""
from dataclasses import replace

import pytest

from core.model.plan import Plan
from core.search.conflicts import ConflictEstimate
from core.search.estimate import DurationTable, estimate
from core.search.sequence import evaluate, optimistic_makespan
from core.search.sweep import _pair_times
from core.search.timeline import INDEPENDENT, FinishRule


def test_the_serial_rule_finishes_no_earlier_than_the_pair_before():
    line = FinishRule(serial=True).timeline(2)
    assert line.finish(0, 0, 3.0) == 3.0
    assert line.finish(1, 1, 1.0) == 3.0  # ready at 1 s, after the pair finished at 3 s
    assert line.free == [3.0, 3.0] and line.makespan == 3.0


def test_free_order_waits_for_the_precedence_only():
    rule = FinishRule(serial=False, preds=((), (0,), ()))  # task 0 before task 1
    line = rule.timeline(2)
    assert line.finish(0, 0, 3.0) == 3.0
    assert line.finish(2, 1, 1.0) == 1.0  # nothing before it: as soon as it is ready
    assert line.earliest(1) == 3.0
    assert line.finish(1, 1, 2.0) == 3.0  # ready at 2 s, waits for task 0
    assert line.free == [3.0, 3.0] and line.done == {0: 3.0, 2: 1.0, 1: 3.0}


def test_an_independent_arm_waits_for_nothing():
    line = INDEPENDENT.timeline(2)
    line.finish(0, 0, 5.0)
    assert line.finish(1, 1, 1.0) == 1.0


def test_every_timeline_of_the_search_keeps_the_precedence(five_dots):
    """Free order, 'dot-15 before dot-00': the left arm does three dots ending with dot-15,
    the right arm starts with dot-00. Without the precedence dot-00 is done long before
    dot-15 in the plan and the estimate; with it, the planned plan, the estimate (and the
    sweeps' timelines, which are the estimate's), the conflict estimate and the optimistic
    bound all have dot-00 wait for dot-15."""
    names = [t.name for t in five_dots.scenario.tasks]
    d00, d03, d05, d10, d15 = (names.index(n) for n in ("dot-00", "dot-03", "dot-05", "dot-10", "dot-15"))
    seq = ((d03, 0), (d05, 0), (d15, 0), (d00, 1), (d10, 1))
    free = replace(five_dots, serial=False)
    ordered = replace(five_dots, serial=False, precedence=((d15, d00),))
    assert ordered.feasible(seq)
    k00, k15 = seq.index((d00, 1)), seq.index((d15, 0))

    def planned(pb):
        ev = evaluate(pb, seq)
        assert ev.ok, ev.reason
        return {r.task: r.finish_s for r in ev.plan.tasks}, ev.makespan

    def estimated(pb):
        table = DurationTable.build(pb)
        _, fins = _pair_times(table, seq, table.rule)
        assert estimate(table, seq) == pytest.approx(max(fins))
        return fins

    (p_free, _), (p_ord, ms_ord) = planned(free), planned(ordered)
    assert p_free["dot-00"] < p_free["dot-15"] and p_ord["dot-00"] >= p_ord["dot-15"] - 1e-9
    e_free, e_ord = estimated(free), estimated(ordered)
    assert e_free[k00] < e_free[k15] and e_ord[k00] >= e_ord[k15]
    c_free, c_ord = ConflictEstimate(free).finishes(seq), ConflictEstimate(ordered).finishes(seq)
    assert c_ord[k00] >= c_ord[k15] and c_ord[k00] >= c_free[k00]  # (there the arms also wait for each other)
    start = Plan.initial(five_dots.scenario.scene)
    bound_free, bound_ord = (optimistic_makespan(pb, start, 0.0, seq) for pb in (free, ordered))
    assert bound_free <= bound_ord <= ms_ord + 1e-9
