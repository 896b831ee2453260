"""Does `--time-limit T` hold for the whole run? Wall-clock of `solve` + `write` (baselines,
search, verification, smoothing, every file) against T, on the built-in scenarios and on
a 128-dot stippled word (the size where the baselines alone take seconds).

    .venv/bin/python -m benchmarks.bench_budget [--limits 20 60] [--scenarios grid-2 bin-2 word-128] [--seeds 0]

A scenario is a built-in name, `word-N`, or a scenario file (`examples/bin-3.yaml`: bin-2's
cell with a third gripper that reaches one bin only); `NAME@T` runs it at T seconds only,
instead of at every `--limits`.

The target is T + 5% + 5 s (the last verification and the files may run past T). Each row
also gives the makespan against the better of the two baselines (greedy, single arm) that
the run planned and against greedy, and how many sequences the search evaluated; each
scenario and limit ends with the mean over the seeds.
"""
from __future__ import annotations

import argparse
import tempfile
import time

import yaml

from benchmarks.results import recorded
from core import SolveSettings, solve
from core.io import authoring
from core.io.scenario import from_dict, load, resolve
from core.io.stipple import picture_dots, word_image


def word_scenario(n_dots: int = 128, word: str = "ROBOT", width_m: float = 0.45):
    """The 128-dot drawing: `word` stippled into `n_dots` dots in front of grid-2's pens."""
    dots = picture_dots(word_image(word), n_dots, centre=(0.0, 0.35), width_m=width_m)
    with open(resolve("grid-2")) as f:
        data = yaml.safe_load(f)
    data = authoring.with_dots(data, dots)
    data["name"] = f"word-{n_dots}"
    return from_dict(data)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--limits", type=float, nargs="+", default=[20.0, 60.0])
    ap.add_argument("--scenarios", nargs="+", default=["grid-2", "bin-2", "word-128"])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    args = ap.parse_args()
    print(f"{'scenario':10s} {'seed':>4s} {'T [s]':>6s} {'wall [s]':>9s} {'target [s]':>10s} {'ratio':>6s} "
          f"{'sequences':>9s} {'makespan':>9s} {'vs baseline':>11s} {'vs greedy':>9s}  notes")
    for item in args.scenarios:
        name, _, at = item.partition("@")
        sc = word_scenario(int(name.split("-")[1])) if name.startswith("word-") else load(name)
        for T in [float(at)] if at else args.limits:
            gains = []
            for seed in args.seeds:
                t0 = time.perf_counter()
                with tempfile.TemporaryDirectory() as d:
                    r = solve(sc, SolveSettings(time_limit_s=T, seed=seed, workers=args.workers, out_dir=d))
                wall = time.perf_counter() - t0
                target = T * 1.05 + 5.0
                notes = "; ".join(r.notes) or "-"
                base = min((x for x in (r.greedy_makespan, r.single_arm_makespan) if x is not None), default=None)
                gain = f"{100 * (r.makespan / base - 1):+.0f}%" if base else "n/a"
                vs_greedy = 100 * (r.makespan / r.greedy_makespan - 1) if r.greedy_makespan else None
                gains += [vs_greedy] if vs_greedy is not None else []
                print(f"{sc.name:10s} {seed:4d} {T:6.0f} {wall:9.1f} {target:10.1f} {wall / target:6.2f} "
                      f"{r.evaluations:9d} {r.makespan:9.2f} {gain:>11s} "
                      f"{'n/a' if vs_greedy is None else f'{vs_greedy:+.0f}%':>9s}  {notes}", flush=True)
            if gains:
                print(f"{sc.name:10s} mean {T:6.0f}: {sum(gains) / len(gains):+.1f}% vs greedy over {len(gains)} seeds",
                      flush=True)


if __name__ == "__main__":
    with recorded("bench_budget"):
        main()
