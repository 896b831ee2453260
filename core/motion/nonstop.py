"""Legs that pass their interior waypoints without stopping, where that is free and sooner.

The planners return a leg as waypoints the arm stops at (`core.model.timing`): a guide or
tree path, a detour through the rest pose, a step back along an escape. Wherever the leg
goes from one quickest move straight into the next (no wait, no slowed move in between),
the stop is pure loss. This re-times each such run as one non-stop motion
(`core.model.passage`) and keeps the leg only if the motion as executed (it leaves the
straight segments) is free at the planner's resolution, passes the caller's final check
(the certified one, with the goal's hold), and respects the earliest allowed arrival. Two ways to fit
a quicker run into the leg are tried: everything after it moves earlier by what it saves,
or what follows keeps its times (the arm waits before the next wait or slowed move: the
other arms were timed around those), which only helps the last stretch into the goal.
"""
from __future__ import annotations

from collections.abc import Callable
from functools import reduce

import numpy as np

from core.model.limits import JointLimits
from core.model.passage import pass_through, through_velocities
from core.model.timing import min_duration, rest_to_rest
from core.model.trajectory import Trajectory

SCALES = (2.0, 1.0, 0.5)
"""Through-velocity scales tried (`through_velocities`), quickest first."""
SAMPLE_S = 0.01
"""Time step of the samples a non-stop leg is screened at [s] (the final check is the
caller's, over continuous time)."""
MIN_GAIN_S = 1e-3
"""A run re-timed non-stop must save at least this much to be tried [s]."""
_TINY = 1e-12


def runs(times: np.ndarray, positions: np.ndarray, limits: JointLimits) -> list[tuple[int, int]]:
    """Waypoint index pairs (i, j), j >= i + 2, of the maximal stretches made of quickest
    moves back to back (each as long as its rest-to-rest minimum, none standing still)."""
    t, q = np.asarray(times, float), np.atleast_2d(positions)
    if len(t) < 3:
        return []
    dq = np.diff(q, axis=0)
    moving = np.abs(dq).max(axis=1) > _TINY
    tight = moving & (np.diff(t) <= min_duration(dq, limits) + 1e-6)
    out, i = [], None
    for k, ok in enumerate(list(tight) + [False]):
        if ok and i is None:
            i = k
        elif not ok and i is not None:
            if k - i >= 2:
                out.append((i, k))
            i = None
    return out


def nonstop_leg(world, final_ok: Callable[[Trajectory], bool], times: np.ndarray, positions: np.ndarray,
                limits: JointLimits, lower: np.ndarray, upper: np.ndarray, *, t_min: float = 0.0
                ) -> Trajectory | None:
    """The leg (times (K,), positions (K, n), stopping at each) with its runs passed through,
    or None when no version arrives sooner and is free.

    Args:
        world: the leg's collision world at the planner's resolution (`PlanWorld`:
            `samples_free`), a quick screen.
        final_ok: the final check of a candidate leg, its goal's hold included.
        t_min: earliest allowed arrival [s].
    """
    t, q = np.asarray(times, float), np.atleast_2d(np.asarray(positions, float))
    found = runs(t, q, limits)
    if not found:
        return None
    options = []  # per run: re-timed pieces from t = 0, quickest first
    for i, j in found:
        pieces = []
        for s in SCALES:
            p = pass_through(q[i:j + 1], through_velocities(q[i:j + 1], limits, s), limits, lower, upper)
            if p is not None and p.end_time < t[j] - t[i] - MIN_GAIN_S \
                    and all(abs(p.end_time - o.end_time) > MIN_GAIN_S for o in pieces):
                pieces.append(p)
        options.append(sorted(pieces, key=lambda p: p.end_time))
    if not any(options):
        return None
    arrival0 = float(t[-1])
    tried = []
    for rank in range(len(SCALES)):
        chosen = [o[min(rank, len(o) - 1)] if o else None for o in options]
        for keep_times in (False, True):
            leg = _assemble(t, q, found, chosen, keep_times, limits)
            if leg.end_time < t_min:
                leg = _delay(leg, t_min - leg.end_time)
            if leg.end_time >= arrival0 - MIN_GAIN_S or any(_same(leg, o) for o in tried):
                continue
            tried.append(leg)
            if _free(world, leg, SAMPLE_S) and final_ok(leg):
                return leg
    return None


def _assemble(t, q, found, chosen, keep_times: bool, limits: JointLimits) -> Trajectory:
    """The leg from t[0]: every run with its chosen piece (None: as planned), every other move
    as planned; with keep_times, a move that is not in a run starts at its planned time (the
    arm waits before it when early), else right after the one before."""
    run_at = {i: (j, p) for (i, j), p in zip(found, chosen) if p is not None}
    parts, now, k = [], float(t[0]), 0
    while k < len(t) - 1:
        if k in run_at:
            j, p = run_at[k]
            parts.append(p.shifted(now))
            now, k = now + p.end_time, j
            continue
        start = max(now, float(t[k])) if keep_times else now
        dur = float(t[k + 1] - t[k])
        if start > now + _TINY:
            parts.append(Trajectory.hold(q[k], now, start))
        parts.append(rest_to_rest(np.array([start, start + dur]), q[k:k + 2], limits))
        now, k = start + dur, k + 1
    return reduce(Trajectory.then, parts)


def _delay(leg: Trajectory, by: float) -> Trajectory:
    """The leg leaving `by` seconds later (holding its start until then)."""
    return Trajectory.hold(leg.start, leg.start_time, leg.start_time + by).then(leg.shifted(by))


def _same(a: Trajectory, b: Trajectory) -> bool:
    return len(a.times) == len(b.times) and np.allclose(a.times, b.times) and np.allclose(a.positions, b.positions)


def _free(world, leg: Trajectory, step_s: float) -> bool:
    """Whether the leg is free as executed: samples `step_s` apart, each checked on the way
    from the one before."""
    n = max(int(np.ceil((leg.end_time - leg.start_time) / step_s)), 1)
    ts = np.linspace(leg.start_time, leg.end_time, n + 1)
    return bool(world.samples_free(ts, leg.at(ts)).all())
