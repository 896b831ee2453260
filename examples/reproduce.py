"""The paper's experiment on our scenarios: descent against greedy and a single arm.

For each scenario and seed, `core.solve.solve` runs the greedy descent for the time budget
and the two baselines alongside; the table gives the makespans, the improvement of descent
over each baseline, the gap to the lower bound (makespan / bound: no plan within the joint
limits can beat the bound, so 1.00x would be provably optimal) and the planning time per
sequence. Plots of makespan against computation time go next to the table.

    .venv/bin/python examples/reproduce.py --time-limit 600 --seeds 0 1 --workers 2
    .venv/bin/python examples/reproduce.py --time-limit 20 --scenarios grid-2   # a quick look
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from core.io.export import makespan_figure, write_figure  # noqa: E402
from core.io.scenario import builtin_names, load  # noqa: E402
from core.solve import solve  # noqa: E402


def pct(better: float, worse: float | None) -> str:
    if worse is None or worse <= 0:
        return "n/a"
    return f"{100 * (1 - better / worse):+.0f}%"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=builtin_names())
    ap.add_argument("--time-limit", type=float, default=60.0, help="descent budget per scenario and seed [s]")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", default=os.path.join("examples", "out", "reproduce"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rows = [
        "| scenario | seed | descent [s] | greedy [s] | single arm [s] | vs greedy | vs single arm | lower bound [s] "
        "| makespan / bound | sequences | median s/sequence |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in args.scenarios:
        sc = load(name)
        for seed in args.seeds:
            r = solve(sc, method="descent", time_limit_s=args.time_limit, seed=seed, workers=args.workers, smooth=False)
            g = r.greedy.makespan if r.greedy is not None and r.greedy.ok else None
            s = r.single_arm.makespan if r.single_arm is not None and r.single_arm.ok else None
            secs = [p.seconds for p in r.log if p.status == "complete"]
            med = statistics.median(secs) if secs else float("nan")
            rows.append(f"| {sc.name} | {seed} | {r.makespan:.2f} | {g if g is None else f'{g:.2f}'} | "
                        f"{s if s is None else f'{s:.2f}'} | {pct(r.makespan, g)} | {pct(r.makespan, s)} | "
                        f"{r.lower_bound:.2f} | {r.gap:.2f}x | {r.evaluations} | "
                        f"{med:.2f} |")
            print(rows[-1], flush=True)
            fig = makespan_figure(r.log, greedy=g, single_arm=s, lower_bound=r.lower_bound,
                                  title=f"{sc.name}, seed {seed}: {args.time_limit:g} s budget")
            write_figure(fig, os.path.join(args.out, f"{sc.name}-seed{seed}.html"), None)
    table = "\n".join(rows)
    header = (f"Budget {args.time_limit:g} s per scenario and seed, seeds {args.seeds}, {args.workers} worker(s).\n\n")
    with open(os.path.join(args.out, "table.md"), "w") as f:
        f.write(header + table + "\n")
    print(f"\nwrote {os.path.join(args.out, 'table.md')} and one plot per run")


if __name__ == "__main__":
    main()
