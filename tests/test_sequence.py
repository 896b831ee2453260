import math

import numpy as np
import pytest
import yaml

from core.io.scenario import load, resolve
from core.model.errors import CoreError
from core.model.plan import Plan
from core.search.baselines import greedy_sequence, lower_bound, single_arm_sequences
from core.search.descent import MOVES, Search, SearchSettings, neighbour, random_round_robin
from core.search.sequence import PrefixCache, Problem, evaluate, optimistic_makespan


@pytest.fixture(scope="module")
def five_dots(tmp_path_factory):
    """grid-2 with five dots: small enough to evaluate many sequences in a test."""
    with open(resolve("grid-2")) as f:
        data = yaml.safe_load(f)
    data["name"] = "five-dots"
    data["tasks"] = [t for t in data["tasks"] if t["name"] in ("dot-00", "dot-03", "dot-05", "dot-10", "dot-15")]
    path = tmp_path_factory.mktemp("scen") / "five.yaml"
    path.write_text(yaml.safe_dump(data))
    return Problem.build(load(str(path)), seed=0)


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


def test_baselines_and_lower_bound(five_dots):
    pb = five_dots
    g = greedy_sequence(pb)
    assert pb.feasible(g)
    singles = single_arm_sequences(pb)
    assert singles and all(len({r for _, r in s}) == 1 for s in singles)
    lb = lower_bound(pb)
    for seq in [g] + singles:
        ev = evaluate(pb, seq)
        assert ev.ok and lb <= ev.makespan
    assert lb > 0 and math.isfinite(lb)


def test_exact_lower_bound_is_the_best_split_and_order(five_dots):
    """The subset DP equals brute force over every split of the tasks between the two arms
    and every order (straight joint motions at the speed limit, no collisions)."""
    import itertools

    from core.search.baselines import _exact_min_max, _sum_bound

    pb = five_dots
    arms = pb.scenario.scene.arms

    def tour(r, order):
        t, q = 0.0, arms[r].rest
        for task in order:
            if r not in pb.robots_for(task):
                return math.inf
            d, q = pb.motion_time(r, q, task)
            t += d
        return t

    best = math.inf
    n = pb.n_tasks
    for mask in range(1 << n):
        mine = [t for t in range(n) if mask >> t & 1]
        theirs = [t for t in range(n) if not mask >> t & 1]
        a = min(tour(0, p) for p in itertools.permutations(mine))
        b = min(tour(1, p) for p in itertools.permutations(theirs))
        best = min(best, max(a, b))
    assert _exact_min_max(pb) == pytest.approx(best, rel=1e-12)
    assert lower_bound(pb) >= _sum_bound(pb)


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


def test_screening_plans_only_neighbours_whose_estimate_beats_the_current(five_dots):
    from core.search.estimate import estimate

    pb = five_dots
    (seq,) = [s for s in single_arm_sequences(pb) if s[0][1] == 0]
    current = evaluate(pb, seq).makespan
    search = Search(pb, SearchSettings(batch=4, screen_tries=8), seed=0)
    cands, skipped = search._neighbours(seq, current, np.random.default_rng(0))
    assert cands and all(estimate(search.table, c) < current for c in cands)
    assert skipped == search.screened and len(cands) + skipped <= 32
    plain = Search(pb, SearchSettings(batch=4, screen=False), seed=0)
    cands, skipped = plain._neighbours(seq, current, np.random.default_rng(0))
    assert len(cands) == 4 and skipped == 0


@pytest.mark.parametrize("name,count", [("five", 16), ("grid-2", 4), ("bin-2", 2), ("grid-4", 2), ("logo-small", 1)])
def test_lower_bound_holds_for_every_planned_sequence(five_dots, name, count):
    """Every motion of every plan respects the joint limits and stops at each task pose, so no
    planned makespan, of random sequences or of a short search's best, is below the bound."""
    pb = five_dots if name == "five" else Problem.build(load(name), seed=0)
    lb = lower_bound(pb)
    rng = np.random.default_rng(11)
    makespans = []
    for _ in range(count):
        ev = evaluate(pb, random_round_robin(pb, rng))
        assert ev.ok
        makespans.append(ev.makespan)
    if name in ("five", "grid-2"):  # a search's best, where it is quick
        best = Search(pb, SearchSettings(max_evaluations=8), seed=1).run().best
        makespans.append(best.makespan)
    assert lb > 0 and all(lb <= m + 1e-9 for m in makespans), (lb, makespans)


