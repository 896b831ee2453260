"""Per-task planning time, success and fallback rates, and ST-RRT* against OMPL's RRT.

For each scenario and seed, a random round-robin sequence is planned task by task (so each
task is planned with every earlier arm trajectory fixed, as in a sequence evaluation),
first with a cold static-path cache, then again with the cache the previous seeds filled
(as in a search, where the same configurations recur). Every resulting plan goes through
the independent verifier at the clearance it was planned for. Then the first motion of
some tasks (to the approach pose) is solved again by the tree search alone and by OMPL's RRT
in a SpaceTimeStateSpace, on the same frozen queries. Writes the tables to RESULTS.md.

    .venv/bin/python -m benchmarks.bench_planner [--seeds 20] [--scenarios grid-2 grid-4 bin-2 logo-small logo-large]
        [--base REV [--side-seeds 5]] [--strokes]

With `--strokes`, only a table of the scenarios' strokes against dots at their first points
(the same reach), planned from cold in the same sequences.

With `--base`, first a side-by-side table: the greedy sequence and `--side-seeds` random
round-robin sequences of each scenario, each planned from a cold static-path cache, by
revision REV and by this code, one after the other in subprocesses of this run.
"""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace

import numpy as np

from benchmarks.base_revision import ROOT, checkout, run_in
from benchmarks.results import write_section
from core.collision.worlds import PlanWorld
from core.io.scenario import builtin_names, load
from core.model.plan import Plan
from core.motion.ompl_bridge import plan_space_time_ompl
from core.motion.query import SpaceTimeQuery
from core.motion.strrt import STRRTSettings, STRRTStar
from core.planning.task_planner import PlannerSettings
from core.search.baselines import greedy_sequence
from core.search.moves import random_round_robin
from core.search.sequence import PrefixCache, Problem, evaluate
from core.verify.verifier import verify


def run_sequence(problem: Problem, seq):
    """The product's own evaluation of `seq` (its seeding, its IK goals, its settings): one
    row per planned pair, the verifier's report, the plan and the frozen first-motion query
    of every pair (from the prefix the evaluation cached)."""
    cache = PrefixCache()
    ev = evaluate(problem, seq, cache=cache)
    rows = [dict(seconds=s.seconds, ok=True, fallback=s.fallback, timed_out=s.timed_out, direct=s.direct,
                 motions=s.motions, refined=s.refined) for s in ev.task_stats]
    if ev.status == "failed":
        rows.append(dict(seconds=np.nan, ok=False, fallback=False, why=ev.reason))
    queries = []
    for k, (i, a) in enumerate(seq[: len(ev.task_stats)]):
        plan = cache.longest(seq[:k])[1].plan if k else Plan.initial(problem.scenario.scene)
        t0 = plan.escape_from[a] if plan.escape_from[a] is not None else 0.0
        goal = problem.reach.goals[(i, a)]
        queries.append((plan, a, plan.trajectories[a].at(t0), t0, (goal.approaches or goal.configurations)[0]))
    tasks = [problem.scenario.tasks[i] for i, _ in seq]
    rep = verify(ev.plan, tasks, clearance_m=problem.settings.clearance_m) if ev.ok else None
    return rows, rep, ev, queries


_SIDE_SCRIPT = r"""
import json, sys, time
import numpy as np
from core.io.scenario import load
from core.planning.task_planner import PlannerSettings
from core.search.baselines import greedy_sequence
from core.search.descent import random_round_robin
from core.search.sequence import Problem, evaluate
name, seeds = sys.argv[1], int(sys.argv[2])
sc = load(name)
pb = Problem.build(sc, seed=0, settings=PlannerSettings(clearance_m=sc.clearance()))
seqs = [greedy_sequence(pb)] + [random_round_robin(pb, np.random.default_rng(s)) for s in range(seeds)]
out = []
for seq in seqs:
    t = time.perf_counter()
    ev = evaluate(pb.with_fresh_paths(), seq)
    out.append([time.perf_counter() - t, ev.makespan if ev.ok else None, [x.seconds for x in ev.task_stats]])
print(json.dumps(out))
"""


