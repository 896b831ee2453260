"""A stroke turned into one arm's joint path: inverse kinematics along the line, each sample
seeded with the one before, so the joints move continuously (a step larger than
`MAX_STEP_RAD` between neighbouring samples is a change of IK branch, and the stroke is not
drawn that way), then timed along the line (`core.model.stroke_timing`).

The line is sampled every `SAMPLE_M` or closer, its vertices kept; the arm stops at a
vertex where the line turns by more than `CORNER_DEG` (pen down), and passes the others.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from core.model.inverse_kinematics import solve_target
from core.model.limits import JointLimits
from core.model.polyline import resampled
from core.model.scene import Arm
from core.model.stroke_timing import follow_path, path_between, tip_duration
from core.model.tasks import ToolTarget
from core.model.trajectory import Trajectory

SAMPLE_M = 0.005
"""Largest distance between two samples of the line the arm's path is solved at [m]."""
MAX_STEP_RAD = 0.15
"""Largest joint step between neighbouring samples of a continuous path [rad]."""
LIMIT_MARGIN_RAD = 0.01
"""A traced path keeps this far inside every joint's position limits [rad]."""
CORNER_DEG = 20.0
"""The arm stops (pen down) where the line turns by more than this [deg]."""
KNOT_M = 0.02
"""`StrokePath.knots` are about this far apart along the line [m]."""
_DOWN = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class StrokePath:
    """One arm's way along a stroke, in the direction it draws it. Its timing (`motion`) is
    made when first asked for: of the paths traced for a stroke only the ones kept as goals
    are ever timed."""

    points: np.ndarray
    """(K, 3) the samples of the line [m]."""
    s: np.ndarray
    """(K,) their arc lengths from the first [m]."""
    q: np.ndarray
    """(K, n) the joint configuration at each sample."""
    stops: tuple[int, ...]
    """Sample indices the arm stops at (the ends and the sharp corners)."""
    speed: float
    """The tip's speed along the line at most [m/s]."""
    limits: JointLimits = field(repr=False, compare=False)
    reverse_of: StrokePath | None = field(default=None, repr=False, compare=False)
    """The path this one is the other way round of (its drawing played backwards)."""

    @cached_property
    def motion(self) -> Trajectory:
        """The drawing, from rest at the first sample at t = 0 to rest at the last."""
        if self.reverse_of is not None:
            return self.reverse_of.motion.reversed()
        return follow_path(self.q, self.s, np.array(self.stops, int), self.speed, self.limits)

    @property
    def duration_s(self) -> float:
        return float(self.motion.end_time - self.motion.start_time)

    @property
    def quickest_s(self) -> float:
        """The drawing's duration were the joints never the limit: the tip's own law, piece
        by piece between stops (a lower bound on `duration_s`, without timing the path)."""
        return tip_duration(np.diff(self.s[list(self.stops)]), self.speed)

    def reversed(self) -> StrokePath:
        """The same path drawn from its other end (the drawing played backwards: within the
        same limits)."""
        K = len(self.q)
        return StrokePath(self.points[::-1].copy(), self.s[-1] - self.s[::-1], self.q[::-1].copy(),
                          tuple(sorted(K - 1 - i for i in self.stops)), self.speed, self.limits, self)

    def knots(self) -> tuple[np.ndarray, ...]:
        """A few configurations along the path, the ends and the stops among them, about
        `KNOT_M` apart (what the search's footprints and conflict estimates go through)."""
        every = max(1, round(KNOT_M / SAMPLE_M))
        idx = sorted({0, len(self.q) - 1, *self.stops, *range(0, len(self.q), every)})
        return tuple(self.q[i] for i in idx)


def sampled(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
    """The polyline `points` (P, 3) sampled at most `SAMPLE_M` apart with its vertices kept:
    samples (K, 3), their arc lengths (K,), and the indices of the sharp corners."""
    p = np.asarray(points, float)
    p = p[np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9])]  # no repeated points
    pts, s, at = resampled(p, SAMPLE_M)
    corners = tuple(int(at[i]) for i in range(1, len(p) - 1) if _turn_deg(p[i - 1], p[i], p[i + 1]) > CORNER_DEG)
    return pts, s, corners


def trace(arm: Arm, points: np.ndarray, q0: np.ndarray, speed: float) -> StrokePath | str:
    """The arm's path along the polyline `points` (P, 3) from configuration q0 (at the first
    point), timed at `speed`; or why it cannot be drawn that way."""
    pts, s, corners = sampled(points)
    q = np.empty((len(pts), arm.model.dof))
    q[0] = q0
    for k in range(1, len(pts)):
        sol = solve_target(arm, ToolTarget(pts[k], _DOWN, free_yaw=True), q[k - 1][None], enough=1)
        if not len(sol):
            return f"no IK solution {s[k] * 1000:.0f} mm along the stroke"
        if float(np.abs(sol[0] - q[k - 1]).max()) > MAX_STEP_RAD:
            return f"the arm would change its posture {s[k] * 1000:.0f} mm along the stroke"
        q[k] = sol[0]
    lo, hi = arm.model.lower + LIMIT_MARGIN_RAD, arm.model.upper - LIMIT_MARGIN_RAD
    near = np.flatnonzero(((q < lo) | (q > hi)).any(axis=1))
    if len(near):  # the spline between samples must not cross a limit the samples touch
        return f"a joint comes within {LIMIT_MARGIN_RAD:g} rad of its limit {s[near[0]] * 1000:.0f} mm along the stroke"
    stops = tuple(sorted({0, len(q) - 1, *corners}))
    dense = path_between(q, s, stops)  # the spline between samples, which the timing follows
    if (dense < arm.model.lower).any() or (dense > arm.model.upper).any():
        return "the drawing would leave the joint limits"
    return StrokePath(pts, s, q, stops, float(speed), arm.limits)


def _turn_deg(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    u, v = b - a, c - b
    nu, nv = float(np.linalg.norm(u)), float(np.linalg.norm(v))
    if nu <= 0 or nv <= 0:
        return 0.0
    return math.degrees(math.acos(float(np.clip(u @ v / (nu * nv), -1.0, 1.0))))
