"""State and edge checks per second in the grid scenarios, broad phase + FCL vs FCL alone.

    .venv/bin/python -m benchmarks.bench_collision

States are what a planner asks about: each arm somewhere on a straight joint motion between
two of its task goals or its rest pose (mostly free, sometimes close to the other arms).
Both variants check the same states in the same process; the ratio is the figure to watch.
"""
from __future__ import annotations

import time

import numpy as np

from benchmarks.results import recorded
from core.collision.checker import CollisionChecker, WorldBatch
from core.collision.joint_motions import motion_free, motion_samples, motions_free
from core.io import scenario
from core.planning.reachability import analyse


def planner_like_states(sc, n: int, rng) -> WorldBatch:
    reach = analyse(sc)
    qs = []
    for a, arm in enumerate(sc.scene.arms):
        pool = [arm.rest] + [g.configurations[0] for (t, r), g in reach.goals.items() if r == a]
        pool = np.array(pool)
        i, j = rng.integers(len(pool), size=(2, n))
        s = rng.uniform(0, 1, (n, 1))
        qs.append(pool[i] + s * (pool[j] - pool[i]))
    return WorldBatch(tuple(qs))


def timed(fn, repeats=3) -> float:
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def every_sample(checker, starts, ends, others) -> np.ndarray:
    """The batched edge check as it was before the coarse-to-fine pass: every sample of every
    motion in one call."""
    q, edge, _ = motion_samples(starts, ends, 0.05)
    blocked = np.zeros(len(starts), bool)
    np.logical_or.at(blocked, edge, checker.check_arm(0, q, others))
    return ~blocked


def compiled_against_numpy(name, sc, checker, batch) -> None:
    """The compiled first level and the coarse-to-fine edge check against the numpy first
    level checking every sample (the code before either), same states, same process;
    every variant's verdicts equal FCL's alone on every sample."""
    ref = CollisionChecker(sc.scene, compiled=False)
    assert np.array_equal(checker.check(batch), ref.check(batch))
    t_new = timed(lambda: checker.check(batch, focus=0), 5)
    t_old = timed(lambda: ref.check(batch, focus=0), 5)
    starts, ends = batch.q[0][:200], batch.q[0][200:400]
    others = [q[0] for q in batch.q]
    now = motions_free(checker, 0, starts, ends, resolution_rad=0.05, others=others)
    q, edge, _ = motion_samples(starts, ends, 0.05)
    exact = np.ones(200, bool)
    full = [np.broadcast_to(o, (len(q), len(o))) for o in others]
    full[0] = q
    np.logical_and.at(exact, edge, ~checker.check(WorldBatch(tuple(full)), focus=0, broad_phase=False))
    assert np.array_equal(now, exact) and np.array_equal(every_sample(ref, starts, ends, others), exact)
    e_old = timed(lambda: every_sample(ref, starts, ends, others))
    e_mid = timed(lambda: every_sample(checker, starts, ends, others))
    e_new = timed(lambda: motions_free(checker, 0, starts, ends, resolution_rad=0.05, others=others))
    print(f"  compiled first level vs numpy      : one arm vs the others {t_old / 2000 * 1e6:.1f} -> "
          f"{t_new / 2000 * 1e6:.1f} us/state ({t_old / t_new:.2f}x)")
    print(f"  200 batched edges, {int(exact.sum()):3d} free        : numpy, every sample {e_old / 200 * 1e3:.2f} -> "
          f"compiled {e_mid / 200 * 1e3:.2f} -> compiled coarse to fine {e_new / 200 * 1e3:.3f} ms/edge "
          f"(**{e_old / e_new:.1f}x**); same verdicts as FCL alone on every sample")


def main() -> None:
    rng = np.random.default_rng(0)
    for name in ("grid-2", "grid-4"):
        sc = scenario.load(name)
        checker = CollisionChecker(sc.scene)
        R = len(sc.scene.arms)
        batch = planner_like_states(sc, 2000, rng)
        n_ref = 200
        ref_batch = WorldBatch(tuple(q[:n_ref] for q in batch.q))
        hit = checker.check(batch)
        t_fast = timed(lambda: checker.check(batch), 5)
        free = WorldBatch(tuple(q[~hit] for q in batch.q))
        colliding = WorldBatch(tuple(q[hit] for q in batch.q))
        t_free = timed(lambda: checker.check(free), 5) / max(free.size, 1) * 1e6
        t_col = timed(lambda: checker.check(colliding), 5) / max(colliding.size, 1) * 1e6
        t_ref = timed(lambda: checker.check(ref_batch, broad_phase=False), 1)
        assert np.array_equal(hit[:n_ref], checker.check(ref_batch, broad_phase=False))
        us_fast, us_ref = t_fast / 2000 * 1e6, t_ref / n_ref * 1e6
        print(f"{name}: {R} arms, {hit.mean() * 100:.1f}% of states in collision")
        compiled_against_numpy(name, sc, checker, batch)
        print(f"  full-scene state check, batch 2000 : {us_fast:8.1f} us/state  ({1e6 / us_fast:9.0f} states/s)")
        print(f"    of which free / colliding states : {t_free:8.1f} / {t_col:.1f} us/state")
        print(f"  same states, FCL alone             : {us_ref:8.1f} us/state  ({1e6 / us_ref:9.0f} states/s)")
        print(f"  ratio                              : {us_ref / us_fast:8.1f}x  (target < 20 us per two-arm state)")
        # one arm against the others at the same instants (the space-time planner's call)
        t_arm = timed(lambda: checker.check(batch, focus=0))
        print(f"  one arm vs the others, batch 2000  : {t_arm / 2000 * 1e6:8.1f} us/state")
        # edges: straight motions of arm 0 between planner-like states, others fixed
        starts, ends = batch.q[0][:200], batch.q[0][200:400]
        others = [q[0] for q in batch.q]
        free_edges = 0

        def edges():
            nonlocal free_edges
            free_edges = sum(
                motion_free(checker, 0, a, b, resolution_rad=0.05, others=others) for a, b in zip(starts, ends)
            )

        t_edge = timed(edges, 1)
        samples = sum(int(np.ceil(np.max(np.abs(b - a)) / 0.05)) for a, b in zip(starts, ends))
        print(f"  edge checks (0.05 rad resolution)  : {t_edge / 200 * 1e3:8.2f} ms/edge  ({200 / t_edge:7.0f} edges/s,"
              f" {samples / 200:.0f} samples/edge, {free_edges} of 200 free)")
        ok = motions_free(checker, 0, starts, ends, resolution_rad=0.05, others=others)
        assert int(ok.sum()) == free_edges
        t_batch = timed(lambda: motions_free(checker, 0, starts, ends, resolution_rad=0.05, others=others))
        print(
            f"  same 200 edges in one batched call : {t_batch / 200 * 1e3:8.2f} ms/edge  ({200 / t_batch:7.0f} edges/s,"
            f" {t_edge / t_batch:.1f}x)"
        )


if __name__ == "__main__":
    with recorded("bench_collision"):
        main()
