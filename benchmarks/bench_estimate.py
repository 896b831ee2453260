"""How well the search's two estimates rank sequences: random round-robin sequences planned in
full (no pruning bound), then the rank correlation (Spearman) of each estimate with the
planned makespans, and the estimates' cost per sequence, in one run.

    .venv/bin/python -m benchmarks.bench_estimate --scenario bin-2 --sequences 80 --seed 11

On bin-2 (two grippers in two shared bins) the plain estimate, which ignores the other arm,
does not rank at all; the conflict estimate (`core.search.conflicts`) is meant to, and this
measures how far it does (RESULTS.md has the figures).
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.stats import spearmanr

from benchmarks.results import recorded
from core.io.scenario import load
from core.search.conflicts import ConflictEstimate
from core.search.descent import random_round_robin
from core.search.estimate import DurationTable, estimate
from core.search.pools import ProcessPool
from core.search.sequence import Problem, evaluate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="bin-2")
    ap.add_argument("--sequences", type=int, default=40)
    ap.add_argument("--seed", type=int, default=11, help="draws the sequences (the plans use seed 0)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    problem = Problem.build(load(args.scenario), seed=0)
    rng = np.random.default_rng(args.seed)
    seqs: list = []
    for _ in range(100 * args.sequences):
        if len(seqs) == args.sequences:
            break
        s = random_round_robin(problem, rng)
        if s not in seqs:
            seqs.append(s)
    clock = time.perf_counter()
    if args.workers > 1:
        pool = ProcessPool(problem, args.workers)
        evs = [e for e, _, _ in pool.map([(s, math.inf) for s in seqs])]
        pool.close()
    else:
        evs = [evaluate(problem, s) for s in seqs]
    planned_s = time.perf_counter() - clock
    done = [(s, e.makespan) for s, e in zip(seqs, evs) if e.ok]
    ms = np.array([m for _, m in done])
    table = DurationTable.build(problem)
    conflicts = ConflictEstimate(problem)
    clock = time.perf_counter()
    plain = np.array([estimate(table, s) for s, _ in done])
    plain_s = time.perf_counter() - clock
    clock = time.perf_counter()
    waiting = np.array([conflicts(s) for s, _ in done])
    cold_s = time.perf_counter() - clock
    clock = time.perf_counter()
    waiting = np.array([conflicts(s) for s, _ in done])
    warm_s = time.perf_counter() - clock
    n = max(len(done), 1)
    print(f"{args.scenario}: {len(done)} of {len(seqs)} sequences planned in {planned_s:.0f} s; "
          f"planned makespan mean {ms.mean():.2f} s, best {ms.min():.2f} s")
    print(f"  plain estimate:    rank correlation {spearmanr(plain, ms)[0]:+.2f}, mean {plain.mean():.2f} s, "
          f"{plain_s / n * 1e6:.0f} us per sequence")
    print(f"  conflict estimate: rank correlation {spearmanr(waiting, ms)[0]:+.2f}, mean {waiting.mean():.2f} s, "
          f"{cold_s / n * 1e3:.1f} ms per sequence cold, {warm_s / n * 1e3:.1f} ms warm "
          f"({cold_s / max(plain_s, 1e-12):.0f}x the plain estimate cold)")
    top = np.argsort(waiting)[: max(1, len(done) // 8)]
    print(f"  the best eighth by the conflict estimate plans to a mean {ms[top].mean():.2f} s "
          f"(all: {ms.mean():.2f} s; the best eighth by the plain estimate: "
          f"{ms[np.argsort(plain)[: max(1, len(done) // 8)]].mean():.2f} s)")


if __name__ == "__main__":
    with recorded("bench_estimate"):
        main()
