"""The verifier's dynamics checks, its own code: every joint's position limits at the sampled
instants, velocity, acceleration and jerk exactly on a trajectory's pieces and by finite
differences of sampled positions (as a controller at that rate sees them), and bounds on
each joint's speed over an interval for the certified collision check."""
from __future__ import annotations

import numpy as np

from core.model.plan import Plan
from core.verify.report import Violation

_DERIVATIVES = ("velocity", "acceleration", "jerk")


def plan_speeds(plan: Plan):
    """(t0 (I,), t1 (I,)) -> per arm (I, n) the largest |joint velocity| inside each
    interval, from the trajectories' own pieces (the velocity is a quadratic per piece: its
    ends and its vertex); an interval across knots gets the trajectory's largest speed."""
    def speeds(t0, t1):
        return tuple(_piece_speeds(tr, np.asarray(t0, float), np.asarray(t1, float)) for tr in plan.trajectories)
    return speeds


def _piece_speeds(tr, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
    n = tr.positions.shape[1]
    if len(tr.times) < 2:
        return np.zeros((len(t0), n))
    times, v, a = tr.times, tr.velocities, tr.accelerations
    jerk = (a[1:] - a[:-1]) / np.diff(times)[:, None]
    k0 = np.clip(np.searchsorted(times, t0, side="right") - 1, 0, len(times) - 2)
    k1 = np.clip(np.searchsorted(times, t1, side="left") - 1, 0, len(times) - 2)

    def vel(k, x):
        return v[k] + x * (a[k] + x * jerk[k] / 2)

    x0 = np.clip(t0 - times[k0], 0.0, np.diff(times)[k0])[:, None]
    x1 = np.clip(t1 - times[k0], 0.0, np.diff(times)[k0])[:, None]
    out = np.maximum(np.abs(vel(k0, x0)), np.abs(vel(k0, x1)))
    with np.errstate(divide="ignore", invalid="ignore"):
        xv = np.where(jerk[k0] != 0, -a[k0] / jerk[k0], -1.0)
    inside = (xv > x0) & (xv < x1)
    out = np.where(inside, np.maximum(out, np.abs(vel(k0, np.where(inside, xv, 0.0)))), out)
    whole = np.maximum(np.abs(v[:-1]), np.abs(v[1:]))
    with np.errstate(divide="ignore", invalid="ignore"):
        xm = np.where(jerk != 0, -a[:-1] / jerk, -1.0)
    h = np.diff(times)[:, None]
    mid = (xm > 0) & (xm < h)
    whole = np.where(mid, np.maximum(whole, np.abs(v[:-1] + xm * (a[:-1] + xm * jerk / 2))), whole)
    peak = whole.max(axis=0)
    out = np.where((k1 != k0)[:, None], peak[None, :], out)
    outside = (t1 <= times[0]) | (t0 >= times[-1])
    out[outside] = 0.0
    return out


def row_speeds(t_rows: np.ndarray, q_rows):
    """(t0, t1) -> per arm (I, n) |joint velocity| of the straight interpolation between the
    CSV rows, the largest over the rows an interval spans (0 after the last row)."""
    slopes = [np.vstack([np.abs(np.diff(q, axis=0)) / np.diff(t_rows)[:, None], np.zeros((1, q.shape[1]))])
              for q in q_rows]

    def speeds(t0, t1):
        k0 = np.clip(np.searchsorted(t_rows, t0, side="right") - 1, 0, len(t_rows) - 1)
        k1 = np.clip(np.searchsorted(t_rows, t1, side="left") - 1, 0, len(t_rows) - 1)
        out = []
        for s in slopes:
            v = s[k0].copy()
            for k in np.flatnonzero(k1 > k0):
                v[k] = s[k0[k]:k1[k] + 1].max(axis=0)
            out.append(v)
        return tuple(out)
    return speeds


def position_limits(plan, q, times, out):
    for r, arm in enumerate(plan.scene.arms):
        m = arm.model
        lo_bad = q[r] < m.lower - 1e-9
        hi_bad = q[r] > m.upper + 1e-9
        for j in range(m.dof):
            bad = lo_bad[:, j] | hi_bad[:, j]
            if bad.any():
                k = int(np.argmax(bad))
                out.append(Violation("joint-limit", float(times[k]),
                                     f"{arm.name}/{m.joint_names[j]} at {q[r][k, j]:.4f} outside "
                                     f"[{m.lower[j]:.4f}, {m.upper[j]:.4f}]", (arm.name,)))


def _limit_arrays(arm) -> tuple[np.ndarray, ...]:
    lim = arm.limits
    return lim.velocity, lim.acceleration, lim.jerk


def _report_excess(arm, kind: str, values: np.ndarray, times: np.ndarray, limit: np.ndarray, slack: np.ndarray,
                   out, where: str = "") -> None:
    """One violation per joint whose |values| (T, n) exceed limit + slack (n,)."""
    bad = np.abs(values) > limit + slack
    unit = {"velocity": "rad/s", "acceleration": "rad/s^2", "jerk": "rad/s^3"}[kind]
    for j in np.flatnonzero(bad.any(axis=0)):
        k = int(np.argmax(np.abs(values[:, j]) * bad[:, j]))
        out.append(Violation(f"{kind}-limit", float(times[k]),
                             f"{where}{arm.name}/{arm.model.joint_names[j]} {kind} {abs(values[k, j]):.4g} {unit}, "
                             f"limit {limit[j]:.4g} {unit} ({abs(values[k, j]) / limit[j]:.2f}x)", (arm.name,)))


def exact_dynamics(arm, tr, out) -> None:
    """Peaks on the trajectory's own pieces: velocity inside every interval, acceleration
    at the knots (linear in between), jerk per interval."""
    if len(tr.times) < 2:
        return
    v_lim, a_lim, j_lim = _limit_arrays(arm)
    t_int = tr.times[:-1]
    rel = 1e-6
    _report_excess(arm, "velocity", tr.interval_speeds(), t_int, v_lim, v_lim * rel + 1e-9, out)
    _report_excess(arm, "acceleration", tr.accelerations, tr.times, a_lim, a_lim * rel + 1e-9, out)
    _report_excess(arm, "jerk", tr.jerks, t_int, j_lim, j_lim * rel + 1e-6, out)


def float_tolerance(h: float, unit: float = 1e-13) -> tuple[float, float, float]:
    """Slack of finite differences of order 1-3 at step h for values rounded to +-unit/2:
    the k-th difference sums 2^k such errors."""
    return tuple(2.0**k * unit / 2 / h**k for k in (1, 2, 3))


def difference_dynamics(arm, times, q, h, out, *, tolerance: tuple[float, float, float], where: str = "") -> None:
    """Finite differences of positions (T, n) sampled every h seconds against the limits:
    velocity from first, acceleration from second, jerk from third differences."""
    limits = _limit_arrays(arm)
    d = np.asarray(q, float)
    for k, (kind, lim, tol) in enumerate(zip(_DERIVATIVES, limits, tolerance), start=1):
        d = np.diff(d, axis=0)
        if len(d) == 0:
            return
        _report_excess(arm, kind, d / h**k, times[k:], lim, lim * 1e-6 + tol, out, where)
