"""Timing of joint motions under velocity, acceleration and jerk limits.

Every motion the planner writes is a chain of straight joint-space moves, each from rest to
rest. A move by dq follows q(t) = q_a + dq * s(t) with a scalar path parameter s going from 0
to 1, so its geometry is exactly the straight segment the collision checks sample, and the
joint limits become limits of s: V = min_j v_j / |dq_j| (likewise A and J). The quickest such
s is the classic jerk-limited "double S" (seven phases of constant jerk +J, 0, -J, 0, -J, 0,
+J, some possibly empty; closed form). A move given more time than that minimum is the same
profile uniformly slowed down, which scales velocity, acceleration and jerk by powers of the
ratio below 1: feasible for any duration at least the minimum. The result is piecewise cubic
with constant jerk per phase, sampled exactly everywhere (`rest_to_rest`).

Two durations per move: `min_duration` (the straight synchronized move above, what the
planner produces) and `joint_min_duration` (every joint on its own time-optimal profile, the
quickest any motion between two rest states can possibly be: the lower bounds use it). On
the Panda's limits the first is 0-1.3% longer on average over random moves (at most 10%).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.model.errors import CoreError
from core.model.limits import JointLimits
from core.model.timing_kernel import min_durations
from core.model.trajectory import Trajectory

_TINY = 1e-12
DURATION_TOL_S = 1e-9
"""A move may be this much quicker than its minimum duration (rounding of knot times)."""


# ---------------------------------------------------------------------- one dimension
def unit_phases(V: np.ndarray, A: np.ndarray, J: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Time-optimal rest-to-rest motion over a unit distance with velocity, acceleration and
    jerk limits V, A, J (...,): jerk-phase length Tj, acceleration-phase length Ta (jerk
    phases included) and cruise length Tv [s]; the motion takes 2 Ta + Tv."""
    V, A, J = np.broadcast_arrays(*(np.asarray(x, float) for x in (V, A, J)))
    a_first = V * J >= A * A  # the acceleration limit is reached before the velocity limit
    tj = np.where(a_first, A / J, np.sqrt(V / J))
    ta = np.where(a_first, tj + V / A, 2.0 * tj)
    tv = 1.0 / V - ta
    slow = tv < 0  # the velocity limit is never reached
    tj2 = A / J
    ta2 = (tj2 + np.sqrt(tj2 * tj2 + 4.0 / A)) / 2.0
    no_a = ta2 < 2.0 * tj2  # nor the acceleration limit
    tj3 = np.cbrt(1.0 / (2.0 * J))
    tj = np.where(slow, np.where(no_a, tj3, tj2), tj)
    ta = np.where(slow, np.where(no_a, 2.0 * tj3, ta2), ta)
    tv = np.where(slow, 0.0, tv)
    return tj, ta, tv


def _ratios(dq: np.ndarray, limits: JointLimits):
    d = np.abs(np.asarray(dq, float))
    with np.errstate(divide="ignore"):
        inv = np.where(d > _TINY, 1.0 / np.maximum(d, _TINY), np.inf)
    return limits.velocity * inv, limits.acceleration * inv, limits.jerk * inv


def path_limits(dq: np.ndarray, limits: JointLimits) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(...,) velocity, acceleration and jerk limits of the path parameter of straight moves
    by dq (..., n); inf for a move that does not move."""
    v, a, j = _ratios(dq, limits)
    return v.min(axis=-1), a.min(axis=-1), j.min(axis=-1)


def _duration(V, A, J) -> np.ndarray:
    moving = np.isfinite(V)
    one = np.ones_like(V)
    tj, ta, tv = unit_phases(np.where(moving, V, one), np.where(moving, A, one), np.where(moving, J, one))
    return np.where(moving, 2.0 * ta + tv, 0.0)


def min_duration(dq: np.ndarray, limits: JointLimits) -> np.ndarray:
    """(...,) shortest duration [s] of straight rest-to-rest moves by dq (..., n): the unit
    move of `unit_phases` under the path parameter's limits (`path_limits`), compiled
    (`core.model.timing_kernel`)."""
    d = np.asarray(dq, float)
    flat = np.ascontiguousarray(d.reshape(-1, d.shape[-1]))
    out = min_durations(flat, limits.velocity, limits.acceleration, limits.jerk, _TINY)
    return out.reshape(d.shape[:-1])


def joint_min_duration(dq: np.ndarray, limits: JointLimits) -> np.ndarray:
    """(...,) shortest duration [s] of *any* motion between two rest states dq (..., n) apart:
    each joint on its own time-optimal profile, the slowest one decides. No plan within the
    limits can be quicker, which makes this the lower bounds' timing."""
    v, a, j = _ratios(dq, limits)
    return _duration(v, a, j).max(axis=-1)