def side_by_side(base: str, scenarios, seeds: int) -> list[str]:
    """Table rows: per scenario, revision `base` then this code on the same cold sequences."""
    lines = [f"Side by side, cold static paths: the greedy sequence and {seeds} random round-robin sequences per "
             f"scenario, revision {base} against this code, one after the other in this run (each after an untimed "
             "run of the greedy sequence that compiles its numba kernels).", "",
             "| scenario | code | greedy [s] | greedy makespan [s] | per task median [s] | p90 | "
             "per sequence mean [s] | mean makespan [s] |", "|---|---|---|---|---|---|---|---|"]
    with checkout(base) as tree:
        for name in scenarios:
            for where in (tree, ROOT):  # compile and cache each tree's numba kernels first: not timed
                run_in(where, _SIDE_SCRIPT, name, "0")
            for label, where in ((base, tree), ("this", ROOT)):
                runs = run_in(where, _SIDE_SCRIPT, name, str(seeds))
                tasks = np.array([x for r in runs[1:] for x in r[2]])
                ms = [r[1] for r in runs[1:] if r[1] is not None]
                row = (f"| {name} | {label} | {runs[0][0]:.2f} | {runs[0][1] or float('nan'):.2f} | "
                       f"{np.median(tasks):.3f} | {pct(tasks, 90):.3f} | {np.mean([r[0] for r in runs[1:]]):.2f} | "
                       f"{np.mean(ms):.2f} |")
                print(row, flush=True)
                lines.append(row)
    return lines + [""]


def strokes_vs_dots(scenarios, seeds: int) -> list[str]:
    """Table rows: per scenario with strokes, the cold per-pair planning time of its strokes
    beside that of dots at the strokes' first points (the same reach), over the greedy
    sequence and `seeds` random round-robin sequences (the same pairs in both), and the
    goal-solving time per task (IK; a stroke's path traced and timed too)."""
    from core.model.tasks import Stipple

    lines = ["Strokes against dots of the same reach: each stroke replaced by a dot at its first point, "
             f"the greedy sequence and {seeds} random round-robin sequences of the stroke scenario planned "
             "from cold in both (the same pairs), after an untimed run that compiles the numba kernels.", "",
             "| scenario | tasks | goals per task [s] strokes / dots | per pair median [s] strokes | dots | ratio | "
             "p90 strokes | dots |", "|---|---|---|---|---|---|---|---|"]
    for name in scenarios:
        sc = load(name)
        if not any(t.kind == "stroke" for t in sc.tasks):
            continue
        dots = replace(sc, tasks=tuple(Stipple(t.name, t.points[0]) if t.kind == "stroke" else t for t in sc.tasks))
        times, builds, problems = {}, {}, {}
        for label, s in (("strokes", sc), ("dots", dots)):
            t0 = time.perf_counter()
            problems[label] = Problem.build(s, seed=0, settings=PlannerSettings(clearance_m=s.clearance()))
            builds[label] = (time.perf_counter() - t0) / len(s.tasks)
        first = problems["strokes"]
        seqs = [greedy_sequence(first)] + [random_round_robin(first, np.random.default_rng(k)) for k in range(seeds)]
        for label, pb in problems.items():
            evaluate(pb.with_fresh_paths(), seqs[0])  # compile, untimed
            times[label] = np.array([x.seconds for seq in seqs
                                     for x in evaluate(pb.with_fresh_paths(), seq).task_stats])
        med = {k: float(np.median(v)) for k, v in times.items()}
        row = (f"| {name} | {len(sc.tasks)} | {builds['strokes']:.3f} / {builds['dots']:.3f} | {med['strokes']:.3f} | "
               f"{med['dots']:.3f} | {med['strokes'] / med['dots']:.2f} | {pct(times['strokes'], 90):.3f} | "
               f"{pct(times['dots'], 90):.3f} |")
        print(row, flush=True)
        lines.append(row)
    return lines + [""]


