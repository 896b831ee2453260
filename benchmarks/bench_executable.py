"""Are the exported plans executable and clear? `solve` on every built-in scenario over
many seeds, then the written `trajectories.csv` differenced at its own rate against every
joint's velocity, acceleration and jerk limit (from `summary.json`, independent of the
planner's code), next to what the verifier said about the plan and the file: verified,
certified (free and clear over continuous time), and the smallest distance per pair class.

    .venv/bin/python -m benchmarks.bench_executable [--seeds 10] [--time-limit 5] [--rate 100]

Prints one line per run and a table per scenario: the worst ratio of finite-difference
value to limit over all runs and joints (1.00 = at the limit), runs verified and certified
(plan and CSV), collisions, plans `solve` passed over because they failed the verifier, and
per pair class the smallest distance over all runs (plan and CSV) against the clearance.
Writes the table to RESULTS.md.
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import tempfile
import time

import numpy as np

from benchmarks.results import write_section
from core import SolveSettings, solve
from core.io.scenario import builtin_names, load

CLASSES = ("arm-arm", "arm-obstacle", "arm-object", "object-obstacle", "object-object")


def csv_ratios(out_dir: str) -> tuple[float, float, float, float]:
    """Worst |difference quotient| / limit of order 1, 2, 3 over every joint, and the rate."""
    with open(os.path.join(out_dir, "summary.json")) as f:
        summary = json.load(f)
    with open(os.path.join(out_dir, "trajectories.csv")) as f:
        rows = list(csv.reader(f))
    header, data = rows[0], np.array(rows[1:], float)
    h = float(np.median(np.diff(data[:, 0])))
    worst = [0.0, 0.0, 0.0]
    for rob in summary["scene"]["robots"]:
        cols = [header.index(f"{rob['name']}/{j}") for j in rob["joint_names"]]
        limits = [np.array(rob[k]) for k in ("velocity_limits", "acceleration_limits", "jerk_limits")]
        d = data[:, cols]
        for k in range(3):
            d = np.diff(d, axis=0)
            worst[k] = max(worst[k], float((np.abs(d / h ** (k + 1)) / limits[k]).max()))
    return worst[0], worst[1], worst[2], 1.0 / h


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--time-limit", type=float, default=5.0)
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--scenarios", nargs="+", default=builtin_names())
    args = ap.parse_args()
    table = []
    for name in args.scenarios:
        sc = load(name)
        rows = []
        for seed in range(args.seeds):
            clock = time.perf_counter()
            out = tempfile.mkdtemp(prefix=f"exec-{name}-{seed}-")
            solve(sc, SolveSettings(time_limit_s=args.time_limit, seed=seed, out_dir=out, rate_hz=args.rate,
                                    png=False))
            with open(os.path.join(out, "summary.json")) as f:
                s = json.load(f)
            v, a, j, rate = csv_ratios(out)
            collisions = sum(1 for x in s["violations"] + s["csv"]["violations"] if x.startswith("collision"))
            near = {c: min((t[c]["min_m"] for t in (s["clearance"]["plan"], s["csv"]["clearance"])
                            if t.get(c, {}).get("min_m") is not None), default=None) for c in CLASSES}
            dropped = sum(1 for n in s["notes"] if "failed verification" in n)  # plans solve had to pass over
            rows.append((v, a, j, s["verified"], collisions, s["makespan"], s["clearance"]["certified"], near,
                         s["clearance"]["setting_m"], dropped))
            print(f"{name} seed {seed}: makespan {s['makespan']:.2f} s, CSV at {rate:.0f} Hz: velocity {v:.3f}, "
                  f"acceleration {a:.3f}, jerk {j:.3f} of the limits; verified {s['verified']} (plan "
                  f"{not s['violations']}, csv {s['csv']['verified']}), certified {s['clearance']['certified']}; "
                  f"{collisions} collisions; {dropped} plans failed verification before; nearest "
                  + ", ".join(f"{c} {d * 1000:.1f} mm" for c, d in near.items() if d is not None)
                  + f"; {time.perf_counter() - clock:.0f} s", flush=True)
        r = np.array([x[:3] for x in rows])
        nearest = {c: min((x[7][c] for x in rows if x[7][c] is not None), default=None) for c in CLASSES}
        table.append((name, len(rows), r.max(axis=0), sum(x[3] for x in rows), sum(x[4] for x in rows),
                      sum(x[6] for x in rows), nearest, rows[0][8], sum(x[9] for x in rows)))
    lines = ["| scenario | runs | worst velocity / limit | worst acceleration / limit | worst jerk / limit | "
             "verified | certified | collisions | plans dropped | clearance | nearest arm-arm | arm-obstacle | "
             "arm-object | object-obstacle | object-object |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, n, worst, ok, col, cert, nearest, setting, dropped in table:
        cells = " | ".join("-" if nearest[c] is None else f"{nearest[c] * 1000:.1f} mm" for c in CLASSES)
        lines.append(f"| {name} | {n} | {worst[0]:.3f} | {worst[1]:.3f} | {worst[2]:.3f} | {ok}/{n} | {cert}/{n} | "
                     f"{col} | {dropped} | {setting * 1000:g} mm | {cells} |")
    how = "python -m benchmarks.bench_executable " + " ".join(sys.argv[1:])
    print("\n" + write_section("bench_executable", how.strip(), lines))


if __name__ == "__main__":
    main()