def segment_durations(path: np.ndarray, limits: JointLimits) -> np.ndarray:
    """(K-1,) shortest durations of the moves between consecutive waypoints of a path (K, n),
    stopping at each waypoint."""
    path = np.asarray(path, float)
    return min_duration(np.diff(path, axis=0), limits)


def path_times(path: np.ndarray, limits: JointLimits, t0: float = 0.0) -> np.ndarray:
    """(K,) quickest waypoint times for following `path` (K, n) from rest at t0."""
    return t0 + np.concatenate([[0.0], np.cumsum(segment_durations(path, limits))])


# ---------------------------------------------------------------------- profiles of many moves
@dataclass(frozen=True)
class Profiles:
    """Path parameter s(u) of E moves in normalized time u in [0, 1] (u = elapsed / duration).

    Each move's s is its time-optimal double-S profile uniformly stretched to the duration it
    is given; s(0) = 0, s(1) = 1, rest at both ends."""

    bounds: np.ndarray
    """(E, 8) phase boundaries in u."""
    state: np.ndarray
    """(E, 8, 3) s, ds/du, d2s/du2 at the boundaries."""
    jerk: np.ndarray
    """(E, 7) d3s/du3 on each phase."""

    @property
    def peak_slope(self) -> np.ndarray:
        """(E,) largest ds/du (at most 2)."""
        return self.state[:, :, 1].max(axis=1)

    def evaluate(self, edge: np.ndarray, u: np.ndarray, order: int = 0) -> np.ndarray:
        """s (order 0) or its order-th derivative in u at the pairs (edge[k], u[k])."""
        edge = np.asarray(edge, np.int64)
        u = np.clip(np.asarray(u, float), 0.0, 1.0)
        b = self.bounds[edge]
        k = np.clip((u[:, None] >= b[:, 1:7]).sum(axis=1), 0, 6)
        x = u - b[np.arange(len(u)), k]
        st = self.state[edge, k]
        jk = self.jerk[edge, k]
        s0, v0, a0 = st[:, 0], st[:, 1], st[:, 2]
        if order == 0:
            return s0 + x * (v0 + x * (a0 / 2.0 + x * jk / 6.0))
        if order == 1:
            return v0 + x * (a0 + x * jk / 2.0)
        if order == 2:
            return a0 + x * jk
        return jk


