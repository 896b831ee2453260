"""Smoothing of planned trajectories (a QP per stretch, CasADi's DAQP), kept only where it stays executable.

The planner's motions are executable as planned: straight moves from rest to rest on
jerk-limited profiles, stopping at every waypoint of a tree-search or guide path. Between
consecutive anchors (start, every task event and dwell end, finish, end; the arm is at
rest at each) this solves a small QP: knots every `dt_s` with positions, velocities and
accelerations, constant jerk in between (exact integration, so acceleration is linear and
its knot values bound it), minimizing squared acceleration and jerk and the distance to
the planned path, subject to the jerk, acceleration and velocity limits (velocity at knots
and interval midpoints, then checked exactly), joint limits (at the knots, held further
inside where a cubic piece between knots would pass beyond one), rest at the fixed anchor
positions and times, and a tube around the planned path at the same instants: the planned
path is collision-free against the others at those instants, and the tube keeps the
smoothed one near it. The tube widens step by step when the QP is infeasible. A stretch the
QP cannot smooth within the limits stays as planned (still executable: there is no linear
corner anywhere), and whatever comes out is only kept if the independent verifier passes
the whole plan (`core.smooth_plan`). Time-optimal stretches (a single quickest move) are
left alone: nothing within the limits differs from them.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from core.model.budget import Deadline
from core.model.limits import JointLimits
from core.model.timing import min_duration
from core.model.trajectory import Trajectory

POSITION_TOL = 1e-9
"""How far past a joint's position limit a smoothed trajectory may go [rad] (rounding;
what the verifier allows)."""
_LIMIT_MARGIN = 0.98
"""The QP keeps to this fraction of every limit (the exact check after it allows 1.0)."""


@dataclass(frozen=True)
class SmoothingSettings:
    dt_s: float = 0.05
    """Knot spacing of the smoothed trajectory [s]."""
    tubes_rad: tuple[float, ...] = (0.05, 0.1, 0.2, 0.3)
    """Tube half-widths tried in turn [rad]."""
    limits: JointLimits | None = None
    """Override of every arm's joint limits (tests); None: each arm's `Arm.limits`."""
    deviation_weight: float = 1.0
    """Weight of the squared distance to the planned path in the objective."""
    jerk_weight: float = 1e-4
    """Weight of the squared jerk in the objective (relative to squared acceleration)."""
    slack_factor: float = 1.05
    """Stretches whose duration is within this factor of the quickest single move between
    their ends are not smoothed (nothing to gain)."""
    repair_rounds: int = 3
    """Times the tube is narrowed around detected collisions before giving up on a tube."""
    repair_tube_rad: float = 0.01
    repair_window_s: float = 0.2


def smooth_trajectory(traj: Trajectory, anchors: Sequence[float], limits: JointLimits, lower: np.ndarray,
                      upper: np.ndarray, settings: SmoothingSettings = SmoothingSettings(),
                      collides: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
                      deadline: Deadline = Deadline(), frozen: Sequence[tuple[float, float]] = ()
                      ) -> tuple[Trajectory | None, str]:
    """Smoothed copy of a planned trajectory, or (None, reason) when no stretch changed.

    Args:
        anchors: times at which the arm is at rest and must stay where and when it is.
        frozen: time spans kept exactly as planned (the tool's straight way down to a task
            pose and back: designed contacts, `core.model.contacts`); their ends should be
            anchors.
        collides: (T,) times and (T, n) positions -> (T,) bool; where the smoothed motion
            collides, the tube is narrowed around those instants and the QP solved again.
        deadline: after it no further stretch is smoothed (the rest
            stays as planned, still executable).
    """
    if len(traj.times) == 1:
        return traj, ""
    cuts = np.unique(np.clip(np.concatenate([[traj.start_time, traj.end_time], np.asarray(anchors, float)]),
                             traj.start_time, traj.end_time))
    pieces, failed, smoothed, late = [], [], 0, 0
    for ta, tb in zip(cuts[:-1], cuts[1:]):
        if tb - ta < 1e-9:
            continue
        if any(a - 1e-9 <= (ta + tb) / 2 <= b + 1e-9 for a, b in frozen):
            part = False
        elif deadline.passed():
            part, late = False, late + 1  # out of time: as planned
        else:
            part = _segment(traj, ta, tb, limits, lower, upper, settings, collides)
        if part is None:
            failed.append((ta, tb))
        elif part is not False:
            smoothed += 1
            pieces.append(part)
            continue
        inner = (traj.times > ta + 1e-9) & (traj.times < tb - 1e-9)
        t = np.concatenate([[ta], traj.times[inner], [tb]])
        pieces.append((t, traj.at(t), traj.velocity_at(t), traj.acceleration_at(t)))
    if smoothed == 0:
        return None, ("out of time before any stretch was smoothed" if late and not failed else
                      "no stretch could be smoothed within the limits" if failed
                      else "nothing to smooth (every stretch is a quickest move or a wait)")
    T, Q, V, A = [], [], [], []
    for k, (t, q, v, a) in enumerate(pieces):
        s0 = 0 if k == 0 else 1
        T.append(t[s0:])
        Q.append(q[s0:])
        V.append(v[s0:])
        A.append(a[s0:])
    why = ""
    if failed:
        why = (f"{len(failed)} of {len(pieces)} stretches kept as planned (no smooth motion within "
               f"{max(settings.tubes_rad):.2f} rad of the path, first at t={failed[0][0]:.2f}-{failed[0][1]:.2f} s)")
    if late:
        why += ("; " if why else "") + f"{late} stretches not tried: the time budget was used up"
    return Trajectory(np.concatenate(T), np.vstack(Q), np.vstack(V), np.vstack(A)), why


def _segment(traj, ta, tb, limits, lower, upper, s: SmoothingSettings, collides):
    """(t, q, v, a) knots of the smoothed stretch; False: nothing to smooth; None: failed."""
    if not (traj.at_rest(ta) and traj.at_rest(tb)):
        return None
    inner = traj.times[(traj.times > ta + 1e-9) & (traj.times < tb - 1e-9)]
    q_a, q_b = traj.at(ta), traj.at(tb)
    probe = np.linspace(ta, tb, 9)
    if np.abs(traj.at(probe) - q_a).max() < 1e-12 and np.allclose(q_a, q_b, atol=1e-12):
        return False  # a wait
    rests = [t for t in inner if traj.at_rest(t)]
    if not rests and tb - ta <= s.slack_factor * float(min_duration(q_b - q_a, limits)):
        return False  # one quickest move: nothing within the limits differs from it
    N = max(2, int(np.ceil((tb - ta) / s.dt_s)))
    tau = np.linspace(ta, tb, N + 1)
    ref = traj.at(tau)
    h = (tb - ta) / N
    for tube in s.tubes_rad:
        width = np.full(N + 1, tube)
        inset = np.zeros(ref.shape[1])  # how far inside the joint limits the knots are kept
        for _ in range(s.repair_rounds + 1):
            sol = _qp(ref, h, limits, lower + inset, upper - inset, width, s)
            if sol is None:
                break
            cand = _exact(tau, sol, ref, limits)
            if cand is None:
                break
            over = _beyond_limits(cand, lower, upper)
            if over.any():  # the cubic pieces pass beyond a limit their knots keep to
                inset = inset + 2.0 * over
                continue
            if collides is None:
                return tau, cand.positions, cand.velocities, cand.accelerations
            ts = np.linspace(ta, tb, 4 * N + 1)
            hit = collides(ts, cand.at(ts))
            if not hit.any():
                return tau, cand.positions, cand.velocities, cand.accelerations
            near = np.any(np.abs(tau[:, None] - ts[hit][None, :]) <= s.repair_window_s, axis=1)
            width = np.where(near, np.minimum(width, s.repair_tube_rad), width)
    return None


def _beyond_limits(tr: Trajectory, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """(n,) how far [rad] each joint of `tr` goes below `lower` or above `upper` anywhere
    (0 within them, up to `POSITION_TOL`)."""
    lo, hi = tr.position_range()
    over = np.maximum(lower - lo, hi - upper)
    return np.where(over > POSITION_TOL, over, 0.0)


def _exact(tau, acc, ref, limits: JointLimits) -> Trajectory | None:
    """Integrate the QP's knot accelerations (N+1, n) exactly (constant jerk in between) from
    rest at the first anchor, end exactly at rest at the second; None when the result
    misses the second anchor or breaks a limit anywhere (checked on the pieces)."""
    acc = acc.copy()
    acc[0] = acc[-1] = 0.0
    h = float(tau[1] - tau[0])
    J = np.diff(acc, axis=0) / h
    N1, n = ref.shape
    q, v, a = np.zeros((N1, n)), np.zeros((N1, n)), np.zeros((N1, n))
    q[0] = ref[0]
    for k in range(N1 - 1):
        j = J[k]
        q[k + 1] = q[k] + h * (v[k] + h * (a[k] / 2 + h * j / 6))
        v[k + 1] = v[k] + h * (a[k] + h * j / 2)
        a[k + 1] = a[k] + h * j
    if np.abs(q[-1] - ref[-1]).max() > 1e-6 or np.abs(v[-1]).max() > 1e-6:
        return None
    q[-1], v[-1], a[-1] = ref[-1], 0.0, 0.0
    try:
        tr = Trajectory(tau, q, v, a)
    except Exception:
        return None
    tol = 1 + 1e-6
    if np.any(tr.peak_speed() > limits.velocity * tol) or np.any(tr.peak_acceleration() > limits.acceleration * tol) \
            or np.any(tr.peak_jerk() > limits.jerk * tol):
        return None
    return tr


def _qp(ref, h, limits: JointLimits, lower, upper, tube, s: SmoothingSettings):
    """Knot accelerations (N+1, n) of the smoothed stretch, or None if the QP has no solution.

    The QP separates by joint (its objective is a sum over joints, every constraint is one
    joint's), and each joint's positions, velocities and accelerations are linear in its
    jerks from rest at the first anchor (`_jerk_maps`): per joint a dense QP in the N jerks,
    solved by an active-set method (DAQP through CasADi), exact where an interior-point
    solver stops at a tolerance, and quick at this size."""
    N1, n = ref.shape
    N = N1 - 1
    if N < 3:  # 3 end conditions per joint on N jerks: nothing left to choose
        return None
    m = _LIMIT_MARGIN
    Sq, Sv, Sa = _jerk_maps(N, h)
    mid = Sv[:-1] + h / 2 * Sa[:-1] + h * h / 8 * np.eye(N)  # velocity at interval midpoints
    H = 2 * (h * Sa.T @ Sa + s.jerk_weight * h * np.eye(N) + s.deviation_weight * Sq.T @ Sq)
    rows = np.vstack([Sv, mid, Sa, Sq])
    solver = _solver(N, len(rows))
    tube = np.asarray(tube, float).reshape(-1)
    out = np.zeros((N1, n))
    for j in range(n):
        q0 = ref[0, j]
        vm, am, jm = limits.velocity[j] * m, limits.acceleration[j] * m, limits.jerk[j] * m
        lo = np.concatenate([np.full(N1, -vm), np.full(N, -vm), np.full(N1, -am),
                             np.maximum(ref[:, j] - tube, lower[j]) - q0])
        hi = np.concatenate([np.full(N1, vm), np.full(N, vm), np.full(N1, am),
                             np.minimum(ref[:, j] + tube, upper[j]) - q0])
        for row, value in ((N, 0.0), (N1 + N + N, 0.0), (len(rows) - 1, ref[-1, j] - q0)):  # at rest, at the anchor
            lo[row] = hi[row] = value
        g = 2 * s.deviation_weight * Sq.T @ (q0 - ref[:, j])
        sol = solver(h=H, g=g, a=rows, lba=lo, uba=hi, lbx=-jm, ubx=jm)
        if not solver.stats()["success"]:
            return None
        out[:, j] = Sa @ np.asarray(sol["x"]).ravel()
    return out


def _jerk_maps(N: int, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N+1, N) matrices taking the N interval jerks of one joint to its knot positions
    (relative to the first), velocities and accelerations, from rest (exact integration of
    constant jerk)."""
    Sq, Sv, Sa = np.zeros((N + 1, N)), np.zeros((N + 1, N)), np.zeros((N + 1, N))
    for k in range(N):
        Sq[k + 1] = Sq[k] + h * Sv[k] + h * h / 2 * Sa[k]
        Sv[k + 1] = Sv[k] + h * Sa[k]
        Sa[k + 1] = Sa[k]
        Sq[k + 1, k] += h ** 3 / 6
        Sv[k + 1, k] += h * h / 2
        Sa[k + 1, k] += h
    return Sq, Sv, Sa


_SOLVERS: dict = {}


def _solver(n_vars: int, n_rows: int):
    """The dense QP solver for one size, made once per process."""
    key = (n_vars, n_rows)
    if key not in _SOLVERS:
        _SOLVERS[key] = ca.conic("smoothing", "daqp", {"h": ca.Sparsity.dense(n_vars, n_vars),
                                                        "a": ca.Sparsity.dense(n_rows, n_vars)},
                                 {"error_on_fail": False, "print_time": False})
    return _SOLVERS[key]
