"""The serial rule against `--free-order`: random round-robin sequences, each planned in full
under both rules in one process (the static paths shared, so neither pays them alone), their
mean makespans, how often each is better, and the seconds each rule's planning took (the two
take turns going first, which pays for the static paths new to the sequence).

    .venv/bin/python -m benchmarks.bench_order --scenario grid-2 --sequences 16 --seed 11

Serial: each pair finishes no earlier than the pair before it (the paper's rule). Free: a
pair waits only for its own arm's previous task and the scenario's precedence
(`Problem.serial`). Every free plan is also put through the independent verifier.
"""
from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from benchmarks.results import recorded
from core.io.scenario import load
from core.search.descent import random_round_robin
from core.search.sequence import Problem, evaluate
from core.verify.verifier import verify


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="grid-2")
    ap.add_argument("--sequences", type=int, default=16)
    ap.add_argument("--seed", type=int, default=11, help="draws the sequences (the plans use seed 0)")
    args = ap.parse_args()
    serial = Problem.build(load(args.scenario), seed=0)
    free = replace(serial, serial=False)
    rng = np.random.default_rng(args.seed)
    rows = []
    print(f"{'sequence':>8s} {'serial [s]':>10s} {'free [s]':>9s} {'planning serial / free [s]':>27s}  free verified")
    for k in range(args.sequences):
        seq = random_round_robin(serial, rng)
        out = {}
        for pb in ((serial, free) if k % 2 == 0 else (free, serial)):  # each goes first (pays new static paths) in turn
            t0 = time.perf_counter()
            out[pb.serial] = (evaluate(pb, seq), time.perf_counter() - t0)
        row = [out[True][0].makespan, out[True][1], out[False][0].makespan, out[False][1]]
        ev = out[False][0]
        ok = verify(ev.plan, free.scenario.tasks).ok if ev.ok else False
        rows.append(row + [ok])
        print(f"{k:8d} {row[0]:10.2f} {row[2]:9.2f} {row[1]:13.1f} / {row[3]:<11.1f}  {ok}", flush=True)
    r = np.array([x[:4] for x in rows])
    better, worse = int((r[:, 2] < r[:, 0] - 1e-6).sum()), int((r[:, 2] > r[:, 0] + 1e-6).sum())
    print(f"mean makespan: serial {r[:, 0].mean():.2f} s, free {r[:, 2].mean():.2f} s "
          f"(ratio {r[:, 2].mean() / r[:, 0].mean():.3f}); free better in {better}, worse in {worse} of {len(r)}; "
          f"free plans verified: {sum(x[4] for x in rows)} of {len(rows)}")


if __name__ == "__main__":
    with recorded("bench_order"):
        main()
