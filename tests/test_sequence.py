"""Evaluating a sequence: precedence, the prefix cache, the optimistic bound, free order,
objects put down among arms still at work, and sets of poses per task."""

import numpy as np
import pytest

from core.model.errors import CoreError
from core.model.plan import Plan
from core.search.baselines import lower_bound, single_arm_sequences
from core.search.descent import neighbour, random_round_robin
from core.search.sequence import PrefixCache, PrefixTable, Problem, evaluate, optimistic_makespan


def test_precedence_is_honoured(five_dots):
    pb = Problem(five_dots.scenario, five_dots.reach, five_dots.checker, five_dots.paths, 0, five_dots.settings,
                 precedence=((4, 0),))  # dot-15 before dot-00
    rng = np.random.default_rng(1)
    seq = random_round_robin(pb, rng)
    for _ in range(100):
        seq, _ = neighbour(pb, seq, rng)
        order = [t for t, _ in seq]
        assert order.index(4) < order.index(0)
    with pytest.raises(CoreError):
        evaluate(pb, tuple((t, 0) for t in range(5)))  # dot-00 first breaks the precedence


def test_cached_evaluation_equals_fresh_one(five_dots):
    pb = five_dots
    a = ((0, 0), (1, 1), (2, 0), (3, 1), (4, 0))
    b = a[:3] + ((4, 1), (3, 0))
    cache = PrefixCache()
    evaluate(pb, a, cache=cache)
    cached = evaluate(pb, b, cache=cache)
    assert cached.reused == 3 and cached.planned == 2 and cache.hits == 3
    fresh = evaluate(pb, b)
    assert cached.makespan == fresh.makespan
    for x, y in zip(cached.plan.trajectories, fresh.plan.trajectories):
        np.testing.assert_array_equal(x.times, y.times)
        np.testing.assert_array_equal(x.positions, y.positions)


def test_workers_share_costly_prefixes_and_a_shared_one_changes_no_plan(five_dots, monkeypatch):
    """A prefix one worker planned serves another (one store, a `PrefixTable`), with the
    plan that worker would have made; pairs cheaper than `SHARE_MIN_S` stay local."""
    import core.search.sequence as sequence

    pb = five_dots
    rng = np.random.default_rng(5)
    seq = random_round_robin(pb, rng)
    other = seq[:3] + tuple(reversed(seq[3:]))
    assert other != seq and pb.feasible(other)
    store = PrefixTable()
    first = PrefixCache()
    first.share(store)
    evaluate(pb, seq, cache=first)
    assert store.longest(seq) == (0, None)  # five dots: every pair far below SHARE_MIN_S
    monkeypatch.setattr(sequence, "SHARE_MIN_S", 0.0)
    first = PrefixCache()
    first.share(store)
    evaluate(pb, seq, cache=first)
    assert store.longest(seq)[0] == len(seq)
    second = PrefixCache()
    second.share(store)
    shared = evaluate(pb, other, cache=second)
    assert second.hits == 3
    fresh = evaluate(pb, other)
    assert shared.makespan == fresh.makespan
    for a, b in zip(shared.plan.trajectories, fresh.plan.trajectories):
        np.testing.assert_array_equal(a.positions, b.positions)


def test_optimistic_bound_never_exceeds_the_real_makespan(five_dots):
    pb = five_dots
    rng = np.random.default_rng(3)
    seq = random_round_robin(pb, rng)
    for _ in range(6):
        ev = evaluate(pb, seq)
        assert ev.ok
        assert optimistic_makespan(pb, Plan.initial(pb.scenario.scene), 0.0, seq) <= ev.makespan + 1e-9
        # early stop against a bound the sequence beats never prunes it; against its own makespan it does
        assert evaluate(pb, seq, bound=ev.makespan + 1e-6).ok
        assert evaluate(pb, seq, bound=ev.makespan).status == "pruned"
        seq, _ = neighbour(pb, seq, rng)


