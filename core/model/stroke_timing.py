"""Timing of a joint path that must be followed exactly: a pen drawing a stroke.

A straight joint move (`core.model.timing`) may take any shape between its ends; a stroke
may not: the pen tip has to stay on the line. The arm's path is given as joint samples q_k
at arc lengths s_k along the line (`core.planning.stroke_path`), interpolated by a cubic
spline in s, and the tip's progress along the line is a jerk-limited rest-to-rest profile
s(t) capped at the drawing speed. Joint motion is q(s(t)); its velocity q' s', its
acceleration q'' s'^2 + q' s''. That composition is sampled every `STEP_S`, and between two
samples three pieces of constant jerk join their positions, velocities and accelerations
exactly, so the result is a `Trajectory` like every other motion of a plan, with limits that
are checked exactly. Where a joint would exceed its limits, the whole piece is slowed down
uniformly (time stretched by k scales velocity by 1/k, acceleration by 1/k^2, jerk by 1/k^3),
which keeps its shape. The path stops (at rest, pen down) at the corners the caller names.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import make_interp_spline

from core.model.limits import JointLimits
from core.model.timing import follow, min_duration
from core.model.trajectory import Trajectory

STEP_S = 0.02
"""Time between the samples of q(s(t)) joined by constant-jerk pieces [s]."""
TIP_ACCELERATION = 1.0
"""The tip's acceleration along the line at most [m/s^2] (then the joints' limits)."""
TIP_JERK = 20.0
"""The tip's jerk along the line at most [m/s^3]."""
_GAPS = np.array([[1.0, 1.0, 1.0], [5 / 2, 3 / 2, 1 / 2], [19 / 6, 7 / 6, 1 / 6]])
"""Three pieces of constant jerk j1, j2, j3, each tau long, from (q, v, a): they add
tau (j1 + j2 + j3) to the acceleration, tau^2 (5/2 j1 + 3/2 j2 + 1/2 j3) to the velocity
beyond a 3 tau, and tau^3 (19/6 j1 + 7/6 j2 + 1/6 j3) to the position beyond coasting."""
_JERKS = np.linalg.inv(_GAPS).T
"""Maps the scaled gaps (K, n, 3) to the jerks (K, n, 3): gaps @ _JERKS."""


def follow_path(q: np.ndarray, s: np.ndarray, stops: np.ndarray, speed: float, limits: JointLimits,
                t0: float = 0.0) -> Trajectory:
    """A trajectory along the joint path q (K, n) at arc lengths s (K,) [m], from rest at
    t0, the tip at most `speed` [m/s] along the line on its jerk-limited law, stopping at the
    sample indices `stops` (the first and last are always stops), within `limits` (each
    piece between stops slowed down uniformly as far as its worst joint asks)."""
    q = np.atleast_2d(np.asarray(q, float))
    s = np.asarray(s, float)
    parts = []
    t = float(t0)
    for i, j, spline in _splines(q, s, stops):
        times, pos, vel, acc = _piece(spline, q[i], q[j], float(s[j] - s[i]), speed, limits)
        parts.append((times + t if not parts else times[1:] + t, pos if not parts else pos[1:],
                      vel if not parts else vel[1:], acc if not parts else acc[1:]))
        t += float(times[-1])
    if not parts:
        return Trajectory.hold(q[0], t0)
    return Trajectory(*(np.concatenate([p[k] for p in parts]) for k in range(4)))


def tip_duration(lengths: np.ndarray, speed: float) -> float:
    """Total time of the tip's own rest-to-rest law over pieces of these lengths [m] (what a
    drawing takes when no joint limit slows it)."""
    lengths = np.asarray(lengths, float)
    lengths = lengths[lengths > 0]
    if not len(lengths):
        return 0.0
    return float(min_duration(lengths[:, None], _tip_limits(speed)).sum())


def path_between(q: np.ndarray, s: np.ndarray, stops, per: int = 4) -> np.ndarray:
    """(M, n) the splines the timing follows between stops, at `per` points per sample
    interval (to check them against the position limits before timing)."""
    out = [q[:1]]
    for i, j, spline in _splines(q, s, stops):
        out.append(spline(np.linspace(0.0, s[j] - s[i], per * (j - i) + 1)[1:]))
    return np.vstack(out)


