"""Independent verification of a multi-arm plan.

Shares nothing with the planner's code beyond the URDF model, its FK and the plan's data:
the plan is sampled on a fine time grid (plus every knot and event), and the motion between
the samples is proven to keep the clearance (`core.verify.collisions`: its own shapes, FCL
scene and conservative advancement); the report says "certified" only then. It reports
every collision and every pair nearer than the clearance (which robots, links or objects,
and when), the smallest distance per pair class, every joint-position, velocity,
acceleration or jerk limit violation (robot, joint, time, value and limit), and every task
that was not done, whose pose was not reached, or that was not done at rest.

Dynamics are checked twice: exactly on the trajectories' own pieces, and by finite
differences of positions sampled every millisecond, which is what a 1 kHz controller sees
(a difference quotient of order k of a motion within its limits never exceeds the limit of
the k-th derivative, so both must agree). `verify_csv` checks an exported
`trajectories.csv` the way a controller runs it: its rows, differenced at its own rate, and
the motion between them as straight interpolation, against the same scene and tasks.

The world rules it checks are the project's: links of one arm never checked against each
other when the model disables the pair (adjacent, welded, SRDF); links welded to the table
are not checked against the static scene; a held object moves with its holder's TCP and may
touch that holder's hand and fingers; and the designed contacts of the tasks
(`core.model.contacts`) are exempt for their spans, provided the tool keeps to its approach
axis then.
"""
from __future__ import annotations

import csv
import time
from collections.abc import Sequence

import numpy as np

from core.model.errors import CoreError
from core.model.plan import Plan
from core.model.tasks import Task
from core.verify.collisions import certified_collisions
from core.verify.dynamics import (
    difference_dynamics,
    exact_dynamics,
    float_tolerance,
    plan_speeds,
    position_limits,
    row_speeds,
)
from core.verify.report import VerificationReport, Violation
from core.verify.task_checks import Positions, check_tasks

__all__ = ["DEFAULT_RESOLUTION_S", "VerificationReport", "Violation", "collisions_within", "verify", "verify_csv"]

DEFAULT_RESOLUTION_S = 0.005
DEFAULT_MAX_STEP_M = 0.005
DYNAMICS_STEP_S = 1e-3
"""Sampling step of the finite-difference dynamics check of a plan [s] (a 1 kHz controller)."""


def verify(plan: Plan, tasks: Sequence[Task], *, clearance_m: float = 0.0, resolution_s: float = DEFAULT_RESOLUTION_S,
           max_step_m: float = DEFAULT_MAX_STEP_M, position_tol_m: float = 1e-3, angle_tol_rad: float = 1e-2,
           max_per_pair: int = 1, dynamics_step_s: float = DYNAMICS_STEP_S) -> VerificationReport:
    """Check `plan` against the scene and the task list.

    Args:
        clearance_m: the distance every pair must keep [m] (links of one arm: apart), the
            designed contacts aside.
        resolution_s: time step of the sampling grid [s].
        max_step_m: where arms move fast, extra samples keep every point of every arm within
            this distance of its position at the previous sample [m].
        max_per_pair: collisions reported per pair of names (the first ones in time).
        dynamics_step_s: step of the finite-difference dynamics check [s].
    """
    clock = time.perf_counter()
    out: list[Violation] = []
    times = _sample_times(plan, plan.configurations_at, resolution_s, max_step_m,
                          [tr.times for tr in plan.trajectories])
    q = plan.configurations_at(times)
    position_limits(plan, q, times, out)
    for arm, tr in zip(plan.scene.arms, plan.trajectories):
        exact_dynamics(arm, tr, out)
    grid = np.arange(-3 * dynamics_step_s, plan.end_time + 4 * dynamics_step_s, dynamics_step_s)
    for arm, q_arm in zip(plan.scene.arms, plan.configurations_at(grid)):
        difference_dynamics(arm, grid, q_arm, dynamics_step_s, out, tolerance=float_tolerance(dynamics_step_s))
    col = certified_collisions(plan, tasks, times, plan.configurations_at, plan_speeds(plan), clearance_m,
                               max_per_pair)
    out += col.violations
    check_tasks(plan, tasks, out, position_tol_m, angle_tol_rad, plan.configurations_at, at_rest=True)
    out.sort(key=_order)
    return _report(out, times, resolution_s, clock, clearance_m, col)


