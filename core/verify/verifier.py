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
from collections.abc import Callable, Sequence

import numpy as np

from core.model.errors import CoreError
from core.model.plan import Plan
from core.model.tasks import PickPlace, Stipple, Task
from core.verify.collisions import certified_collisions
from core.verify.report import VerificationReport, Violation

__all__ = ["DEFAULT_RESOLUTION_S", "VerificationReport", "Violation", "verify", "verify_csv"]

DEFAULT_RESOLUTION_S = 0.005
DEFAULT_MAX_STEP_M = 0.005
DYNAMICS_STEP_S = 1e-3
"""Sampling step of the finite-difference dynamics check of a plan [s] (a 1 kHz controller)."""
REST_SPEED_TOL = 1e-3
"""|joint velocity| [rad/s] up to which an arm counts as at rest at a task pose."""
_DERIVATIVES = ("velocity", "acceleration", "jerk")

Positions = Callable[[np.ndarray], tuple[np.ndarray, ...]]
"""times (T,) -> per arm (T, n_r) joint positions."""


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
    _position_limits(plan, q, times, out)
    for arm, tr in zip(plan.scene.arms, plan.trajectories):
        _exact_dynamics(arm, tr, out)
    grid = np.arange(-3 * dynamics_step_s, plan.end_time + 4 * dynamics_step_s, dynamics_step_s)
    for arm, q_arm in zip(plan.scene.arms, plan.configurations_at(grid)):
        _difference_dynamics(arm, grid, q_arm, dynamics_step_s, out, tolerance=_float_tolerance(dynamics_step_s))
    col = certified_collisions(plan, tasks, times, plan.configurations_at, _plan_speeds(plan), clearance_m,
                               max_per_pair)
    out += col.violations
    _tasks(plan, tasks, out, position_tol_m, angle_tol_rad, plan.configurations_at, at_rest=True)
    out.sort(key=_order)
    return _report(out, times, resolution_s, clock, clearance_m, col)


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
        _difference_dynamics(arm, t_rows, q_arm, h, out, tolerance=tol)
    times = _sample_times(plan, positions, resolution_s, max_step_m, [t_rows])
    q = positions(times)
    _position_limits(plan, q, times, out)
    col = certified_collisions(plan, tasks, times, positions, _row_speeds(t_rows, q_rows), clearance_m, max_per_pair)
    out += col.violations
    _tasks(plan, tasks, out, position_tol_m, angle_tol_rad, positions, at_rest=False)
    out.sort(key=_order)
    return _report(out, times, resolution_s, clock, clearance_m, col)


def _report(out, times, resolution_s, clock, clearance_m, col) -> VerificationReport:
    return VerificationReport(tuple(out), len(times), resolution_s, time.perf_counter() - clock, clearance_m,
                              tuple(col.clearance.values()), col.certified and not out, col.intervals,
                              col.distance_queries)


def _plan_speeds(plan: Plan):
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


def _row_speeds(t_rows: np.ndarray, q_rows):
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


def _order(v: Violation):
    return (v.kind != "collision", v.time_s if v.time_s is not None else 0.0)


def _sample_times(plan: Plan, positions: Positions, resolution_s: float, max_step_m: float, knots) -> np.ndarray:
    end = plan.end_time
    grid = np.arange(0.0, end + resolution_s, resolution_s)
    events = np.array([t for rec in plan.tasks for _, t in rec.events] + [rec.finish_s for rec in plan.tasks])
    times = np.unique(np.concatenate([grid, events, np.array([end])] + list(knots)))
    times = times[(times >= 0) & (times <= end + 1e-12)]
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
def _position_limits(plan, q, times, out):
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


def _exact_dynamics(arm, tr, out) -> None:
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


def _float_tolerance(h: float, unit: float = 1e-13) -> tuple[float, float, float]:
    """Slack of finite differences of order 1-3 at step h for values rounded to +-unit/2:
    the k-th difference sums 2^k such errors."""
    return tuple(2.0**k * unit / 2 / h**k for k in (1, 2, 3))


def _difference_dynamics(arm, times, q, h, out, *, tolerance: tuple[float, float, float], where: str = "") -> None:
    """Finite differences of positions (T, n) sampled every h seconds against the limits:
    velocity from first, acceleration from second, jerk from third differences."""
    limits = _limit_arrays(arm)
    d = np.asarray(q, float)
    for k, (kind, lim, tol) in enumerate(zip(_DERIVATIVES, limits, tolerance), start=1):
        d = np.diff(d, axis=0)
        if len(d) == 0:
            return
        _report_excess(arm, kind, d / h**k, times[k:], lim, lim * 1e-6 + tol, out, where)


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
    tol = _float_tolerance(h, 10.0 ** -decimals)
    q, c = [], 1
    for a in scene.arms:
        q.append(data[:, c:c + a.model.dof])
        c += a.model.dof
    return t, tuple(q), h, tol