def _splines(q: np.ndarray, s: np.ndarray, stops):
    """(i, j, spline) per stretch between consecutive stops that has a length: the cubic
    spline (or lower, on few samples) through q[i..j] over s - s[i], the path the timing
    follows there."""
    cut = sorted({0, len(q) - 1, *(int(k) for k in stops)})
    for i, j in zip(cut[:-1], cut[1:]):
        if s[j] > s[i]:
            yield i, j, make_interp_spline(s[i:j + 1] - s[i], q[i:j + 1], k=min(3, j - i))


def _tip_limits(speed: float) -> JointLimits:
    return JointLimits(np.array([speed]), np.array([TIP_ACCELERATION]), np.array([TIP_JERK]))


def _piece(spline, q_start: np.ndarray, q_end: np.ndarray, length: float, speed: float, limits: JointLimits):
    """One stretch between two stops along `spline`, `length` long, from rest at q_start to
    rest at q_end from t = 0: knot times, positions, velocities and accelerations."""
    law = follow(np.array([[0.0], [length]]), _tip_limits(speed))
    T = law.end_time
    ts = np.linspace(0.0, T, max(2, math.ceil(T / STEP_S) + 1))
    u = np.clip(law.at(ts)[:, 0], 0.0, length)
    ud, udd = law.velocity_at(ts)[:, 0], law.acceleration_at(ts)[:, 0]
    ud[[0, -1]] = udd[[0, -1]] = 0.0
    d1, d2 = spline(u, 1), spline(u, 2)
    Q = spline(u)
    Q[0], Q[-1] = q_start, q_end
    V = d1 * ud[:, None]
    A = d2 * ud[:, None] ** 2 + d1 * udd[:, None]
    traj = _joined(ts, Q, V, A)
    peak = max(float(np.max(traj.peak_speed() / limits.velocity)),
               math.sqrt(float(np.max(traj.peak_acceleration() / limits.acceleration))),
               float(np.max(traj.peak_jerk() / limits.jerk)) ** (1 / 3))
    k = peak * (1 + 1e-9) if peak > 1.0 else 1.0  # slower, the same path
    return traj.times * k, traj.positions, traj.velocities / k, traj.accelerations / k ** 2


def _joined(ts: np.ndarray, Q: np.ndarray, V: np.ndarray, A: np.ndarray) -> Trajectory:
    """Knots at ts (K,) with states Q, V, A (K, n), each interval split in three pieces of
    constant jerk that meet the next knot's state exactly."""
    tau = (np.diff(ts) / 3.0)[:, None]  # (K-1, 1)
    q, v, a = Q[:-1], V[:-1], A[:-1]
    gaps = np.stack([(A[1:] - a) / tau,
                     (V[1:] - v - 3 * a * tau) / tau ** 2,
                     (Q[1:] - q - 3 * v * tau - 4.5 * a * tau ** 2) / tau ** 3], axis=-1)
    jerks = gaps @ _JERKS  # (K-1, n, 3)
    K1, n = len(tau), Q.shape[1]
    T = np.empty(1 + 3 * K1)
    P, Vel, Acc = (np.empty((1 + 3 * K1, n)) for _ in range(3))
    T[0], P[0], Vel[0], Acc[0] = ts[0], Q[0], V[0], A[0]
    for p in range(2):  # the two inner knots of every interval
        j = jerks[..., p]
        q, v, a = (q + tau * (v + tau * (a / 2 + tau * j / 6)), v + tau * (a + tau * j / 2), a + tau * j)
        T[1 + p::3], P[1 + p::3], Vel[1 + p::3], Acc[1 + p::3] = ts[:-1] + (p + 1) * tau[:, 0], q, v, a
    T[3::3], P[3::3], Vel[3::3], Acc[3::3] = ts[1:], Q[1:], V[1:], A[1:]
    return Trajectory(T, P, Vel, Acc)
