"""Do four arms beat two on one crowded drawing? 128 dots between grid-4's four pens, solved
with all four arms and with every pair of them, each with the same budget and workers.

    .venv/bin/python -m benchmarks.bench_four_arms [--drawings wheel word] [--time-limit 120] [--pairs all]

Drawings: `wheel`, a ring with two spokes and a hub 0.5 m across (every arm reaches into the
centre, where they all meet), and `word`, "ROBOT" 0.45 m wide (a strip 8 cm tall). Each row
gives the makespan, the arms that drew and how many dots each, the sequences searched and
their median seconds; the four-arm rows end with the ratio to the best pair's makespan (the
target is 0.7 or less). A pair that cannot reach every dot says so. Every plan is verified
by `solve`.
"""
from __future__ import annotations

import argparse
import itertools
import statistics
import time
from collections import Counter

import yaml
from PIL import Image, ImageDraw

from benchmarks.results import recorded
from core import SolveSettings, solve
from core.io import authoring
from core.io.scenario import from_dict, resolve
from core.io.stipple import picture_dots, word_image
from core.model.errors import CoreError


def wheel_image(px: int = 200) -> Image.Image:
    """A ring, two spokes and a hub, black on white."""
    img = Image.new("L", (px, px), 255)
    d = ImageDraw.Draw(img)
    d.ellipse([10, 10, px - 10, px - 10], outline=0, width=14)
    d.line([px // 2, 10, px // 2, px - 10], fill=0, width=12)
    d.line([10, px // 2, px - 10, px // 2], fill=0, width=12)
    d.ellipse([px // 2 - 25, px // 2 - 25, px // 2 + 25, px // 2 + 25], fill=0)
    return img


DRAWINGS = {
    "wheel": lambda: picture_dots(wheel_image(), 128, centre=(0.0, 0.0), width_m=0.5),
    "word": lambda: picture_dots(word_image("ROBOT"), 128, centre=(0.0, 0.0), width_m=0.45),
}


def scenario(drawing: str, arms: tuple[int, ...]):
    """grid-4 with the drawing's dots instead of its grid, keeping only `arms`."""
    with open(resolve("grid-4")) as f:
        data = yaml.safe_load(f)
    data = authoring.with_dots(data, DRAWINGS[drawing]())
    data["robots"] = [data["robots"][k] for k in arms]
    data["name"] = scenario_name(drawing, arms)
    return from_dict(data)


def scenario_name(drawing: str, arms: tuple[int, ...]) -> str:
    return f"{drawing}-128 ({'+'.join(f'arm{k}' for k in arms)})"


def run(drawing: str, arms: tuple[int, ...], args) -> dict:
    sc = scenario(drawing, arms)
    t0 = time.perf_counter()
    r = solve(sc, SolveSettings(time_limit_s=args.time_limit, seed=args.seed, workers=args.workers))
    wall = time.perf_counter() - t0
    secs = [p.seconds for p in r.log]
    drew = Counter(rec.robot for rec in r.plan.tasks) if r.plan is not None else Counter()
    return {"name": sc.name, "makespan": r.makespan, "verified": r.verified, "wall": wall,
            "sequences": r.evaluations, "median": statistics.median(secs) if secs else float("nan"),
            "drew": ", ".join(f"{k} {v}" for k, v in sorted(drew.items())), "greedy": r.greedy_makespan,
            "lb": r.lower_bound}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--drawings", nargs="+", default=["wheel", "word"], choices=sorted(DRAWINGS))
    ap.add_argument("--time-limit", type=float, default=120.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--pairs", choices=["all", "none"], default="all",
                    help="also solve with every pair of the four arms (the comparison the target is about)")
    args = ap.parse_args()
    print(f"{args.time_limit:g} s budget, {args.workers} workers, seed {args.seed}; makespans in s")
    print(f"{'scenario':34s} {'makespan':>9s} {'verified':>8s} {'wall [s]':>8s} {'sequences':>9s} "
          f"{'median [s]':>10s} {'greedy':>7s} {'bound':>6s}  dots per arm")
    for drawing in args.drawings:
        rows = []
        for arms in [(0, 1, 2, 3)] + (list(itertools.combinations(range(4), 2)) if args.pairs == "all" else []):
            try:
                row = run(drawing, arms, args)
            except CoreError as exc:  # a pair that cannot reach every dot is no alternative
                print(f"{scenario_name(drawing, arms):34s} cannot draw it: {str(exc)[:70]}...", flush=True)
                continue
            rows.append(row)
            g = f"{row['greedy']:7.2f}" if row["greedy"] is not None else f"{'-':>7s}"
            print(f"{row['name']:34s} {row['makespan']:9.2f} {str(row['verified']):>8s} {row['wall']:8.1f} "
                  f"{row['sequences']:9d} {row['median']:10.2f} {g} {row['lb']:6.2f}  {row['drew']}", flush=True)
        if len(rows) > 1 and rows[0]["name"] == scenario_name(drawing, (0, 1, 2, 3)):
            best = min(rows[1:], key=lambda r: r["makespan"])
            print(f"{drawing}: four arms / best pair ({best['name']}) = {rows[0]['makespan'] / best['makespan']:.2f}")

if __name__ == "__main__":
    with recorded("bench_four_arms"):
        main()
