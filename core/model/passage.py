"""Non-stop passage through the interior waypoints of a path, under the joint limits.

`core.model.timing` stops at every waypoint: exact, straight and simple to check, but each
stop costs a braking and an acceleration phase that a real controller would blend away. Here
a chain of waypoints is followed without stopping: the arm passes each interior waypoint
with a chosen velocity (zero acceleration), and between two waypoints it follows ruckig's
time-optimal jerk-limited state-to-state motion (all joints finishing together). Between
waypoints the motion is no longer the straight segment, so whoever uses it checks the motion
as executed (`Trajectory` samples), not the segment. The result is a `Trajectory` whose knots
are the phase boundaries of every joint, so it is sampled and limit-checked exactly like any
other. Ruckig's community version has no intermediate waypoints, hence the through-velocities
chosen here (`through_velocities`).
"""
from __future__ import annotations

import numpy as np
import ruckig

from core.model.limits import JointLimits
from core.model.timing import segment_durations
from core.model.trajectory import Trajectory

_MERGE_S = 1e-9
"""Phase boundaries of different joints closer than this become one knot [s]."""


def through_velocities(path: np.ndarray, limits: JointLimits, scale: float = 1.0) -> np.ndarray:
    """(K, n) velocities at the waypoints of `path` (K, n): zero at both ends; inside, per
    joint, the slower of the average velocities of the straight moves before and after it
    (each at its quickest rest-to-rest duration) when both move the joint the same way, else
    zero (the joint turns there), times `scale`."""
    path = np.atleast_2d(np.asarray(path, float))
    v = np.zeros_like(path)
    if len(path) < 3:
        return v
    dq = np.diff(path, axis=0)
    dur = segment_durations(path, limits)
    with np.errstate(divide="ignore", invalid="ignore"):
        avg = np.where(dur[:, None] > 0, dq / dur[:, None], 0.0)
    a, b = avg[:-1], avg[1:]
    same = np.sign(a) * np.sign(b) > 0
    v[1:-1] = np.where(same, np.sign(a) * np.minimum(np.abs(a), np.abs(b)), 0.0) * scale
    return np.clip(v, -limits.velocity, limits.velocity)


def pass_through(path: np.ndarray, velocities: np.ndarray, limits: JointLimits, lower: np.ndarray,
                 upper: np.ndarray, t0: float = 0.0) -> Trajectory | None:
    """The trajectory from rest at path[0] (time t0) to rest at path[-1] that passes every
    waypoint k with velocities[k] (zero acceleration), each stretch ruckig's time-optimal
    state-to-state motion within the velocity, acceleration and jerk limits and the joint
    position limits `lower` / `upper` (n,). None when ruckig finds no such motion."""
    path = np.atleast_2d(np.asarray(path, float))
    vel = np.asarray(velocities, float)
    K, n = path.shape
    if K < 2:
        return Trajectory.hold(path[0], t0)
    otg = ruckig.Ruckig(n)
    inp = ruckig.InputParameter(n)
    inp.max_velocity = limits.velocity.tolist()
    inp.max_acceleration = limits.acceleration.tolist()
    inp.max_jerk = limits.jerk.tolist()
    inp.min_position = np.asarray(lower, float).tolist()
    inp.max_position = np.asarray(upper, float).tolist()
    zero = [0.0] * n
    times, states = [np.array([t0])], [np.stack([path[0], np.zeros(n), np.zeros(n)], axis=1)[None]]
    t = t0
    for k in range(K - 1):
        inp.current_position, inp.current_velocity, inp.current_acceleration = path[k].tolist(), vel[k].tolist(), zero
        inp.target_position, inp.target_velocity, inp.target_acceleration = (path[k + 1].tolist(),
                                                                              vel[k + 1].tolist(), zero)
        out = ruckig.Trajectory(n)
        if otg.calculate(inp, out) not in (ruckig.Result.Working, ruckig.Result.Finished):
            return None
        knots = _knots(out, n)
        if knots is None:
            return None
        tk, sk = knots
        times.append(t + tk[1:])
        states.append(sk[1:])
        t += float(tk[-1])
        states[-1][-1] = np.stack([path[k + 1], vel[k + 1], np.zeros(n)], axis=1)  # exactly the waypoint
    T = np.concatenate(times)
    S = np.concatenate(states)  # (K', n, 3)
    return Trajectory(T, S[:, :, 0], S[:, :, 1], S[:, :, 2])


def _knots(out: ruckig.Trajectory, n: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Knot times (M,) from 0 to the duration and states (M, n, 3) [position, velocity,
    acceleration] of one ruckig motion: the union of every joint's phase boundaries, within
    which every joint has one constant jerk."""
    profs = out.profiles[0]
    bounds, phases = [], []
    for d in range(n):
        p = profs[d]
        if p.brake.duration > 0 or p.accel.duration > 0:
            return None  # the start was outside the limits: not a state this module produces
        ts = np.concatenate([[0.0], np.cumsum(p.t)])
        bounds.append(ts)
        phases.append((ts, np.asarray(p.p), np.asarray(p.v), np.asarray(p.a), np.asarray(p.j)))
    dur = float(out.duration)
    b = np.unique(np.clip(np.concatenate(bounds), 0.0, dur))
    b = b[np.concatenate([[True], np.diff(b) > _MERGE_S])]
    if dur - b[-1] > _MERGE_S:
        b = np.append(b, dur)
    b[-1] = dur
    S = np.empty((len(b), n, 3))
    for d, (ts, p, v, a, j) in enumerate(phases):
        k = np.clip(np.searchsorted(ts, b, side="right") - 1, 0, 6)
        x = np.maximum(b - ts[k], 0.0)
        S[:, d, 0] = p[k] + x * (v[k] + x * (a[k] / 2 + x * j[k] / 6))
        S[:, d, 1] = v[k] + x * (a[k] + x * j[k] / 2)
        S[:, d, 2] = a[k] + x * j[k]
    return b, S