# ---------------------------------------------------------------------- tasks
def _tasks(plan, tasks, out, pos_tol, ang_tol, positions: Positions, at_rest: bool):
    scene = plan.scene
    by_name = {t.name: t for t in tasks}
    done: dict[str, int] = {}
    for rec in plan.tasks:
        done[rec.task] = done.get(rec.task, 0) + 1
        task = by_name.get(rec.task)
        if task is None:
            out.append(Violation("task", rec.finish_s, f"the plan does a task '{rec.task}' that is not in the problem"))
            continue
        r = scene.arm_index(rec.robot)
        arm = scene.arms[r]
        kinds = [k for k, _ in rec.events]
        want = ["touch"] if isinstance(task, Stipple) else ["pick", "place"]
        who = (rec.robot,)
        if kinds != want:
            out.append(Violation("task", rec.finish_s, f"{task.name}: events {kinds}, expected {want}", who))
            continue
        alts = task.targets()
        ev_t = np.array([t for _, t in rec.events])
        tcp = arm.tcp_pose(positions(ev_t)[r])
        if not any(all(_pose_ok(T, tgt, pos_tol, ang_tol) for T, tgt in zip(tcp, alt)) for alt in alts):
            out.append(Violation("task", rec.events[0][1], f"{task.name}: {rec.robot}'s tool does not reach the task "
                                 f"pose(s) within {pos_tol * 1000:.1f} mm / {np.degrees(ang_tol):.1f} deg", who))
        else:
            _held(arm, r, task, rec, positions, tcp, pos_tol, out, at_rest)
        if rec.finish_s < rec.events[-1][1] - 1e-9:
            out.append(Violation("task", rec.finish_s, f"{task.name}: finishes before its last event", who))
        if isinstance(task, PickPlace):
            _object_ok(plan, task, rec, r, out, pos_tol, positions)
    for t in tasks:
        if done.get(t.name, 0) == 0:
            out.append(Violation("task", None, f"{t.name} is not done by any robot"))
        elif done[t.name] > 1:
            out.append(Violation("task", None, f"{t.name} is done {done[t.name]} times"))


def _held(arm, r, task, rec, positions, tcp, pos_tol, out, at_rest: bool) -> None:
    """The tool stays at each task pose for the task's dwell, and (`at_rest`) arrives there
    at rest: a pen moving over the paper draws a line, not a dot, and a gripper closes on a
    still object. Every lower bound of the search relies on this."""
    for (kind, t_e), T in zip(rec.events, tcp):
        ts = t_e + np.linspace(0.0, float(task.dwell_s), max(2, int(task.dwell_s / 0.005) + 1))
        drift = np.linalg.norm(arm.tcp_pose(positions(ts)[r])[:, :3, 3] - T[:3, 3], axis=1).max()
        if drift > pos_tol:
            out.append(Violation("task", t_e, f"{task.name}: {rec.robot}'s tool leaves the {kind} pose during the "
                                 f"{task.dwell_s:g} s dwell ({drift * 1000:.1f} mm)", (rec.robot,)))
        if at_rest:
            d = 1e-4
            v = (positions(np.array([t_e + d]))[r] - positions(np.array([t_e - d]))[r])[0] / (2 * d)
            if np.abs(v).max() > REST_SPEED_TOL:
                out.append(Violation("task", t_e, f"{task.name}: {rec.robot} is not at rest at the {kind} pose "
                                     f"(joint speed {np.abs(v).max():.3g} rad/s)", (rec.robot,)))


def _pose_ok(T, target, pos_tol, ang_tol) -> bool:
    if np.linalg.norm(T[:3, 3] - target.position) > pos_tol:
        return False
    if target.free_yaw:
        c = float(np.clip(T[:3, 2] @ target.rotation[:, 2], -1, 1))
        return np.arccos(c) <= ang_tol
    R = target.rotation.T @ T[:3, :3]
    c = float(np.clip((np.trace(R) - 1) / 2, -1, 1))
    return np.arccos(c) <= ang_tol


def _object_ok(plan, task, rec, r, out, pos_tol, positions: Positions):
    m = plan.scene.object_index(task.object)
    track = plan.objects[m]
    t_place = next((t for k, t in rec.events if k == "place"), rec.finish_s)
    carries = [c for c in track.carries if c.arm == r and t_place - 1e-6 <= c.t_place <= rec.finish_s + 1e-6]
    if len(carries) != 1:
        out.append(
            Violation("object", rec.finish_s, f"{task.name}: {task.object} is not carried by {rec.robot}", (rec.robot,))
        )
        return
    c = carries[0]
    arm = plan.scene.arms[r]
    before = track.resting_pose_at(c.t_pick - 1e-9)
    grasped = arm.tcp_pose(positions(np.array([c.t_pick]))[r][0]) @ c.grasp_in_tcp
    released = arm.tcp_pose(positions(np.array([c.t_place]))[r][0]) @ c.grasp_in_tcp
    if np.linalg.norm(grasped[:3, 3] - before[:3, 3]) > pos_tol:
        out.append(Violation("object", c.t_pick, f"{task.object} jumps when {rec.robot} grasps it", (rec.robot,)))
    if np.linalg.norm(released[:3, 3] - c.place_pose[:3, 3]) > pos_tol:
        out.append(Violation("object", c.t_place, f"{task.object} jumps when {rec.robot} releases it", (rec.robot,)))
    if np.linalg.norm(c.place_pose[:3, 3] - task.goal[:3, 3]) > pos_tol:
        out.append(
            Violation(
                "object",
                c.t_place,
                f"{task.object} ends {np.linalg.norm(c.place_pose[:3, 3] - task.goal[:3, 3]) * 1000:.1f} "
                f"mm from its goal",
            )
        )
