"""Does the app stay responsive at the size people draw? Server-side time of a page run
(Streamlit's AppTest: the script top to bottom, every figure built) on grid-2's 16 dots
and on 300 dots stippled from a word, the same operations in one process: a plain rerun,
adding one dot, and reruns while a search runs in the background; then whether the
finished run shows the makespan's gap to the lower bound.

    .venv/bin/python -m benchmarks.bench_app [--dots 300] [--budget 60]
"""
from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
from streamlit.testing.v1 import AppTest

from benchmarks.results import recorded
from core.io import authoring

APP = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "app", "main.py")


def _timed(fn) -> float:
    clock = time.perf_counter()
    fn()
    return time.perf_counter() - clock


def _operations(at: AppTest) -> dict[str, float]:
    """Median seconds of three reruns and of adding one dot (three times)."""
    reruns = [_timed(at.run) for _ in range(3)]
    adds = []
    for k in range(3):
        d = at.session_state["problem"]
        pts = np.array([t["point"] for t in d["tasks"]])
        at.session_state["problem"] = authoring.with_dots(d, np.vstack([pts, [[0.30 - 0.02 * k, 0.62]]]))
        at.session_state["rev"] += 1
        adds.append(_timed(at.run))
    assert not at.exception, at.exception
    return {"rerun": statistics.median(reruns), "add a dot": statistics.median(adds)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dots", type=int, default=300)
    ap.add_argument("--budget", type=int, default=60, help="search budget of the run at that size [s]")
    args = ap.parse_args()
    at = AppTest.from_file(APP, default_timeout=600)
    load = _timed(at.run)
    small = _operations(at)
    at.text_input(key="picture_word").set_value("ROBOT")
    at.number_input(key="picture_n").set_value(args.dots)
    make = _timed(at.button(key="picture_go").click().run)
    label = at.expander[0].label
    large = _operations(at)
    print(f"page load {load:.2f} s; {label.split('**:')[-1].strip()} made from a word in {make:.2f} s "
          "(stippling and IK of every dot on every arm, once)")
    print(f"{'operation':12s} {'16 dots':>9s} {args.dots:>5d} dots  ratio")
    for op in small:
        print(f"{op:12s} {small[op]:8.2f}s {large[op]:9.2f}s  {large[op] / small[op]:5.1f}x")
    at.sidebar.slider(key="time_limit").set_value(args.budget)
    at.sidebar.button(key="run").click().run()
    job = at.session_state["job"]
    live = []
    while job.running:
        live.append(_timed(at.run))
        time.sleep(2.0)
    job.wait(60)
    at.run()
    assert not at.exception and job.result is not None, job.error
    res = job.result
    gap = [m for m in at.metric if m.label == "lower bound"]
    print(f"during the {args.budget} s run: {len(live)} page runs, median {statistics.median(live):.2f} s, "
          f"longest {max(live):.2f} s")
    print(f"result: makespan {res.makespan:.2f} s, greedy {res.greedy_makespan:.2f} s, lower bound "
          f"{res.lower_bound:.2f} s; the page shows '{gap[0].value}' with '{gap[0].delta}'" if gap else
          "result: no lower-bound metric on the page")


if __name__ == "__main__":
    with recorded("bench_app"):
        main()