# ---------------------------------------------------------------------- without the serial rule
def test_without_the_serial_rule_a_pair_finishes_when_it_is_done(five_dots):
    """serial=False: a pair no longer waits for the pairs of other arms before it, so some
    finish before the pair ahead of them; the plans still verify, the optimistic bound stays
    below them, and the estimate is never above the serial one (it drops constraints)."""
    from dataclasses import replace

    from core.search.estimate import DurationTable, estimate
    from core.verify.verifier import verify

    free = replace(five_dots, serial=False)
    t_serial, t_free = DurationTable.build(five_dots), DurationTable.build(free)
    rng = np.random.default_rng(5)
    seq = random_round_robin(free, rng)
    overtaken = 0
    for _ in range(5):
        ser, fr = evaluate(five_dots, seq), evaluate(free, seq)
        assert ser.ok and fr.ok
        fins = [r.finish_s for r in ser.plan.tasks]
        assert all(b >= a - 1e-9 for a, b in zip(fins, fins[1:]))  # the serial rule holds there
        fins = [r.finish_s for r in fr.plan.tasks]
        overtaken += sum(b < a - 1e-6 for a, b in zip(fins, fins[1:]))
        report = verify(fr.plan, free.scenario.tasks)
        assert report.ok, report.summary()
        assert optimistic_makespan(free, Plan.initial(free.scenario.scene), 0.0, seq) <= fr.makespan + 1e-9
        assert estimate(t_free, seq) <= estimate(t_serial, seq) + 1e-9
        seq, _ = neighbour(free, seq, rng)
    assert overtaken > 0


def test_without_the_serial_rule_the_user_precedence_still_holds(five_dots):
    from dataclasses import replace

    pb = replace(five_dots, serial=False, precedence=((4, 0),))  # dot-15 before dot-00
    seq = ((4, 0), (1, 1), (0, 1), (2, 0), (3, 1))  # dot-00 by the other arm, right after
    ev = evaluate(pb, seq)
    assert ev.ok
    done = {r.task: r.finish_s for r in ev.plan.tasks}
    names = [t.name for t in pb.scenario.tasks]
    assert done[names[0]] >= done[names[4]] - 1e-9


def test_an_object_put_down_in_the_way_of_an_arm_still_at_work_is_seen(bin2, bin2_problem):
    """`others_clear`: the object the left arm puts down at t=1 s is where the right arm's
    hand is until t=3 s; once that arm is back at rest nothing is in the way."""
    from core.model.plan import Carry
    from core.model.timing import path_times, rest_to_rest
    from core.model.trajectory import Trajectory
    from core.planning.pair_planner import others_clear

    pb = bin2_problem
    scene = bin2.scene
    right = 1
    q = pb.reach.goals[(3, right)].configurations[0]  # the right arm at cube-3's pick pose
    hand = scene.arms[right].tcp_pose(q)
    hand[:3, 3] += hand[:3, 2] * -0.08  # a cube's width up the gripper, into the hand
    m = scene.object_index(bin2.tasks[0].object)
    grasp = np.linalg.inv(scene.arms[0].tcp_pose(scene.arms[0].rest)) @ scene.objects[m].pose
    limits = scene.arms[right].limits
    way = np.vstack([q, scene.arms[right].rest])
    away = rest_to_rest(path_times(way, limits, 3.0), way, limits)  # from t=3 s back to rest
    plan = Plan.initial(scene).with_arm(right, Trajectory.hold(q, 0.0, 3.0).then(away), escape_from=None)
    plan = plan.with_arm(0, Trajectory.hold(scene.arms[0].rest, 0.0, 1.0), escape_from=1.0,
                         carries={m: Carry(0, 0.5, 1.0, grasp, hand)})
    res = pb.settings.final_resolution_m
    assert not others_clear(pb.checker, plan, 0, 1.0, res)
    assert others_clear(pb.checker, plan, 0, away.end_time, res)


