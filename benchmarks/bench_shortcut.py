"""What graph shortcutting gains: the makespan before and after on one search's plan, the
time it takes, and whether the result is still certified and within every limit as exported.

    .venv/bin/python -m benchmarks.bench_shortcut [--scenarios grid-2 bin-2 word-128] [--seed 0]
        [--time-limit 30] [--workers 2]

Each scenario is solved once without shortcutting (a descent of `--time-limit` seconds);
that plan is then shortcut (`core.execution.shortcut`, with cold static paths: the solve's
own would be warm) and the result checked by the verifier at the scenario's clearance and,
written as trajectories.csv at 100 Hz, by `verify_csv`. The table lands in RESULTS.md.
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time

from benchmarks.bench_budget import word_scenario
from benchmarks.results import recorded
from core import SolveSettings, load, solve
from core.execution.shortcut import shortcut_plan
from core.io.export import write_trajectories_csv
from core.motion.static_paths import StaticPaths
from core.verify.verifier import verify, verify_csv


def one(name: str, seed: int, time_limit: float, workers: int) -> str:
    sc = word_scenario(int(name.split("-")[1])) if name.startswith("word-") else load(name)
    res = solve(sc, SolveSettings(time_limit_s=time_limit, seed=seed, workers=workers, shortcut=False, png=False,
                                  schedule=False, ros2=False))
    if not res.verified:
        return f"| {name} | {seed} | not verified: {res.why_not_verified()} | | | | | |"
    paths = StaticPaths(sc.scene, seed=seed, clearance_m=res.clearance_m)
    t = time.perf_counter()
    plan, rep = shortcut_plan(res.plan, sc.tasks, paths, res.clearance_m, sc.named_precedence())
    seconds = time.perf_counter() - t
    report = verify(plan, sc.tasks, clearance_m=res.clearance_m)
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "trajectories.csv")
        write_trajectories_csv(path, plan, 100.0)
        csv = verify_csv(path, plan, sc.tasks, clearance_m=res.clearance_m)
    before, after = res.plan.makespan, plan.makespan
    gain = 100 * (before - after) / before
    return (f"| {name} | {seed} | {res.evaluations} | {before:.2f} s | {after:.2f} s | {gain:.1f}% "
            f"| {rep.taken} / {rep.tried} | {seconds:.1f} s | {report.ok and report.certified} | {csv.ok} | "
            f"{rep.why_not or ''} |")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenarios", nargs="+", default=["grid-2", "bin-2", "word-128"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    print(f"plans: descent, {args.time_limit:g} s, {args.workers} workers, seed {args.seed}, without shortcutting; "
          "then shortcut with cold static paths")
    print("| scenario | seed | sequences | makespan | shortcut | gain | motions replaced / tried | took "
          "| certified | CSV at 100 Hz verified | why kept |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name in args.scenarios:
        print(one(name, args.seed, args.time_limit, args.workers), flush=True)


if __name__ == "__main__":
    with recorded("bench_shortcut"):
        main()
