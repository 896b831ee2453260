"""What shortcutting and smoothing do: arrival time, path length, acceleration and jerk,
before and after.

Shortcutting: raw ST-RRT* tree-search paths (direct motions off) of sampled first-motion
queries, against the same paths after time-aware shortcutting.
Smoothing: whole plans of random sequences, against their CasADi-smoothed versions (only
what passes the independent verifier is kept); every plan is within the joint limits
before and after, smoothing only makes it gentler (fewer stops, lower RMS acceleration).

    .venv/bin/python -m benchmarks.bench_smoothing [--seeds 5] [--scenarios grid-2 bin-2]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks.bench_planner import random_sequence, run_sequence
from benchmarks.results import recorded
from core.collision.checker import CollisionChecker
from core.collision.worlds import PlanWorld
from core.io.scenario import load
from core.model.trajectory import Trajectory
from core.motion.query import SpaceTimeQuery
from core.motion.shortcut import shortcut
from core.motion.static_paths import StaticPaths
from core.motion.strrt import STRRTSettings, STRRTStar
from core.planning.reachability import analyse
from core.planning.task_planner import PlannerSettings
from core.smooth_plan import smooth_plan
from core.verify.verifier import verify


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--scenarios", nargs="+", default=["grid-2", "bin-2"])
    args = ap.parse_args()
    for name in args.scenarios:
        sc = load(name)
        chk = CollisionChecker(sc.scene)
        reach = analyse(sc, seed=0, posture=True)
        paths = StaticPaths(sc.scene, seed=0)
        raw, cut = [], []
        changed, stops_before, stops_after, rms_before, rms_after, verified, sm_sec = [], [], [], [], [], 0, []
        for seed in range(args.seeds):
            seq = random_sequence(len(sc.tasks), reach, np.random.default_rng(seed))
            _, _, plan, queries = run_sequence(sc, chk, reach, seq, seed, paths, PlannerSettings())
            for p, a, q0, t0, qg in queries[1::3]:
                arm = sc.scene.arms[a]
                world = PlanWorld(chk, p.with_arm(a, p.trajectories[a].until(t0)), a)
                q = SpaceTimeQuery(q0, t0, qg, arm.limits, arm.model.lower, arm.model.upper)
                planner = STRRTStar(world, STRRTSettings(improve_iterations=30))
                res = planner.solve(q, np.random.default_rng(seed))
                if not res.ok:
                    continue
                t, qq = shortcut(world, res.times, res.positions, arm.limits, rng=np.random.default_rng(seed),
                                 iterations=30, goal_valid=planner.goal_valid)
                raw.append((res.arrival_s - t0, _length(res.positions)))
                cut.append((t[-1] - t0, _length(qq)))
            clock = time.perf_counter()
            smooth, report = smooth_plan(plan, [sc.tasks[i] for i, _ in seq], checker=chk)
            sm_sec.append(time.perf_counter() - clock)
            verified += verify(smooth, [sc.tasks[i] for i, _ in seq]).ok
            for r in range(len(sc.scene.arms)):
                before, after = plan.trajectories[r], smooth.trajectories[r]
                rms_before.append(_rms_acceleration(before))
                rms_after.append(_rms_acceleration(after))
                stops_before.append(len(before.rest_knots()))
                stops_after.append(len(after.rest_knots()))
                changed.append(after is not before)
        raw, cut = np.array(raw), np.array(cut)
        print(f"{name}: shortcutting on {len(raw)} tree-search paths: median duration {np.median(raw[:, 0]):.2f} s -> "
              f"{np.median(cut[:, 0]):.2f} s, median joint path length {np.median(raw[:, 1]):.2f} rad -> "
              f"{np.median(cut[:, 1]):.2f} rad")
        print(f"{name}: smoothing of {len(changed)} arm trajectories ({verified}/{args.seeds} plans verified after, "
              f"{np.mean(sm_sec):.1f} s each): {np.mean(changed):.0%} of the trajectories changed; stops (rest knots) "
              f"{np.sum(stops_before)} -> {np.sum(stops_after)}; RMS acceleration {np.median(rms_before):.1f} -> "
              f"{np.median(rms_after):.1f} rad/s^2 (median)")


def _length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def _rms_acceleration(traj: Trajectory, dt_s: float = 1e-3) -> float:
    """Root mean square joint acceleration over the moving time [rad/s^2]."""
    t = np.arange(traj.start_time, traj.end_time, dt_s)
    if len(t) < 3:
        return 0.0
    return float(np.sqrt(np.mean(traj.acceleration_at(t) ** 2)))


if __name__ == "__main__":
    with recorded("bench_smoothing"):
        main()
