"""Batched compiled (numba) FK against yourdfpy's `update_cfg`, same configurations, same process.

    .venv/bin/python -m benchmarks.bench_fk
"""
from __future__ import annotations

import os
import time

import numpy as np
import yourdfpy

from benchmarks.results import recorded
from core.io.scenario import ARM_DIR
from core.model.robot_model import RobotModel


def best_of(fn, repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main(n: int = 1000) -> None:
    path = os.path.join(ARM_DIR, "pen_arm.urdf")
    model = RobotModel.from_urdf(path)
    urdf = yourdfpy.URDF.load(path)
    q = np.random.default_rng(0).uniform(model.lower, model.upper, (n, model.dof))
    t_fk = best_of(lambda: model.fk(q))
    k = min(n, 200)  # yourdfpy is slow: time a subset and scale per configuration

    def ref():
        for i in range(k):
            urdf.update_cfg(q[i])

    t_ref = best_of(ref, 3)
    per_fk = t_fk / n * 1e6
    per_ref = t_ref / k * 1e6
    print(f"FK, {model.dof}-joint arm, {len(model.link_names)} links, batch of {n}")
    print(f"  compiled batched FK  : {per_fk:8.2f} us per configuration")
    print(f"  yourdfpy update_cfg  : {per_ref:8.2f} us per configuration")
    print(f"  speed-up             : {per_ref / per_fk:8.1f}x   (target >= 100x)")
    for b in (1, 10, 100):
        tb = best_of(lambda: model.fk(q[:b]), 20)
        print(f"  compiled FK, batch {b:>4}: {tb / b * 1e6:8.2f} us per configuration")


if __name__ == "__main__":
    with recorded("bench_fk"):
        main()