def collisions_within(plan: Plan, tasks: Sequence[Task], t0: float, t1: float, *, clearance_m: float = 0.0,
                      resolution_s: float = DEFAULT_RESOLUTION_S, max_step_m: float = DEFAULT_MAX_STEP_M
                      ) -> list[Violation]:
    """`verify`'s certified collision check of `plan` over [t0, t1] alone: what comes nearer
    than `clearance_m` then (empty: the window is proven clear over continuous time). For a
    plan changed only inside a window."""
    times = _sample_times(plan, plan.configurations_at, resolution_s, max_step_m,
                          [tr.times for tr in plan.trajectories], window=(t0, t1))
    return certified_collisions(plan, tasks, times, plan.configurations_at, plan_speeds(plan), clearance_m).violations


def verify_csv(path: str, plan: Plan, tasks: Sequence[Task], *, clearance_m: float = 0.0,
               resolution_s: float = DEFAULT_RESOLUTION_S, max_step_m: float = DEFAULT_MAX_STEP_M,
               position_tol_m: float = 1e-3, angle_tol_rad: float = 1e-2, max_per_pair: int = 1) -> VerificationReport:
    """Check an exported `trajectories.csv` as a controller would run it: one row per
    sample, straight interpolation between rows. The rows, differenced at the file's own
    rate, must stay within every joint's velocity, acceleration and jerk limit (up to the
    rounding of the printed values); the interpolated motion must be collision-free with
    the objects moving as `plan` says, and reach every task pose at its time."""
    clock = time.perf_counter()
    out: list[Violation] = []
    rows = _read_csv(path, plan.scene)
    t_rows, q_rows, h, tol = rows
    if t_rows[-1] < plan.end_time - h - 1e-6:
        out.append(Violation("file", float(t_rows[-1]), f"{path}: the rows end at {t_rows[-1]:.4f} s, before the "
                             f"plan does ({plan.end_time:.4f} s)"))

    def positions(t):
        t = np.atleast_1d(np.asarray(t, float))
        return tuple(np.stack([np.interp(t, t_rows, q[:, j]) for j in range(q.shape[1])], axis=1) for q in q_rows)

    for arm, q_arm in zip(plan.scene.arms, q_rows):
        difference_dynamics(arm, t_rows, q_arm, h, out, tolerance=tol)
    times = _sample_times(plan, positions, resolution_s, max_step_m, [t_rows])
    q = positions(times)
    position_limits(plan, q, times, out)
    col = certified_collisions(plan, tasks, times, positions, row_speeds(t_rows, q_rows), clearance_m, max_per_pair)
    out += col.violations
    check_tasks(plan, tasks, out, position_tol_m, angle_tol_rad, positions, at_rest=False)
    out.sort(key=_order)
    return _report(out, times, resolution_s, clock, clearance_m, col)


def _report(out, times, resolution_s, clock, clearance_m, col) -> VerificationReport:
    return VerificationReport(tuple(out), len(times), resolution_s, time.perf_counter() - clock, clearance_m,
                              tuple(col.clearance.values()), col.certified and not out, col.intervals,
                              col.distance_queries)


def _order(v: Violation):
    return (v.kind != "collision", v.time_s if v.time_s is not None else 0.0)


