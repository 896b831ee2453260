"""The baselines and the lower bound: greedy, single arm, and a bound no plan within the joint
limits can beat (exact split and order for small problems, the path bound for large ones)."""
import math

import numpy as np
import pytest
import yaml

from core.io.scenario import load, resolve
from core.search.baselines import greedy_sequence, lower_bound, single_arm_sequences
from core.search.descent import Search, SearchSettings, random_round_robin
from core.search.sequence import Problem, evaluate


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


@pytest.mark.parametrize("name,count", [("five", 16), ("grid-2", 2), ("bin-2", 1), ("grid-4", 1), ("logo-small", 1)])
def test_lower_bound_holds_for_every_planned_sequence(request, name, count):
    """Every motion of every plan respects the joint limits and stops at each task pose, so no
    planned makespan, of random sequences or of a short search's best, is below the bound."""
    shared = {"five": "five_dots", "bin-2": "bin2_problem"}  # built once per worker, only where asked for
    pb = request.getfixturevalue(shared[name]) if name in shared else Problem.build(load(name), seed=0)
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

    from core.io import authoring
    from core.io.scenario import from_dict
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


def test_baselines_on_workers_match_the_serial_ones_and_a_late_single_is_dropped(five_dots):
    """Planned on a pool the baselines are the serial ones (an evaluation is a function of its
    sequence); a single arm not back in time is skipped, said, and its worker replaced."""
    import time

    from core.model.budget import Stop
    from core.search.baseline_plans import SKIPPED_NOTE, Baselines
    from core.search.pools import make_pool

    pb = five_dots
    serial = Baselines(pb, greedy=True, single=True, stop=Stop()).start().collect()
    assert serial.greedy.ok and serial.single.ok and not serial.notes
    pool = make_pool(pb, workers=2)
    try:
        got = Baselines(pb, greedy=True, single=True, stop=Stop(), pool=pool).start().collect()
        assert got.greedy.makespan == serial.greedy.makespan and got.single.makespan == serial.single.makespan
        pool.reset()  # new workers evaluate as the old ones did
        assert pool.map([(serial.greedy.sequence, math.inf)])[0][0].makespan == serial.greedy.makespan
    finally:
        pool.close()

    class Stuck:  # the greedy plan comes back, the single arms never do
        def __init__(self):
            self.submitted, self.resets, self.waits = [], 0, []

        def submit(self, item):
            self.submitted.append(item[0])
            first = len(self.submitted) == 1
            return type("P", (), {"get": lambda _, timeout=None: (
                (evaluate(pb, item[0]), 0, 0) if first else self.waits.append(timeout))})()

        def reset(self):
            self.resets += 1

    stuck = Stuck()
    until = time.perf_counter() + 0.5
    rushed = Baselines(pb, greedy=True, single=True, stop=Stop(), pool=stuck).start().collect(until)
    assert stuck.submitted[0] == serial.greedy.sequence and len(stuck.submitted) == 1 + len(single_arm_sequences(pb))
    assert rushed.greedy.makespan == serial.greedy.makespan and rushed.single is None
    assert rushed.notes == (SKIPPED_NOTE,) and stuck.resets == 1 and len(stuck.waits) == 1 and stuck.waits[0] <= 0.5
    unbounded = Stuck()  # no time limit: the single arms are waited for as long as they take
    Baselines(pb, greedy=True, single=True, stop=Stop(), pool=unbounded).start().collect()
    assert unbounded.waits[0] is None