def test_the_path_bound_is_what_informs_on_a_dense_drawing(grid2):
    """40 dots close together: the cheapest way into each dot is a tiny hop, but the arms'
    paths still have to span every dot: the path bound is well above the sum of cheapest
    hops and at least the plain spanning tree shared by the arms, and it is what
    `lower_bound` reports at this size."""
    import yaml

    from core.io import authoring
    from core.io.scenario import from_dict, resolve
    from core.io.stipple import picture_dots, word_image
    from core.search.baselines import _hop_graph, _path_bound, _spanning_tree, _sum_bound
    from core.search.estimate import DurationTable

    dots = picture_dots(word_image("HI"), 40, centre=(0.0, 0.35), width_m=0.3)
    with open(resolve("grid-2")) as f:
        data = authoring.with_dots(yaml.safe_load(f), dots)
    pb = Problem.build(from_dict(data), seed=0)
    tree, cheap = _path_bound(pb), _sum_bound(pb)
    plain = _spanning_tree(_hop_graph(DurationTable.build(pb, bound=True)))[0] / pb.n_robots
    assert tree > 1.05 * cheap and tree >= plain - 1e-12, (tree, cheap, plain)
    assert lower_bound(pb) == pytest.approx(tree)
    ev = evaluate(pb, greedy_sequence(pb))
    assert ev.ok and tree <= ev.makespan


def test_the_estimate_times_motions_blocked_by_the_bin_walls_along_static_paths():
    """Straight from one bin to the other runs into the walls: the estimate takes the static
    path the planner's guide would, so a single arm's estimate comes near its plan."""
    from core.search.estimate import DurationTable, estimate

    pb = Problem.build(load("bin-2"), seed=0)
    table = DurationTable.build(pb)
    straight = DurationTable.build(pb, bound=True)
    seq = single_arm_sequences(pb)[0]
    planned = evaluate(pb, seq).makespan
    # straight lines: far too optimistic (the ways down and up along the tool axis count in both)
    assert estimate(straight, seq) < 0.75 * planned
    assert 0.85 * planned < estimate(table, seq) <= planned
    assert pb.paths.planned > 0  # the static paths, shared with the planner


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


def test_an_object_put_down_in_the_way_of_an_arm_still_at_work_is_seen(bin2):
    """`_others_clear`: the object the left arm puts down at t=1 s is where the right arm's
    hand is until t=3 s; once that arm is back at rest nothing is in the way."""
    from core.model.plan import Carry
    from core.model.timing import path_times, rest_to_rest
    from core.model.trajectory import Trajectory
    from core.search.sequence import _others_clear

    pb = Problem.build(bin2, seed=0)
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
    assert not _others_clear(pb, plan, 0, 1.0)
    assert _others_clear(pb, plan, 0, away.end_time)


@pytest.mark.parametrize("k", [1, 2, 3])
def test_the_path_forest_bound_is_below_the_best_k_paths(k):
    """Brute force over every order and split of six nodes into k paths from node 0: the
    relaxation stays below the best of them (any multipliers keep it valid) and never falls
    below the plain spanning tree."""
    import itertools

    from core.search.baselines import _spanning_tree, path_forest_bound

    rng = np.random.default_rng(k)
    for trial in range(5):
        pts = rng.uniform(0, 1, (7, 2))
        w = np.linalg.norm(pts[:, None] - pts[None], axis=2)
        w[0, 1:] = w[1:, 0] = w[0, 1:] + rng.uniform(0.5, 1.5)  # leaving rest costs more than a hop
        np.fill_diagonal(w, np.inf)
        best = math.inf
        for order in itertools.permutations(range(1, 7)):
            for cuts in itertools.combinations(range(1, 6), k - 1):
                total, start = 0.0, 0
                for end in list(cuts) + [6]:
                    path = (0,) + order[start:end]
                    total += sum(w[a, b] for a, b in zip(path, path[1:]))
                    start = end
                best = min(best, total)
        bound = path_forest_bound(w, k)
        assert _spanning_tree(w)[0] - 1e-9 <= bound <= best + 1e-9, (trial, bound, best)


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
    from core.model.plan import Plan
    from core.model.timing import min_duration, rest_to_rest
    from core.search.sequence import _plan_goal, _plan_pair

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
        out = _plan_pair(pb, plan, t, b, 0.0, ((t, b),))
        first = _plan_goal(pb, plan, t, b, goal, 0.0, ((t, b),))
        assert out.record.finish_s <= first.record.finish_s + 1e-9
        if out.record.finish_s < 3.0 <= first.record.finish_s:
            (touch,) = [time for kind, time in out.record.events if kind == "touch"]
            q = out.plan.trajectories[b].at(np.array([touch]))[0]
            assert min(np.abs(q - o.configurations[0]).max() for o in goal.options) < 1e-6
            taken += 1
    assert taken, blocked