def pct(x, p):
    return float(np.percentile(x, p)) if len(x) else float("nan")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--scenarios", nargs="+", default=builtin_names())
    ap.add_argument("--compare", type=int, default=12, help="queries per scenario for the OMPL comparison")
    ap.add_argument("--base", help="a revision to plan beside this code first (side-by-side table)")
    ap.add_argument("--side-seeds", type=int, default=5, help="random sequences per scenario in the side-by-side")
    ap.add_argument("--side-only", action="store_true", help="only the side-by-side table")
    ap.add_argument("--strokes", action="store_true",
                    help="only the table of strokes against dots of the same reach (scenarios with strokes)")
    args = ap.parse_args()
    if args.strokes:
        how = "python -m benchmarks.bench_planner " + " ".join(sys.argv[1:])
        write_section("bench_planner strokes", how.strip(), strokes_vs_dots(args.scenarios, args.side_seeds))
        return
    side = side_by_side(args.base, args.scenarios, args.side_seeds) if args.base else []
    if args.side_only:
        how = "python -m benchmarks.bench_planner " + " ".join(sys.argv[1:])
        write_section("bench_planner side by side", how.strip(), side)
        return
    lines = ["| scenario | cache | tasks | per task median [s] | p90 | p99 | max | success | fallback | direct | "
             "plans verified | failing seeds | refined motions | mean makespan [s] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    notes = []
    for name in args.scenarios:
        sc = load(name)
        # what `solve` plans with: posture IK goals, its settings, the scenario's clearance
        problem = Problem.build(sc, seed=0, settings=PlannerSettings(clearance_m=sc.clearance()))
        if name == args.scenarios[0]:
            print(f"per-task budget: ST-RRT* wall-clock cap {problem.settings.strrt.wall_cap_s:.1f} s per motion, "
                  "then the fallback")
        shared = problem.with_fresh_paths()
        for label in ("cold cache", "warm cache"):
            rows, verified, makespans, sample_queries, failing = [], 0, [], [], []
            t0 = time.perf_counter()
            for seed in range(args.seeds):
                seq = random_round_robin(problem, np.random.default_rng(seed))
                pb = problem.with_fresh_paths() if label == "cold cache" else shared
                if label == "warm cache" and seed == 0:  # fill the cache once, untimed
                    run_sequence(shared, seq)
                r, rep, ev, queries = run_sequence(pb, seq)
                rows += r
                verified += bool(rep is not None and rep.ok)
                if rep is not None and not rep.ok:
                    failing.append(seed)
                    print(f"  seed {seed} ({label}): {rep.summary(limit=3)}", flush=True)
                if ev.ok:
                    makespans.append(ev.makespan)
                sample_queries += queries[1::4]
            sec = np.array([x["seconds"] for x in rows if x["ok"]])
            ok = np.mean([x["ok"] for x in rows])
            fb = np.mean([x["fallback"] for x in rows if x["ok"]])
            direct = np.sum([x.get("direct", 0) for x in rows]) / max(np.sum([x.get("motions", 0) for x in rows]), 1)
            refined = int(np.sum([x.get("refined", 0) for x in rows]))
            print(f"{name:7s} {label}: {len(rows)} tasks in {time.perf_counter() - t0:5.1f} s | per task median "
                  f"{np.median(sec):.3f} s, p90 {pct(sec, 90):.3f}, p99 {pct(sec, 99):.3f}, max {sec.max():.3f} | "
                  f"success {ok:.1%}, fallback {fb:.1%}, direct motions {direct:.1%}, "
                  f"plans verified {verified}/{args.seeds}, motions planned again {refined}, "
                  f"mean makespan {np.mean(makespans):.2f} s", flush=True)
            lines.append(f"| {name} | {label} | {len(rows)} | {np.median(sec):.3f} | {pct(sec, 90):.3f} | "
                         f"{pct(sec, 99):.3f} | {sec.max():.3f} | {ok:.1%} | {fb:.1%} | {direct:.1%} | "
                         f"{verified}/{args.seeds} | {', '.join(map(str, failing)) or '-'} | {refined} | "
                         f"{np.mean(makespans):.2f} |")
        line = compare(name, sc, problem.checker, sample_queries[: args.compare])
        if line:
            notes.append(f"- {line}")
    how = "python -m benchmarks.bench_planner " + " ".join(sys.argv[1:])
    write_section("bench_planner", how.strip(), side + lines + [""] + notes)


def compare(name, sc, chk, queries):
    """Same frozen first-motion queries: our ST-RRT* tree search (direct motions off) vs
    OMPL's RRT in a SpaceTimeStateSpace."""
    ours, theirs = [], []
    if not queries:
        return ""
    for plan, a, q0, t0, qg in queries:
        arm = sc.scene.arms[a]
        world = PlanWorld(chk, plan.with_arm(a, plan.trajectories[a].until(t0)), a)
        q = SpaceTimeQuery(q0, t0, qg, arm.limits, arm.model.lower, arm.model.upper, t_min=0.0)
        r1 = STRRTStar(world, STRRTSettings(improve_iterations=50)).solve(
            q, np.random.default_rng(0)
        )
        r2 = plan_space_time_ompl(world, q, time_limit_s=5.0)
        ours.append((r1.ok, r1.seconds, r1.arrival_s - t0))
        theirs.append((r2.ok, r2.seconds, r2.arrival_s - t0))
    o, t = np.array(ours, float), np.array(theirs, float)
    both = (o[:, 0] > 0) & (t[:, 0] > 0)
    line = (f"{name}: tree search vs OMPL RRT on {len(o)} space-time queries: solved {int(o[:, 0].sum())} vs "
            f"{int(t[:, 0].sum())}; median time {np.median(o[:, 1]):.2f} s vs {np.median(t[:, 1]):.2f} s; "
            f"median duration where both solved {np.median(o[both, 2]):.2f} s vs {np.median(t[both, 2]):.2f} s "
            f"(ratio {np.median(o[both, 2] / t[both, 2]):.2f})")
    print(line, flush=True)
    return line


if __name__ == "__main__":
    main()