def _sample_times(plan: Plan, positions: Positions, resolution_s: float, max_step_m: float, knots,
                  window: tuple[float, float] | None = None) -> np.ndarray:
    """The grid, every event and knot, refined where arms move fast; over the whole plan or
    only `window` (both its ends included)."""
    t0, t1 = window if window is not None else (0.0, plan.end_time)
    grid = np.arange(t0, t1 + resolution_s, resolution_s)
    events = np.array([t for rec in plan.tasks for _, t in rec.events] + [rec.finish_s for rec in plan.tasks])
    times = np.unique(np.concatenate([grid, events, np.array([t0, t1])] + list(knots)))
    times = times[(times >= t0) & (times <= t1 + 1e-12)]
    return _refine(plan, positions, times, max_step_m)


def _refine(plan, positions: Positions, times, max_step_m):
    """Extra samples where any arm's geometry moves more than `max_step_m` between two
    samples (measured with FK: link origin shift plus link radius times rotation angle)."""
    q = positions(times)
    step = np.zeros(len(times) - 1)
    for r, arm in enumerate(plan.scene.arms):
        radii = arm.model.link_radii.copy()
        for m, track in enumerate(plan.objects):  # a carried object moves with the TCP link
            for c in track.carries:
                if c.arm == r:
                    reach = np.linalg.norm(c.grasp_in_tcp[:3, 3]) + np.linalg.norm(plan.scene.objects[m].size) / 2
                    radii[arm.tcp_link] = max(radii[arm.tcp_link], reach)
        P = arm.fk(q[r])
        shift = np.linalg.norm(np.diff(P[:, :, :3, 3], axis=0), axis=2)
        cos = (np.einsum("tlij,tlij->tl", P[:-1, :, :3, :3], P[1:, :, :3, :3]) - 1.0) / 2.0
        step = np.maximum(step, (shift + radii * np.arccos(np.clip(cos, -1, 1))).max(axis=1))
    n = np.maximum(1, np.ceil(step / max_step_m)).astype(int)
    extra = [times[k] + (times[k + 1] - times[k]) * np.arange(1, n[k]) / n[k] for k in np.flatnonzero(n > 1)]
    return np.unique(np.concatenate([times] + extra)) if extra else times


# ---------------------------------------------------------------------- limits


def _read_csv(path: str, scene):
    """(times (T,), per arm (T, n_r) positions, step [s], finite-difference slack) of a
    trajectories.csv; a malformed file raises `CoreError` naming the file."""
    try:
        with open(path, newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            rows = [r for r in reader if r]
    except OSError as exc:
        raise CoreError(f"cannot read {path}: {exc}") from exc
    want = [f"{a.name}/{j}" for a in scene.arms for j in a.model.joint_names]
    if header is None or not header or header[0] != "time":
        raise CoreError(f"{path}: the first column must be 'time'")
    missing = [w for w in want if w not in header]
    if missing:
        raise CoreError(f"{path}: no column for {', '.join(missing[:4])}{' ...' if len(missing) > 4 else ''}")
    cols = [header.index(w) for w in want]
    if len(rows) < 2:
        raise CoreError(f"{path}: needs at least two rows")
    try:
        data = np.array([[float(r[0])] + [float(r[c]) for c in cols] for r in rows])
    except (ValueError, IndexError) as exc:
        raise CoreError(f"{path}: not a table of numbers ({exc})") from exc
    t = data[:, 0]
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.argmax(dt <= 0))
        raise CoreError(f"{path}: times must increase (row {k + 3}: {t[k + 1]} after {t[k]})")
    h = float(np.median(dt))
    if np.abs(dt - h).max() > 1e-6 + 1e-6 * h:
        k = int(np.argmax(np.abs(dt - h)))
        raise CoreError(f"{path}: rows are not evenly spaced (step {dt[k]:.6f} s at row {k + 3}, {h:.6f} s elsewhere)")
    decimals = max(len(x.split(".")[1]) if "." in x else 0 for x in (rows[0][c] for c in cols))
    tol = float_tolerance(h, 10.0 ** -decimals)
    q, c = [], 1
    for a in scene.arms:
        q.append(data[:, c:c + a.model.dof])
        c += a.model.dof
    return t, tuple(q), h, tol


# ---------------------------------------------------------------------- tasks


