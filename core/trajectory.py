"""Time-parameterized joint paths of one arm, defined for all time.

Before its first knot an arm holds its first configuration, after its last knot its last
one, so a plan can be sampled anywhere without special cases. Between knots the motion is
linear (what the planner produces), or, when knot velocities are given, the piecewise
quadratic with those velocities (what the smoother produces: velocity is linear inside a
segment, so the knot velocities bound it everywhere and acceleration is piecewise constant).
A smoothed trajectory may keep some intervals linear (`linear` mask) where smoothing failed.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import CoreError

TIME_EPS_S = 1e-9


@dataclass(frozen=True)
class Trajectory:
    """Knots of one arm's motion."""

    times: np.ndarray
    """(K,) strictly increasing knot times [s]."""
    positions: np.ndarray
    """(K, n) joint positions at the knots [rad]."""
    velocities: np.ndarray | None = None
    """(K, n) joint velocities at the knots [rad/s]; None means linear interpolation.
    Must satisfy q[k+1] = q[k] + dt * (v[k] + v[k+1]) / 2 (checked) on quadratic intervals."""
    linear: np.ndarray | None = None
    """(K-1,) bool, with velocities: True for intervals that stay linear (knot velocities
    are ignored there); None: none."""

    def __post_init__(self):
        t = np.asarray(self.times, float)
        q = np.atleast_2d(np.asarray(self.positions, float))
        if t.ndim != 1 or len(t) != len(q) or len(t) == 0:
            raise CoreError(f"trajectory needs K times and (K, n) positions, got {t.shape} and {q.shape}")
        if np.any(np.diff(t) <= 0):
            raise CoreError("trajectory times must be strictly increasing")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "positions", q)
        if self.velocities is not None:
            v = np.asarray(self.velocities, float)
            if v.shape != q.shape:
                raise CoreError(f"velocities {v.shape} do not match positions {q.shape}")
            lin = np.zeros(len(t) - 1, bool) if self.linear is None else np.asarray(self.linear, bool)
            if lin.shape != (len(t) - 1,):
                raise CoreError(f"linear mask needs {len(t) - 1} entries, got {lin.shape}")
            dt = np.diff(t)[:, None]
            err = np.abs(q[1:] - (q[:-1] + dt * (v[1:] + v[:-1]) / 2)).max(axis=1) if len(t) > 1 else np.zeros(0)
            if np.any(err[~lin] > 1e-6):
                raise CoreError("knot velocities are inconsistent with knot positions")
            object.__setattr__(self, "velocities", v)
            object.__setattr__(self, "linear", lin)

    # ------------------------------------------------------------------ constructors
    @staticmethod
    def hold(q: np.ndarray, t: float = 0.0) -> "Trajectory":
        """Stand still at q for all time."""
        return Trajectory(np.array([t]), np.asarray(q, float)[None])

    @staticmethod
    def through(times: np.ndarray, positions: np.ndarray) -> "Trajectory":
        """Linear trajectory, dropping repeated knots (same time) so times increase strictly."""
        t = np.asarray(times, float)
        q = np.atleast_2d(np.asarray(positions, float))
        keep = np.concatenate([[True], np.diff(t) > TIME_EPS_S])
        return Trajectory(t[keep], q[keep])

    # ------------------------------------------------------------------ queries
    @property
    def dof(self) -> int:
        return int(self.positions.shape[1])

    @property
    def start_time(self) -> float:
        return float(self.times[0])

    @property
    def end_time(self) -> float:
        return float(self.times[-1])

    @property
    def start(self) -> np.ndarray:
        return self.positions[0]

    @property
    def end(self) -> np.ndarray:
        return self.positions[-1]

    def at(self, t: float | np.ndarray) -> np.ndarray:
        """Positions at time(s) t: (n,) for a scalar, (T, n) for a (T,) array."""
        scalar = np.ndim(t) == 0
        tt = np.atleast_1d(np.asarray(t, float))
        times, q = self.times, self.positions
        if len(times) == 1:
            out = np.broadcast_to(q[0], (len(tt), q.shape[1])).copy()
            return out[0] if scalar else out
        tc = np.clip(tt, times[0], times[-1])
        k = np.clip(np.searchsorted(times, tc, side="right") - 1, 0, len(times) - 2)
        dt = times[k + 1] - times[k]
        tau = (tc - times[k])[:, None]
        out = q[k] + (q[k + 1] - q[k]) * (tau / dt[:, None])
        if self.velocities is not None:
            v = self.velocities
            quad = ~self.linear[k]
            out[quad] = (q[k] + v[k] * tau + (v[k + 1] - v[k]) * tau**2 / (2 * dt[:, None]))[quad]
        return out[0] if scalar else out

    def velocity_at(self, t: float | np.ndarray) -> np.ndarray:
        """Joint velocities at time(s) t (zero outside the knots); (n,) or (T, n)."""
        scalar = np.ndim(t) == 0
        tt = np.atleast_1d(np.asarray(t, float))
        times, q = self.times, self.positions
        out = np.zeros((len(tt), q.shape[1]))
        if len(times) > 1:
            inside = (tt >= times[0]) & (tt < times[-1])
            ti = tt[inside]
            k = np.clip(np.searchsorted(times, ti, side="right") - 1, 0, len(times) - 2)
            dt = (times[k + 1] - times[k])[:, None]
            vel = (q[k + 1] - q[k]) / dt
            if self.velocities is not None:
                v = self.velocities
                quad = ~self.linear[k]
                vel[quad] = (v[k] + (v[k + 1] - v[k]) * (ti - times[k])[:, None] / dt)[quad]
            out[inside] = vel
        return out[0] if scalar else out

    def peak_speed(self) -> np.ndarray:
        """(n,) largest |joint velocity| over the whole trajectory [rad/s]."""
        if len(self.times) == 1:
            return np.zeros(self.dof)
        return self.interval_speeds().max(axis=0)

    def interval_speeds(self) -> np.ndarray:
        """(K-1, n) largest |velocity| of each joint inside each knot interval."""
        lin = np.abs(np.diff(self.positions, axis=0)) / np.diff(self.times)[:, None]
        if self.velocities is None:
            return lin
        a = np.abs(self.velocities)
        return np.where(self.linear[:, None], lin, np.maximum(a[:-1], a[1:]))

    def segment_speeds(self, weights: np.ndarray | None = None) -> np.ndarray:
        """(K-1,) speed bound inside each knot interval: the fastest |joint velocity| [rad/s],
        or with `weights` (n,) (lever arms [m]) the bound sum_j w_j |v_j| [m/s]."""
        if len(self.times) == 1:
            return np.zeros(0)
        a = self.interval_speeds()
        return a @ weights if weights is not None else a.max(axis=1)

    def path_length(self) -> float:
        """Sum over knot intervals of the joint-space Euclidean step [rad] (linear view)."""
        return float(np.linalg.norm(np.diff(self.positions, axis=0), axis=1).sum())

    # ------------------------------------------------------------------ editing (returns new objects)
    def until(self, t: float) -> "Trajectory":
        """The part up to time t (the arm then holds where it is at t)."""
        if t >= self.end_time:
            return self
        if t <= self.start_time:
            return Trajectory.hold(self.start, self.start_time)
        if self.velocities is not None:
            raise CoreError("cutting a smoothed trajectory is not supported")
        keep = self.times < t - TIME_EPS_S
        return Trajectory(np.append(self.times[keep], t), np.vstack([self.positions[keep], self.at(t)[None]]))

    def then(self, other: "Trajectory") -> "Trajectory":
        """Append `other`, which must start where and no earlier than this one ends."""
        if other.start_time < self.end_time - 1e-9:
            raise CoreError(f"appended trajectory starts at {other.start_time:.6f} s, before {self.end_time:.6f} s")
        if not np.allclose(other.start, self.end, atol=1e-6):
            raise CoreError("appended trajectory does not start where this one ends")
        if self.velocities is not None or other.velocities is not None:
            raise CoreError("joining smoothed trajectories is not supported")
        t = np.concatenate([self.times, other.times])
        q = np.vstack([self.positions, other.positions])
        return Trajectory.through(t, q)