def test_pose_options_keep_the_bound_below_every_plan_and_change_nothing_unhindered(five_dots):
    """With options the bound's table takes the quickest goal of each task (never above the
    table of the first goals), the bound stays below plans that may use any option, and a
    single arm, which nothing holds up, plans exactly as without options."""
    from core.search.estimate import DurationTable

    pb3 = Problem.build(five_dots.scenario, seed=0, pose_options=3)
    assert any(g.options for g in pb3.reach.goals.values())
    for (t, r), g in pb3.reach.goals.items():
        np.testing.assert_array_equal(g.configurations[0], five_dots.reach.goals[(t, r)].configurations[0])
    one, three = DurationTable.build(five_dots, bound=True), DurationTable.build(pb3, bound=True)
    assert np.all(three.first <= one.first + 1e-12) and np.all(three.step <= one.step + 1e-12)
    lb = lower_bound(pb3)
    assert lb <= lower_bound(five_dots) + 1e-12
    rng = np.random.default_rng(4)
    for _ in range(3):
        ev = evaluate(pb3, random_round_robin(pb3, rng))
        assert ev.ok and lb <= ev.makespan + 1e-9
    for seq in single_arm_sequences(pb3):
        assert evaluate(pb3, seq).makespan == evaluate(five_dots, seq).makespan


def test_a_pair_held_up_at_its_first_goal_takes_an_option(grid2):
    """The other arm stands for 6 s at one of its dots, where the first goal of a dot runs
    into it and an option does not. The pair never finishes later than at its first goal,
    and where the option's way in and out is clear too it finishes long before 6 s, there."""
    from dataclasses import replace

    from core.model.plan import Plan
    from core.model.timing import min_duration, rest_to_rest
    from core.planning.pair_planner import plan_pair
    from core.search.sequence import pair_seed

    pb = Problem.build(grid2, seed=0, pose_options=3)
    scene = grid2.scene
    blocked = []
    for (t, b), g in sorted(pb.reach.goals.items()):
        for (_u, a), h in sorted(pb.reach.goals.items()):
            qs = list(scene.rest_configurations())
            if a == b:
                continue
            qs[a], qs[b] = h.configurations[0], g.configurations[0]
            if pb.checker.check_configuration(qs) and any(
                    not pb.checker.check_configuration(qs[:b] + [o.configurations[0]] + qs[b + 1:]) for o in g.options):
                blocked.append((t, b, a, h.configurations[0]))
    assert blocked, "grid-2 has a dot whose first goal meets the other arm at some dot and an option does not"
    taken = 0
    for t, b, a, q_block in blocked:
        arm = scene.arms[a]
        d = float(min_duration(q_block - arm.rest, arm.limits)) + 1e-6
        stand = rest_to_rest(np.array([0.0, d, 6.0, 6.0 + d]), np.stack([arm.rest, q_block, q_block, arm.rest]),
                             arm.limits)
        plan = Plan.initial(scene).with_arm(a, stand)
        goal = pb.reach.goals[(t, b)]
        kw = dict(rng=lambda: pair_seed(pb.seed, ((t, b),)), t_min=0.0, paths=pb.paths, settings=pb.settings,
                  serial=pb.serial)
        out = plan_pair(plan, pb.checker, pb.scenario.tasks[t], goal, b, **kw)
        first = plan_pair(plan, pb.checker, pb.scenario.tasks[t], replace(goal, options=()), b, **kw)
        assert out.record.finish_s <= first.record.finish_s + 1e-9
        if out.record.finish_s < 3.0 <= first.record.finish_s:
            (touch,) = [time for kind, time in out.record.events if kind == "touch"]
            q = out.plan.trajectories[b].at(np.array([touch]))[0]
            assert min(np.abs(q - o.configurations[0]).max() for o in goal.options) < 1e-6
            taken += 1
    assert taken, blocked
