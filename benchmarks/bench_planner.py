"""Per-task planning time, success and fallback rates, and ST-RRT* against OMPL's RRT.

For each scenario and seed, a random round-robin sequence is planned task by task (so each
task is planned with every earlier arm trajectory fixed, as in a sequence evaluation),
first with a cold static-path cache, then again with the cache the previous seeds filled
(as in a search, where the same configurations recur). Every resulting plan goes through
the independent verifier. Then the first motion of some tasks is solved again by the tree
search alone and by OMPL's RRT in a SpaceTimeStateSpace, on the same frozen queries.

    .venv/bin/python -m benchmarks.bench_planner [--seeds 20] [--scenarios grid-2 grid-4 bin-2]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from core.collision import CollisionChecker
from core.ompl_bridge import plan_space_time_ompl
from core.plan import Plan
from core.reachability import analyse
from core.scenario import load
from core.space_time import PlanWorld
from core.static_paths import StaticPaths
from core.strrt import SpaceTimeQuery, STRRTSettings, STRRTStar
from core.task_planner import PlannerSettings, PlanningError, plan_task
from core.verify import verify


def random_sequence(n_tasks, reach, rng):
    order = rng.permutation(n_tasks)
    R = max(max(a) for a in (reach.arms_for(i) for i in range(n_tasks)) if a) + 1
    seq, r = [], int(rng.integers(R))
    for i in order:
        arms = reach.arms_for(int(i))
        while r % R not in arms:
            r += 1
        seq.append((int(i), r % R))
        r += 1
    return seq


def run_sequence(sc, chk, reach, seq, seed, paths, settings):
    plan = Plan.initial(sc.scene)
    rng = np.random.default_rng(seed)
    rows, t_lb, queries = [], 0.0, []
    for i, a in seq:
        goal = reach.goals[(i, a)]
        q_start_t = plan.escape_from[a] if plan.escape_from[a] is not None else 0.0
        queries.append((plan, a, plan.trajectories[a].at(q_start_t), q_start_t, goal.configurations[0]))
        try:
            out = plan_task(plan, chk, sc.tasks[i], goal, a, rng=rng, t_min=t_lb, paths=paths, settings=settings)
        except PlanningError as e:
            rows.append(dict(seconds=np.nan, ok=False, fallback=False, why=str(e)))
            continue
        plan, t_lb = out.plan, out.record.finish_s
        rows.append(dict(seconds=out.stats.seconds, ok=True, fallback=out.stats.fallback, timed_out=out.stats.timed_out,
                         direct=out.stats.direct, motions=out.stats.motions, refined=out.stats.refined))
    rep = verify(plan, [sc.tasks[i] for i, _ in seq])
    return rows, rep, plan, queries


def pct(x, p):
    return float(np.percentile(x, p)) if len(x) else float("nan")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--scenarios", nargs="+", default=["grid-2", "grid-4", "bin-2"])
    ap.add_argument("--compare", type=int, default=12, help="queries per scenario for the OMPL comparison")
    args = ap.parse_args()
    settings = PlannerSettings()
    print(f"per-task budget: ST-RRT* wall-clock cap {settings.strrt.time_limit_s:.1f} s per motion, then the fallback")
    for name in args.scenarios:
        sc = load(name)
        chk = CollisionChecker(sc.scene)
        reach = analyse(sc, seed=0, posture=True)  # the working-posture goals the product plans with
        shared = StaticPaths(sc.scene, seed=0)
        for label in ("cold cache", "warm cache"):
            rows, verified, makespans, sample_queries = [], 0, [], []
            t0 = time.perf_counter()
            for seed in range(args.seeds):
                seq = random_sequence(len(sc.tasks), reach, np.random.default_rng(seed))
                paths = StaticPaths(sc.scene, seed=0) if label == "cold cache" else shared
                if label == "warm cache" and seed == 0:  # fill the cache once, untimed
                    run_sequence(sc, chk, reach, seq, seed, shared, settings)
                r, rep, plan, queries = run_sequence(sc, chk, reach, seq, seed, paths, settings)
                rows += r
                verified += rep.ok
                if not rep.ok:
                    print(f"  seed {seed} ({label}): {rep.summary(limit=3)}", flush=True)
                makespans.append(plan.makespan)
                sample_queries += queries[1::4]
            sec = np.array([x["seconds"] for x in rows if x["ok"]])
            ok = np.mean([x["ok"] for x in rows])
            fb = np.mean([x["fallback"] for x in rows if x["ok"]])
            direct = np.sum([x.get("direct", 0) for x in rows]) / max(np.sum([x.get("motions", 0) for x in rows]), 1)
            print(f"{name:7s} {label}: {len(rows)} tasks in {time.perf_counter() - t0:5.1f} s | per task median "
                  f"{np.median(sec):.3f} s, p90 {pct(sec, 90):.3f}, p99 {pct(sec, 99):.3f}, max {sec.max():.3f} | "
                  f"success {ok:.1%}, fallback {fb:.1%}, direct motions {direct:.1%}, "
                  f"plans verified {verified}/{args.seeds}, mean makespan {np.mean(makespans):.2f} s")
        compare(name, sc, chk, sample_queries[: args.compare])


def compare(name, sc, chk, queries):
    """Same frozen first-motion queries: our ST-RRT* tree search (direct motions off) vs
    OMPL's RRT in a SpaceTimeStateSpace."""
    ours, theirs = [], []
    if not queries:
        return
    for plan, a, q0, t0, qg in queries:
        arm = sc.scene.arms[a]
        world = PlanWorld(chk, plan.with_arm(a, plan.trajectories[a].until(t0)), a)
        q = SpaceTimeQuery(q0, t0, qg, arm.limits, arm.model.lower, arm.model.upper, t_min=0.0)
        r1 = STRRTStar(world, STRRTSettings(direct_first=False, improve_iterations=50)).solve(q, np.random.default_rng(0))
        r2 = plan_space_time_ompl(world, q, time_limit_s=5.0)
        ours.append((r1.ok, r1.seconds, r1.arrival_s - t0))
        theirs.append((r2.ok, r2.seconds, r2.arrival_s - t0))
    o, t = np.array(ours, float), np.array(theirs, float)
    both = (o[:, 0] > 0) & (t[:, 0] > 0)
    print(f"{name:7s} tree search vs OMPL RRT on {len(o)} space-time queries: solved {int(o[:, 0].sum())} vs "
          f"{int(t[:, 0].sum())}; median time {np.median(o[:, 1]):.2f} s vs {np.median(t[:, 1]):.2f} s; "
          f"median duration where both solved {np.median(o[both, 2]):.2f} s vs {np.median(t[both, 2]):.2f} s "
          f"(ratio {np.median(o[both, 2] / t[both, 2]):.2f})")


if __name__ == "__main__":
    main()
