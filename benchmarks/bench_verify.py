"""How long the independent verifier takes on a plan, and graph shortcutting, which runs the
verifier's certified check on every motion it tries: this code beside a base revision, one
after the other in this run.

    .venv/bin/python -m benchmarks.bench_verify --base REV [--scenarios bin-2 grid-2 strokes-2]

Per scenario, each revision plans the greedy sequence (the same plan in both where the
planner is unchanged: the table shows the makespans), verifies it three times (the quickest
kept) and shortcuts it once from cold static paths. The table lands in RESULTS.md.
"""
from __future__ import annotations

import argparse
import sys

from benchmarks.base_revision import ROOT, checkout, run_in
from benchmarks.results import write_section

_SCRIPT = r"""
import json, sys, time
from core.io.scenario import load
from core.api.settings import SolveSettings
from core.api.run import solve
from core.execution.shortcut import shortcut_plan
from core.planning.task_planner import PlannerSettings
from core.search.sequence import Problem
from core.verify.verifier import verify
sc = load(sys.argv[1])
res = solve(sc, SolveSettings(method="greedy", png=False, ros2=False, shortcut=False, smooth=False, baselines=False))
times = []
for _ in range(3):
    t = time.perf_counter()
    rep = verify(res.plan, sc.tasks, clearance_m=sc.clearance())
    times.append(time.perf_counter() - t)
pb = Problem.build(sc, seed=0, settings=PlannerSettings(clearance_m=sc.clearance()))
t = time.perf_counter()
after, short = shortcut_plan(res.plan, sc.tasks, pb.paths, sc.clearance())
print(json.dumps([res.plan.makespan, min(times), rep.ok, time.perf_counter() - t, after.makespan]))
"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--base", required=True, help="the revision to time beside this code")
    ap.add_argument("--scenarios", nargs="+", default=["bin-2", "grid-2", "strokes-2"])
    args = ap.parse_args()
    lines = [f"Greedy plans verified (quickest of three) and shortcut from cold static paths, revision {args.base} "
             "and this code one after the other in this run.", "",
             "| scenario | code | makespan [s] | verify [s] | verified | ratio | shortcut [s] | after [s] | ratio |",
             "|---|---|---|---|---|---|---|---|---|"]
    with checkout(args.base) as tree:
        for name in args.scenarios:
            base = run_in(tree, _SCRIPT, name)
            this = run_in(ROOT, _SCRIPT, name)
            for label, r in ((args.base, base), ("this", this)):
                row = (f"| {name} | {label} | {r[0]:.2f} | {r[1]:.3f} | {r[2]} | {r[1] / base[1]:.2f} | {r[3]:.2f} | "
                       f"{r[4]:.2f} | {r[3] / base[3]:.2f} |")
                print(row, flush=True)
                lines.append(row)
    write_section("bench_verify", "python -m benchmarks.bench_verify " + " ".join(sys.argv[1:]), lines + [""])


if __name__ == "__main__":
    main()
