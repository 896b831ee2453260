"""Perturbed executions of solved plans: how many collide honouring the plan graph, and how
many by the clock alone (the comparison that shows why the graph exists), with the makespan
reached against the planned one and how long it took to build the graph.

    .venv/bin/python -m benchmarks.bench_execute [--scenarios grid-2 bin-2 ...] [--seeds 0 1 2]
        [--runs 100] [--time-limit 30]

Each scenario and seed is solved (a descent of `--time-limit` seconds), its graph built, and
`--runs` perturbations drawn (start delays uniform in 0-1 s per arm, speed scales 0.6-1.0,
one pause of up to 1 s per arm); the same perturbations run in both modes, every run checked
by the verifier's certified collision check. The section lands in benchmarks/RESULTS.md.
"""
from __future__ import annotations

import argparse
import time

from benchmarks.results import recorded
from core import SolveSettings, load, solve
from core.execution.graph import build_schedule
from core.execution.simulate import run_many


def one(name: str, seed: int, runs: int, time_limit: float) -> tuple[str, int, int, int]:
    """One scenario and seed: (its table row, graph collisions, clock collisions, runs)."""
    sc = load(name)
    res = solve(sc, SolveSettings(time_limit_s=time_limit, seed=seed, png=False, schedule=False, ros2=False))
    if not res.verified:
        return f"| {name} | {seed} | not verified: {res.why_not_verified()} | | | | | | |", 0, 0, 0
    t = time.perf_counter()
    schedule = build_schedule(res.plan, res.clearance_m, sc.named_precedence())
    built = time.perf_counter() - t
    graph, clock = run_many(res.plan, sc.tasks, schedule, ("graph", "clock"), runs=runs, seed=seed)
    row = (f"| {name} | {seed} | {res.plan.makespan:.2f} s | {schedule.n_nodes} / {len(schedule.edges)} / "
           f"{built:.1f} | {graph.collided}/{runs} | {clock.collided}/{runs} | {clock.near}/{runs} | "
           f"{graph.makespan_ratio:.2f} / {clock.makespan_ratio:.2f} | "
           + ", ".join(f"{w:.2f} s" for w in graph.mean_wait_s) + " |")
    return row, graph.collided, clock.collided, runs


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenarios", nargs="+", default=["grid-2", "bin-2", "logo-large", "logo-small", "grid-4"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument("--jobs", type=int, default=1, help="scenario-seed pairs run side by side (processes)")
    args = ap.parse_args(argv)
    print(f"runs per scenario and seed: {args.runs}; perturbations: delay 0-1 s, speed x0.6-1.0, one pause of up to "
          f"1 s per arm; plans: descent, {args.time_limit:g} s, 1 worker; {args.jobs} pair(s) at a time")
    print("| scenario | seed | makespan | graph: nodes / edges / build s | graph: collided | clock: collided "
          "| clock: nearer than the clearance | makespan reached, graph / clock (x plan) | mean wait per arm |")
    print("|---|---|---|---|---|---|---|---|---|")
    todo = [(name, seed, args.runs, args.time_limit) for name in args.scenarios for seed in args.seeds]
    rows = []
    if args.jobs > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(args.jobs) as pool:
            for r in pool.map(one, *zip(*todo)):  # in order, each as soon as it and those before it are done
                rows.append(r)
                print(r[0], flush=True)
    else:
        for job in todo:
            rows.append(one(*job))
            print(rows[-1][0], flush=True)
    graph, clock, runs = (sum(r[k] for r in rows) for k in (1, 2, 3))
    print(f"\nin all: {graph} of {runs} runs collided honouring the graph, {clock} by the clock alone")


if __name__ == "__main__":
    with recorded("bench_execute"):
        main()
