"""The paper's experiment on our scenarios: descent against greedy and a single arm.

For each scenario and seed, `core.solve` runs the greedy descent for the time budget
and the two baselines alongside; the table gives the makespans, the improvement of descent
over each baseline, the gap to the lower bound (makespan / bound: no plan within the joint
limits can beat the bound, so 1.00x would be provably optimal) and the planning time per
sequence. Plots of makespan against computation time go next to the table.

    .venv/bin/python examples/reproduce.py --time-limit 600 --seeds 0 1 --workers 2
    .venv/bin/python examples/reproduce.py --time-limit 20 --scenarios grid-2   # a quick look
    .venv/bin/python examples/reproduce.py --ray --seeds 0 1 2      # every (scenario, seed) a Ray task

With `--ray [ADDRESS]` the runs are Ray tasks (a local instance, or the cluster at ADDRESS:
'auto' on a machine of it, or HOST:PORT), each with `--workers` CPUs; the table is the same.
"""
from __future__ import annotations

import argparse
import os
import statistics

from core import SolveSettings, solve
from core.io.export import makespan_figure, write_figure
from core.io.scenario import builtin_names, load


def pct(better: float, worse: float | None) -> str:
    if worse is None or worse <= 0:
        return "n/a"
    return f"{100 * (1 - better / worse):+.0f}%"


def run(name: str, seed: int, time_limit: float, workers: int):
    """One (scenario, seed): its name, table row, anytime log, and the baselines and bound
    for the plot."""
    sc = load(name)
    r = solve(sc, SolveSettings(time_limit_s=time_limit, seed=seed, workers=workers, smooth=False))
    g, s = r.greedy_makespan, r.single_arm_makespan
    secs = [p.seconds for p in r.log if p.status == "complete"]
    med = statistics.median(secs) if secs else float("nan")
    row = (f"| {sc.name} | {seed} | {r.makespan:.2f} | {g if g is None else f'{g:.2f}'} | "
           f"{s if s is None else f'{s:.2f}'} | {pct(r.makespan, g)} | {pct(r.makespan, s)} | "
           f"{r.lower_bound:.2f} | {r.gap:.2f}x | {r.evaluations} | {med:.2f} |")
    return sc.name, row, r.log, g, s, r.lower_bound


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=builtin_names())
    ap.add_argument("--time-limit", type=float, default=60.0, help="descent budget per scenario and seed [s]")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--workers", type=int, default=1, help="processes per run (with --ray: CPUs per Ray task)")
    ap.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS",
                    help="run the (scenario, seed) table as Ray tasks: alone, a local instance; or a cluster")
    ap.add_argument("--out", default=os.path.join("examples", "out", "reproduce"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rows = [
        "| scenario | seed | descent [s] | greedy [s] | single arm [s] | vs greedy | vs single arm | lower bound [s] "
        "| makespan / bound | sequences | median s/sequence |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    runs = [(name, seed) for name in args.scenarios for seed in args.seeds]
    if args.ray is not None:
        import ray

        from core.search.ray_pool import connect

        connect(args.ray)
        task = ray.remote(num_cpus=args.workers)(run)
        results = ray.get([task.remote(name, seed, args.time_limit, args.workers) for name, seed in runs])
    else:
        results = [run(name, seed, args.time_limit, args.workers) for name, seed in runs]
    for (_, seed), (name, row, log, g, s, lb) in zip(runs, results):
        rows.append(row)
        print(row, flush=True)
        fig = makespan_figure(log, greedy=g, single_arm=s, lower_bound=lb,
                              title=f"{name}, seed {seed}: {args.time_limit:g} s budget")
        write_figure(fig, os.path.join(args.out, f"{name}-seed{seed}.html"), None)
    table = "\n".join(rows)
    header = (f"Budget {args.time_limit:g} s per scenario and seed, seeds {args.seeds}, {args.workers} worker(s).\n\n")
    with open(os.path.join(args.out, "table.md"), "w") as f:
        f.write(header + table + "\n")
    print(f"\nwrote {os.path.join(args.out, 'table.md')} and one plot per run")


if __name__ == "__main__":
    main()
