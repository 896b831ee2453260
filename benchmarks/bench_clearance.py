"""What the clearance and the certified checks cost: planning time per sequence and
makespan, at the default clearance against 0 mm, and against the code before certified
checks (a git revision, planned in a subprocess in the same run, on the same sequences).

    .venv/bin/python -m benchmarks.bench_clearance [--sequences 6 3 2] [--base 474a67c]

For each scenario (grid-2, bin-2, the 128-dot word), random round-robin sequences are
planned one after another on one problem (its static paths warm up, as in a search), by:
the base revision; this code at 0 mm; this code at the default clearance. Every plan of
this code is checked by the verifier at its clearance. Writes the table to RESULTS.md.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

import numpy as np

from benchmarks.base_revision import checkout, run_in
from benchmarks.bench_budget import word_scenario
from benchmarks.results import write_section
from core.io.scenario import load
from core.model.contacts import DEFAULT_CLEARANCE_M
from core.planning.task_planner import PlannerSettings
from core.search.descent import random_round_robin
from core.search.sequence import Problem, evaluate
from core.verify.verifier import verify

SCENARIOS = ("grid-2", "bin-2", "word-128")

_BASE_SCRIPT = r"""
import json, sys, time
from core.io.scenario import load
from core.search.sequence import Problem, evaluate
name, seqs = sys.argv[1], json.loads(sys.argv[2])
if name.startswith("word-"):
    from benchmarks.bench_budget import word_scenario
    sc = word_scenario(int(name.split("-")[1]))
else:
    sc = load(name)
pb = Problem.build(sc, seed=0)
out = []
for seq in seqs:
    t = time.perf_counter()
    ev = evaluate(pb, tuple(tuple(p) for p in seq))
    out.append([time.perf_counter() - t, ev.makespan if ev.ok else None])
print(json.dumps(out))
"""


def scenario(name: str):
    return word_scenario(int(name.split("-")[1])) if name.startswith("word-") else load(name)


def plan_here(sc, seqs, clearance: float) -> list[tuple[float, float | None, bool]]:
    """(seconds, makespan or None, verified at the clearance) per sequence."""
    pb = Problem.build(sc, seed=0, settings=PlannerSettings(clearance_m=clearance))
    out = []
    for seq in seqs:
        t = time.perf_counter()
        ev = evaluate(pb, seq)
        sec = time.perf_counter() - t
        ok = bool(ev.ok and verify(ev.plan, sc.tasks, clearance_m=clearance).ok)
        out.append((sec, ev.makespan if ev.ok else None, ok))
    return out


def plan_base(tree: str, name: str, seqs) -> list[tuple[float, float | None]]:
    return [tuple(x) for x in run_in(tree, _BASE_SCRIPT, name, json.dumps([list(map(list, s)) for s in seqs]))]


def mean(xs):
    xs = [x for x in xs if x is not None]
    return statistics.fmean(xs) if xs else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenarios", nargs="+", default=list(SCENARIOS))
    ap.add_argument("--sequences", type=int, nargs="+", default=[6, 3, 2], help="per scenario, in order")
    ap.add_argument("--base", default="474a67c", help="the revision to compare with (before certified checks)")
    args = ap.parse_args()
    c = DEFAULT_CLEARANCE_M
    lines = [f"| scenario | sequences | s/sequence {args.base} | s/sequence 0 mm | s/sequence {c * 1000:g} mm | "
             f"time {c * 1000:g} mm / {args.base} | makespan {args.base} | makespan 0 mm | makespan {c * 1000:g} mm | "
             f"makespan {c * 1000:g} mm / 0 mm | verified 0 mm | verified {c * 1000:g} mm |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    with checkout(args.base) as tree:
        for k, name in enumerate(args.scenarios):
            n = args.sequences[min(k, len(args.sequences) - 1)]
            sc = scenario(name)
            pb = Problem.build(sc, seed=0, settings=PlannerSettings(clearance_m=c))
            seqs = [random_round_robin(pb, np.random.default_rng(s)) for s in range(n)]
            base = plan_base(tree, name, seqs)
            zero = plan_here(sc, seqs, 0.0)
            dflt = plan_here(sc, seqs, c)
            tb, t0, tc = (mean(x[0] for x in r) for r in (base, zero, dflt))
            mb, m0, mc = (mean(x[1] for x in r) for r in (base, zero, dflt))
            row = (f"| {name} | {n} | {tb:.2f} | {t0:.2f} | {tc:.2f} | {tc / tb:.2f}x | {mb:.2f} | {m0:.2f} | "
                   f"{mc:.2f} | {mc / m0:.3f} | {sum(x[2] for x in zero)}/{n} | {sum(x[2] for x in dflt)}/{n} |")
            print(row, flush=True)
            lines.append(row)
    how = "python -m benchmarks.bench_clearance " + " ".join(sys.argv[1:])
    print(write_section("bench_clearance", how.strip(), lines))


if __name__ == "__main__":
    main()
