"""What shortcutting and smoothing do: arrival time, path length and peak acceleration,
before and after.

Shortcutting: raw ST-RRT* tree-search paths (direct motions off) of sampled first-motion
queries, against the same paths after time-aware shortcutting.
Smoothing: whole plans of random sequences, against their CasADi-smoothed versions (only
what passes the independent verifier is kept). Also the price of acceleration-aware timing
of direct motions (makespan with and without).

    .venv/bin/python -m benchmarks.bench_smoothing [--seeds 5] [--scenarios grid-2 bin-2]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks.bench_planner import random_sequence, run_sequence
from core.collision import CollisionChecker
from core.reachability import analyse
from core.scenario import load
from core.shortcut import shortcut
from core.smoothing import peak_acceleration, smooth_plan
from core.space_time import PlanWorld
from core.static_paths import StaticPaths
from core.strrt import SpaceTimeQuery, STRRTSettings, STRRTStar
from core.task_planner import PlannerSettings
from core.trajectory import Trajectory


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--scenarios", nargs="+", default=["grid-2", "bin-2"])
    args = ap.parse_args()
    for name in args.scenarios:
        sc = load(name)
        chk = CollisionChecker(sc.scene)
        reach = analyse(sc, seed=0)
        paths = StaticPaths(sc.scene, seed=0)
        raw, cut = [], []
        smoothed_frac, peak_before, peak_after, rms_before, rms_after, verified, sm_sec = [], [], [], [], [], 0, []
        makespan_acc, makespan_plain = [], []
        for seed in range(args.seeds):
            seq = random_sequence(len(sc.tasks), reach, np.random.default_rng(seed))
            _, _, plan, queries = run_sequence(sc, chk, reach, seq, seed, paths, PlannerSettings())
            _, _, plain, _ = run_sequence(sc, chk, reach, seq, seed, paths, PlannerSettings(acceleration_aware=False))
            makespan_acc.append(plan.makespan)
            makespan_plain.append(plain.makespan)
            for p, a, q0, t0, qg in queries[1::3]:
                arm = sc.scene.arms[a]
                world = PlanWorld(chk, p.with_arm(a, p.trajectories[a].until(t0)), a)
                q = SpaceTimeQuery(q0, t0, qg, arm.velocity_limits, arm.model.lower, arm.model.upper)
                planner = STRRTStar(world, STRRTSettings(direct_first=False, improve_iterations=30))
                res = planner.solve(q, np.random.default_rng(seed))
                if not res.ok:
                    continue
                t, qq = shortcut(world, res.times, res.positions, arm.velocity_limits,
                                 rng=np.random.default_rng(seed), iterations=30, goal_valid=planner.goal_valid)
                raw.append((res.arrival_s - t0, Trajectory(res.times, res.positions).path_length()))
                cut.append((t[-1] - t0, Trajectory(t, qq).path_length()))
            clock = time.perf_counter()
            smooth, report = smooth_plan(plan, [sc.tasks[i] for i, _ in seq], checker=chk)
            sm_sec.append(time.perf_counter() - clock)
            verified += 1  # smooth_plan only returns what passes the verifier
            for r, arm in enumerate(sc.scene.arms):
                before, after = plan.trajectories[r], smooth.trajectories[r]
                peak_before.append(peak_acceleration(before).max())
                peak_after.append(peak_acceleration(after).max())
                rms_before.append(_rms_acceleration(before))
                rms_after.append(_rms_acceleration(after))
                if after.velocities is not None:
                    smoothed_frac.append(1.0 - after.linear.mean())
                else:
                    smoothed_frac.append(0.0)
        raw, cut = np.array(raw), np.array(cut)
        print(f"{name}: shortcutting on {len(raw)} tree-search paths: median duration {np.median(raw[:, 0]):.2f} s -> "
              f"{np.median(cut[:, 0]):.2f} s, median joint path length {np.median(raw[:, 1]):.2f} rad -> "
              f"{np.median(cut[:, 1]):.2f} rad")
        print(f"{name}: smoothing of {len(peak_before)} arm trajectories ({verified} plans, "
              f"{np.mean(sm_sec):.1f} s each): knot intervals smoothed {np.mean(smoothed_frac):.0%}; "
              f"RMS acceleration {np.median(rms_before):.1f} -> {np.median(rms_after):.1f} rad/s^2 (median); "
              f"peak acceleration {np.median(peak_before):.0f} -> {np.median(peak_after):.0f} rad/s^2 "
              f"(median; 1 ms grid, so a kept corner still counts as jump/1 ms)")
        print(f"{name}: acceleration-aware timing of direct motions: mean makespan {np.mean(makespan_plain):.2f} s "
              f"without, {np.mean(makespan_acc):.2f} s with (ratio {np.mean(makespan_acc) / np.mean(makespan_plain):.2f})")


def _rms_acceleration(traj: Trajectory, dt_s: float = 1e-3) -> float:
    """Root mean square joint acceleration over the moving time [rad/s^2]."""
    t = np.arange(traj.start_time, traj.end_time, dt_s)
    if len(t) < 3:
        return 0.0
    a = np.diff(traj.velocity_at(t), axis=0) / dt_s
    return float(np.sqrt(np.mean(a**2)))


if __name__ == "__main__":
    main()