def profiles(dq: np.ndarray, durations: np.ndarray, limits: JointLimits, *, strict: bool = True):
    """Profiles of straight rest-to-rest moves by dq (E, n), each lasting durations (E,) [s].

    Returns:
        strict: the `Profiles`; otherwise (`Profiles`, (E,) bool feasible), where a move
        given less than its minimum duration is infeasible (and gets its quickest profile).
    Raises:
        CoreError (strict) if a move is given less than its minimum duration.
    """
    dq = np.atleast_2d(np.asarray(dq, float))
    dt = np.atleast_1d(np.asarray(durations, float))
    V, A, J = path_limits(dq, limits)
    moving = np.isfinite(V)
    one = np.ones_like(V)
    V, A, J = np.where(moving, V, one), np.where(moving, A, one), np.where(moving, J, one)
    tj, ta, tv = unit_phases(V, A, J)
    T = 2.0 * ta + tv
    short = moving & (dt < T - DURATION_TOL_S)
    if strict and np.any(short):
        k = int(np.argmax(short))
        raise CoreError(f"a move needs {T[k]:.6f} s under the joint limits but was given {dt[k]:.6f} s")
    # phase lengths of the optimal profile, in units of its own duration T
    lengths = np.stack([tj, ta - 2 * tj, tj, tv, tj, ta - 2 * tj, tj], axis=1) / T[:, None]
    lengths = np.maximum(lengths, 0.0)
    jn = J * T**3  # jerk in normalized time
    jerk = jn[:, None] * np.array([1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0])[None, :]
    bounds = np.concatenate([np.zeros((len(dq), 1)), np.cumsum(lengths, axis=1)], axis=1)
    bounds[:, -1] = 1.0
    state = np.zeros((len(dq), 8, 3))
    for k in range(7):
        h, j = lengths[:, k], jerk[:, k]
        s0, v0, a0 = state[:, k, 0], state[:, k, 1], state[:, k, 2]
        state[:, k + 1, 0] = s0 + h * (v0 + h * (a0 / 2.0 + h * j / 6.0))
        state[:, k + 1, 1] = v0 + h * (a0 + h * j / 2.0)
        state[:, k + 1, 2] = a0 + h * j
    state[:, -1] = (1.0, 0.0, 0.0)
    prof = Profiles(bounds, state, jerk)
    return prof if strict else (prof, ~short)


# ---------------------------------------------------------------------- trajectories
def rest_to_rest(times: np.ndarray, waypoints: np.ndarray, limits: JointLimits) -> Trajectory:
    """The trajectory that stops at every waypoint (K, n) at its time (K,) and moves
    straight between them, each move on its (stretched) double-S profile.

    Raises:
        CoreError if times do not increase or a move is given less than its minimum duration.
    """
    t = np.atleast_1d(np.asarray(times, float))
    q = np.atleast_2d(np.asarray(waypoints, float))
    if len(t) != len(q) or len(t) == 0:
        raise CoreError(f"rest_to_rest needs K times and (K, n) waypoints, got {t.shape} and {q.shape}")
    if len(t) == 1:
        return Trajectory.hold(q[0], float(t[0]))
    dt = np.diff(t)
    if np.any(dt <= 0):
        raise CoreError("waypoint times must be strictly increasing")
    dq = np.diff(q, axis=0)
    prof = profiles(dq, dt, limits)
    E, n = dq.shape
    # knots: the phase boundaries of every move (the last one of a move is the next one's first)
    T = t[:-1, None] + prof.bounds * dt[:, None]  # (E, 8)
    Q = q[:-1, None, :] + prof.state[:, :, 0, None] * dq[:, None, :]
    Vel = prof.state[:, :, 1, None] * (dq / dt[:, None])[:, None, :]
    Acc = prof.state[:, :, 2, None] * (dq / dt[:, None] ** 2)[:, None, :]
    Q[:, -1] = q[1:]
    keep = np.ones((E, 8), bool)
    keep[:, 1:] = np.diff(T, axis=1) > 1e-12  # empty phases
    keep[:, -1] = True
    keep[1:, 0] = False  # shared with the previous move's last knot
    still = np.all(np.abs(dq) <= _TINY, axis=1)
    keep[still, 1:-1] = False
    return Trajectory(T[keep], Q[keep], Vel[keep], Acc[keep])


def follow(path: np.ndarray, limits: JointLimits, t0: float = 0.0) -> Trajectory:
    """`path` (K, n) as quickly as the limits allow, stopping at each waypoint, from t0."""
    path = np.atleast_2d(np.asarray(path, float))
    keep = np.concatenate([[True], np.any(np.abs(np.diff(path, axis=0)) > _TINY, axis=1)])
    path = path[keep]
    if len(path) == 1:
        return Trajectory.hold(path[0], t0)
    return rest_to_rest(path_times(path, limits, t0), path, limits)
