"""Time-parameterized joint motion of one arm, defined for all time.

Piecewise cubic: at each knot the positions, velocities and accelerations, and between two
knots a constant jerk, so position, velocity, acceleration and jerk are exact everywhere and
their limits can be checked exactly (acceleration is linear between knots, jerk constant).
A trajectory starts and ends at rest: before its first knot the arm holds its first
configuration, after its last knot its last one, so a plan can be sampled anywhere without
special cases and never jumps in velocity. `core.model.timing` builds trajectories from waypoints.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.model.cubic_kernel import evaluate
from core.model.errors import CoreError
from core.model.variation_kernel import cumulative_variation, knot_variation

TIME_EPS_S = 1e-9
REST_TOL = 1e-7
"""|velocity| [rad/s] and |acceleration| [rad/s^2] below which a knot counts as at rest."""
_CONSISTENCY_TOL = 1e-6
_COMPILED = True
"""Evaluate with `core.model.cubic_kernel` (False: the numpy expressions, the reference)."""


@dataclass(frozen=True)
class Trajectory:
    """Knots of one arm's motion."""

    times: np.ndarray
    """(K,) strictly increasing knot times [s]."""
    positions: np.ndarray
    """(K, n) joint positions at the knots [rad]."""
    velocities: np.ndarray | None = None
    """(K, n) joint velocities at the knots [rad/s]; None: all zero."""
    accelerations: np.ndarray | None = None
    """(K, n) joint accelerations at the knots [rad/s^2]; None: all zero. Each interval's
    constant jerk is (a[k+1] - a[k]) / dt, and the knots must agree with it (checked)."""

    def __post_init__(self):
        t = np.asarray(self.times, float)
        q = np.atleast_2d(np.asarray(self.positions, float))
        if t.ndim != 1 or len(t) != len(q) or len(t) == 0:
            raise CoreError(f"trajectory needs K times and (K, n) positions, got {t.shape} and {q.shape}")
        if np.any(np.diff(t) <= 0):
            raise CoreError("trajectory times must be strictly increasing")
        v = np.zeros_like(q) if self.velocities is None else np.asarray(self.velocities, float)
        a = np.zeros_like(q) if self.accelerations is None else np.asarray(self.accelerations, float)
        if v.shape != q.shape or a.shape != q.shape:
            raise CoreError(f"velocities {v.shape} / accelerations {a.shape} do not match positions {q.shape}")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v)) and np.all(np.isfinite(a))):
            raise CoreError("trajectory values must be finite")
        for end, name in ((0, "start"), (-1, "end")):
            if np.abs(v[end]).max(initial=0) > REST_TOL or np.abs(a[end]).max(initial=0) > REST_TOL:
                raise CoreError(f"a trajectory must {name} at rest (zero velocity and acceleration)")
        h = np.diff(t)[:, None]
        jerk = (a[1:] - a[:-1]) / h if len(t) > 1 else np.zeros((0, q.shape[1]))
        if len(t) > 1:
            q_end = q[:-1] + h * (v[:-1] + h * (a[:-1] / 2 + h * jerk / 6))
            v_end = v[:-1] + h * (a[:-1] + h * jerk / 2)
            bad = (np.abs(q_end - q[1:]).max(axis=1) > _CONSISTENCY_TOL) | \
                  (np.abs(v_end - v[1:]).max(axis=1) > _CONSISTENCY_TOL * max(1.0, float(np.abs(v).max())))
            if np.any(bad):
                k = int(np.argmax(bad))
                raise CoreError(f"knot {k + 1} at t={t[k + 1]:.6f} s is inconsistent with the knot before it "
                                "(positions, velocities and accelerations must follow one constant jerk)")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "positions", q)
        object.__setattr__(self, "velocities", v)
        object.__setattr__(self, "accelerations", a)
        object.__setattr__(self, "jerks", jerk)

    # ------------------------------------------------------------------ constructors
    @staticmethod
    def hold(q: np.ndarray, t: float = 0.0, until: float | None = None) -> Trajectory:
        """Stand still at q for all time; with `until`, knots at t and until (a wait that
        `then` can join between two motions)."""
        q = np.asarray(q, float)
        if until is None or until <= t:
            return Trajectory(np.array([t]), q[None])
        return Trajectory(np.array([t, until]), np.vstack([q, q]))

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

    def _eval(self, t, order: int) -> np.ndarray:
        scalar = np.ndim(t) == 0
        tt = np.atleast_1d(np.asarray(t, float))
        times, q = self.times, self.positions
        if len(times) == 1:
            out = np.broadcast_to(q[0] if order == 0 else np.zeros(self.dof), (len(tt), self.dof)).copy()
            return out[0] if scalar else out
        if _COMPILED:
            out = evaluate(times, q, self.velocities, self.accelerations, self.jerks, tt, order)
            return out[0] if scalar else out
        k = np.clip(np.searchsorted(times, tt, side="right") - 1, 0, len(times) - 2)
        x = (np.clip(tt, times[0], times[-1]) - times[k])[:, None]
        q0, v0, a0, j = q[k], self.velocities[k], self.accelerations[k], self.jerks[k]
        if order == 0:
            out = q0 + x * (v0 + x * (a0 / 2 + x * j / 6))
            out[tt >= times[-1]] = q[-1]
            out[tt <= times[0]] = q[0]
        else:
            out = (v0 + x * (a0 + x * j / 2)) if order == 1 else (a0 + x * j) if order == 2 else j.copy()
            out[(tt >= times[-1]) | (tt < times[0])] = 0.0
        return out[0] if scalar else out

    def at(self, t: float | np.ndarray) -> np.ndarray:
        """Positions at time(s) t: (n,) for a scalar, (T, n) for a (T,) array."""
        return self._eval(t, 0)

    def velocity_at(self, t: float | np.ndarray) -> np.ndarray:
        """Joint velocities at time(s) t (zero outside the knots); (n,) or (T, n)."""
        return self._eval(t, 1)

    def acceleration_at(self, t: float | np.ndarray) -> np.ndarray:
        """Joint accelerations at time(s) t (zero outside the knots); (n,) or (T, n)."""
        return self._eval(t, 2)

    def interval_speeds(self) -> np.ndarray:
        """(K-1, n) largest |velocity| of each joint inside each knot interval (exact: the
        ends, or where the acceleration crosses zero)."""
        if len(self.times) == 1:
            return np.zeros((0, self.dof))
        v, a, j = self.velocities, self.accelerations, self.jerks
        h = np.diff(self.times)[:, None]
        out = np.maximum(np.abs(v[:-1]), np.abs(v[1:]))
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.where(j != 0, -a[:-1] / j, -1.0)
        inside = (x > 0) & (x < h)
        vx = v[:-1] + x * (a[:-1] + x * j / 2)
        return np.where(inside, np.maximum(out, np.abs(vx)), out)

    def position_range(self) -> tuple[np.ndarray, np.ndarray]:
        """(n,) lowest and (n,) highest position of each joint over the whole trajectory,
        exact: the knots, or where the velocity crosses zero inside an interval (a cubic
        piece can pass beyond both of its knots)."""
        lo, hi = self.positions.min(axis=0), self.positions.max(axis=0)
        if len(self.times) == 1:
            return lo, hi
        q, v, a, j = self.positions[:-1], self.velocities[:-1], self.accelerations[:-1], self.jerks
        h = np.diff(self.times)[:, None]
        # roots of v + a x + j x^2 / 2 (the linear equation where the jerk is zero)
        d2 = a * a - 2.0 * j * v  # the discriminant
        with np.errstate(divide="ignore", invalid="ignore"):
            disc = np.sqrt(np.maximum(d2, 0.0))
            roots = [np.where(j != 0, (-a + sgn * disc) / j, np.where(a != 0, -v / a, -1.0)) for sgn in (-1.0, 1.0)]
        for x in roots:
            inside = (x > 0) & (x < h) & (d2 >= 0)
            qx = np.where(inside, q + x * (v + x * (a / 2 + x * j / 6)), q)
            lo, hi = np.minimum(lo, qx.min(axis=0)), np.maximum(hi, qx.max(axis=0))
        return lo, hi

    def variation(self, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
        """(I, n) total variation of each joint over [t0[i], t1[i]] (t0 <= t1): the joint
        path length, exact (a cubic piece is monotone between the roots of its velocity).
        A point of the arm moves at most sum_j variation_j * lever_j in that time, which is
        what the certified motion checks rest on."""
        t0, t1 = np.atleast_1d(np.asarray(t0, float)), np.atleast_1d(np.asarray(t1, float))
        if len(self.times) == 1:
            return np.zeros((len(t0), self.dof))
        return self._cumulative_variation(t1) - self._cumulative_variation(t0)

    def _cumulative_variation(self, t: np.ndarray) -> np.ndarray:
        """(T, n) joint path length from the first knot to t (`core.model.variation_kernel`)."""
        if not hasattr(self, "_knot_variation"):
            object.__setattr__(self, "_knot_variation",
                               knot_variation(self.times, self.velocities, self.accelerations, self.jerks))
        return cumulative_variation(self.times, self.velocities, self.accelerations, self.jerks,
                                    self._knot_variation, np.ascontiguousarray(t, dtype=float))

    def peak_speed(self) -> np.ndarray:
        """(n,) largest |joint velocity| over the whole trajectory [rad/s]."""
        s = self.interval_speeds()
        return s.max(axis=0) if len(s) else np.zeros(self.dof)

    def peak_acceleration(self) -> np.ndarray:
        """(n,) largest |joint acceleration| [rad/s^2] (acceleration is linear between knots)."""
        return np.abs(self.accelerations).max(axis=0)

    def peak_jerk(self) -> np.ndarray:
        """(n,) largest |joint jerk| [rad/s^3]."""
        return np.abs(self.jerks).max(axis=0) if len(self.jerks) else np.zeros(self.dof)

    def segment_speeds(self, weights: np.ndarray | None = None) -> np.ndarray:
        """(K-1,) speed bound inside each knot interval: the fastest |joint velocity| [rad/s],
        or with `weights` (n,) (lever arms [m]) the bound sum_j w_j |v_j| [m/s]."""
        if len(self.times) == 1:
            return np.zeros(0)
        a = self.interval_speeds()
        return a @ weights if weights is not None else a.max(axis=1)

    def rest_knots(self) -> np.ndarray:
        """Indices of the knots at which the arm is at rest (the waypoints it stops at)."""
        return np.flatnonzero((np.abs(self.velocities).max(axis=1) <= REST_TOL)
                              & (np.abs(self.accelerations).max(axis=1) <= REST_TOL))

    def at_rest(self, t: float) -> bool:
        """Whether the arm is at rest at time t."""
        return bool(np.abs(self.velocity_at(t)).max() <= 1e-6 and np.abs(self.acceleration_at(t)).max() <= 1e-6)

    # ------------------------------------------------------------------ editing (returns new objects)
    def until(self, t: float) -> Trajectory:
        """The part up to time t, where the arm must be at rest (it holds there after t)."""
        if t >= self.end_time:
            return self
        if t <= self.start_time:
            return Trajectory.hold(self.start, self.start_time)
        if not self.at_rest(t):
            raise CoreError(f"cannot cut a trajectory at t={t:.6f} s: the arm is moving then")
        keep = self.times < t - TIME_EPS_S
        return Trajectory(np.append(self.times[keep], t), np.vstack([self.positions[keep], self.at(t)[None]]),
                          np.vstack([self.velocities[keep], np.zeros((1, self.dof))]),
                          np.vstack([self.accelerations[keep], np.zeros((1, self.dof))]))

    def since(self, t: float) -> Trajectory:
        """The part from time t on, where the arm must be at rest (it holds there before t)."""
        if t <= self.start_time:
            return self
        if t >= self.end_time:
            return Trajectory.hold(self.end, t)
        if not self.at_rest(t):
            raise CoreError(f"cannot cut a trajectory at t={t:.6f} s: the arm is moving then")
        keep = self.times > t + TIME_EPS_S
        return Trajectory(np.insert(self.times[keep], 0, t), np.vstack([self.at(t)[None], self.positions[keep]]),
                          np.vstack([np.zeros((1, self.dof)), self.velocities[keep]]),
                          np.vstack([np.zeros((1, self.dof)), self.accelerations[keep]]))

    def shifted(self, by: float) -> Trajectory:
        """The same motion `by` seconds later."""
        return Trajectory(self.times + by, self.positions, self.velocities, self.accelerations)

    def reversed(self) -> Trajectory:
        """The same path played backwards over the same span of time (velocities change
        sign, accelerations keep theirs, jerks change sign: within the same limits)."""
        t = self.start_time + self.end_time - self.times[::-1]
        return Trajectory(t, self.positions[::-1], -self.velocities[::-1], self.accelerations[::-1])

    def then(self, other: Trajectory) -> Trajectory:
        """Append `other`, which must start where and no earlier than this one ends (both are
        at rest there, so the joined motion is as smooth as its parts)."""
        if other.start_time < self.end_time - 1e-9:
            raise CoreError(f"appended trajectory starts at {other.start_time:.6f} s, before {self.end_time:.6f} s")
        if not np.allclose(other.start, self.end, atol=1e-6):
            raise CoreError("appended trajectory does not start where this one ends")
        first = 1 if other.start_time <= self.end_time + TIME_EPS_S else 0
        return Trajectory(np.concatenate([self.times, other.times[first:]]),
                          np.vstack([self.positions, other.positions[first:]]),
                          np.vstack([self.velocities, other.velocities[first:]]),
                          np.vstack([self.accelerations, other.accelerations[first:]]))

