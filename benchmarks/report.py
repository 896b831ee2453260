"""The headline results: `solve` on every built-in scenario (or the scenarios given) at one
time budget, each run's makespan beside greedy's, the single arm's and the lower bound,
whether the plan and its CSV passed the verifier, and the nearest any arm came to anything.

    .venv/bin/python -m benchmarks.report [SCENARIO ...] [--time-limit 120] [--seed 0] [--workers 2]
    .venv/bin/python -m benchmarks.report --also bench_fk bench_collision   # and run those benchmarks after

Writes the table into `benchmarks/RESULTS.md` (section `report`, stamped with the commit and
the machine) and between the `results:begin` / `results:end` markers of the README, so that
no figure there is copied by hand. `--results` and `--readme` write elsewhere (the tests
run it on a tiny problem that way).
"""
from __future__ import annotations

import argparse
import math
import os
import re
import subprocess
import sys
import tempfile
from dataclasses import replace

from benchmarks.results import RESULTS, write_section
from core import SolveSettings, load, solve
from core.io.scenario import builtin_names

README = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "README.md")
MARKERS = re.compile(r"(<!-- results:begin -->\n).*?(<!-- results:end -->)", re.S)


def _s(x: float | None) -> str:
    return f"{x:.2f} s" if x is not None and math.isfinite(x) else "-"


def _below(best: float, other: float | None) -> str:
    return f"{100 * (1 - best / other):.0f}%" if other is not None and other > 0 and math.isfinite(best) else "-"


def row(name: str, settings: SolveSettings) -> list[str]:
    """One table row for scenario `name`: the run's figures as printed."""
    sc = load(name)
    with tempfile.TemporaryDirectory() as out:
        r = solve(sc, replace(settings, out_dir=out))
    table = r.summary["clearance"]["plan"]
    near = [v["min_m"] for k, v in table.items() if k.startswith("arm-") and v["min_m"] is not None]
    kinds = sorted({type(t).__name__ for t in sc.tasks})
    return [sc.name, f"{len(sc.scene.arms)} / {len(sc.tasks)} {', '.join(kinds)}", _s(r.makespan),
            _s(r.greedy_makespan), _below(r.makespan, r.greedy_makespan), _s(r.single_arm_makespan),
            f"{r.gap:.2f}x" if math.isfinite(r.gap) else "-", str(r.evaluations),
            "yes" if r.verified else "**no**", f"{1000 * min(near):.1f} mm" if near else "-"]


HEAD = ["scenario", "arms / tasks", "makespan", "greedy", "below greedy", "single arm", "makespan / bound",
        "sequences", "verified", "nearest"]


def table(rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(HEAD) + " |", "|" + "---|" * len(HEAD)] + ["| " + " | ".join(r) + " |" for r in rows]


def write_readme(path: str, lines: list[str], caption: str) -> None:
    """Replace what lies between the README's result markers with the table and its caption."""
    text = open(path).read()
    if not MARKERS.search(text):
        raise SystemExit(f"{path}: no <!-- results:begin --> / <!-- results:end --> markers")
    block = "\n".join(lines) + "\n\n" + caption + "\n"
    with open(path, "w") as f:
        f.write(MARKERS.sub(lambda m: m.group(1) + block + m.group(2), text))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenarios", nargs="*", help="built-in names or scenario files (default: every built-in one)")
    ap.add_argument("--time-limit", type=float, default=120.0, help="each run's whole budget [s]")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--results", default=RESULTS, help="the RESULTS.md to write")
    ap.add_argument("--readme", default=README, help="the README whose result markers get the table")
    ap.add_argument("--also", nargs="*", default=[], metavar="BENCHMARK",
                    help="benchmark modules to run afterwards with their defaults (each writes its own section)")
    args = ap.parse_args(argv)
    settings = SolveSettings(time_limit_s=args.time_limit, seed=args.seed, workers=args.workers, png=False)
    rows = []
    for name in args.scenarios or builtin_names():
        rows.append(row(name, settings))
        print(" | ".join(rows[-1]), flush=True)
    lines = table(rows)
    how = (f"python -m benchmarks.report --time-limit {args.time_limit:g} --seed {args.seed} "
           f"--workers {args.workers}")
    write_section("report", how, lines, path=args.results)
    # the commit, the date and the machine go to RESULTS.md only: the README names none
    caption = (f"Descent for {args.time_limit:g} s per scenario (seed {args.seed}, {args.workers} workers), "
               "its baselines alongside; *nearest*: the smallest distance between an arm and anything "
               "else outside the designed contacts. `benchmarks/RESULTS.md` names the commit and the machine.")
    write_readme(args.readme, lines, caption)
    print("\n".join(lines))
    for name in args.also:
        subprocess.run([sys.executable, "-m", f"benchmarks.{name}"], check=True)


if __name__ == "__main__":
    main()
