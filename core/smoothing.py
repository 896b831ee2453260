"""Acceleration-minimizing smoothing of planned trajectories (CasADi + Ipopt).

The planner's paths are piecewise linear: full speed at once, corners with infinite
acceleration. Between consecutive anchors (start, every task event and finish, end) this
solves a small QP: knots every `dt_s`, piecewise-constant acceleration (so knot velocities
bound the velocity everywhere), minimize the squared accelerations subject to velocity and
acceleration limits, joint limits, the fixed anchor positions and times (at rest there),
and a tube around the planned path at the same instants - the planned path is
collision-free against the others at those instants, and the tube keeps the smoothed one
near it. The tube widens step by step when the QP is infeasible. Whatever comes out is
only kept if the independent verifier passes the whole plan (see `smooth_plan`).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable, Sequence

import casadi as ca
import numpy as np

from .collision import CollisionChecker
from .plan import Plan
from .space_time import PlanWorld
from .tasks import Task
from .trajectory import Trajectory
from .verify import DEFAULT_RESOLUTION_S, verify

@dataclass(frozen=True)
class SmoothingSettings:
    dt_s: float = 0.05
    """Knot spacing of the smoothed trajectory [s]."""
    tubes_rad: tuple[float, ...] = (0.05, 0.1, 0.2, 0.3)
    """Tube half-widths tried in turn [rad]."""
    acceleration_limits: np.ndarray | None = None
    """(n,) [rad/s^2]; None: each arm's `Arm.acceleration_limits`."""
    deviation_weight: float = 1.0
    """Weight of the squared distance to the planned path in the objective."""
    repair_rounds: int = 3
    """Times the tube is narrowed around detected collisions before giving up on a tube."""
    repair_tube_rad: float = 0.01
    repair_window_s: float = 0.2


@dataclass(frozen=True)
class SmoothingReport:
    smoothed: tuple[str, ...]
    """Robots whose smoothed trajectory is in the returned plan."""
    kept: tuple[tuple[str, str], ...]
    """(robot, why) for robots that keep the shortcut (piecewise-linear) trajectory."""
    partial: tuple[tuple[str, str], ...] = ()
    """(robot, what) for smoothed robots with some stretches still as planned."""

    def message(self) -> str:
        lines = [f"smoothed: {', '.join(self.smoothed) or 'none'}"]
        lines += [f"  {r}: {why}" for r, why in self.partial]
        lines += [f"kept as planned: {r} ({why})" for r, why in self.kept]
        return "\n".join(lines)


def smooth_trajectory(traj: Trajectory, anchors: Sequence[float], v_max: np.ndarray, a_max: np.ndarray,
                      lower: np.ndarray, upper: np.ndarray, settings: SmoothingSettings = SmoothingSettings(),
                      collides: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
                      ) -> tuple[Trajectory | None, str]:
    """Smoothed copy of a linear trajectory, or (None, reason).

    Args:
        collides: (T,) times and (T, n) positions -> (T,) bool; where the smoothed motion
            collides, the tube is narrowed around those instants and the QP solved again.
    """
    if len(traj.times) == 1:
        return traj, ""
    cuts = np.unique(np.clip(np.concatenate([[traj.start_time, traj.end_time], np.asarray(anchors, float)]),
                             traj.start_time, traj.end_time))
    T, Q, V, LIN = [], [], [], []
    failed = []
    for ta, tb in zip(cuts[:-1], cuts[1:]):
        if tb - ta < 1e-9:
            continue
        part = _segment(traj, ta, tb, v_max, a_max, lower, upper, settings, collides)
        if part is None:  # keep the planned (linear) motion on this stretch
            failed.append((ta, tb))
            inner = traj.times[(traj.times > ta + 1e-9) & (traj.times < tb - 1e-9)]
            t = np.concatenate([[ta], inner, [tb]])
            part = (t, traj.at(t), np.zeros((len(t), traj.dof)))
            lin = np.ones(len(t) - 1, bool)
        else:
            lin = np.zeros(len(part[0]) - 1, bool)
        t, q, v = part
        start = 0 if not T else 1
        T.append(t[start:])
        Q.append(q[start:])
        V.append(v[start:])
        LIN.append(lin)
    if len(failed) == len(LIN):
        return None, "no stretch could be smoothed under the acceleration limits"
    why = ""
    if failed:
        why = (f"{len(failed)} of {len(LIN)} stretches kept as planned (no smooth motion within "
               f"{max(settings.tubes_rad):.2f} rad of the path, first at t={failed[0][0]:.2f}-{failed[0][1]:.2f} s)")
    return Trajectory(np.concatenate(T), np.vstack(Q), np.vstack(V), np.concatenate(LIN)), why


def _segment(traj, ta, tb, v_max, a_max, lower, upper, s: SmoothingSettings, collides):
    N = max(2, int(np.ceil((tb - ta) / s.dt_s)))
    tau = np.linspace(ta, tb, N + 1)
    ref = traj.at(tau)
    n = ref.shape[1]
    if np.allclose(ref, ref[0], atol=1e-12):
        return np.array([ta, tb]), ref[[0, -1]], np.zeros((2, n))
    dt = (tb - ta) / N
    for tube in s.tubes_rad:
        width = np.full(N + 1, tube)
        for _ in range(s.repair_rounds + 1):
            sol = _qp(ref, dt, v_max, a_max, lower, upper, width, s.deviation_weight)
            if sol is None:
                break
            q, v = sol
            if collides is None:
                return tau, q, v
            cand = Trajectory(tau, q, v)
            ts = np.linspace(ta, tb, 4 * N + 1)
            hit = collides(ts, cand.at(ts))
            if not hit.any():
                return tau, q, v
            near = np.any(np.abs(tau[:, None] - ts[hit][None, :]) <= s.repair_window_s, axis=1)
            width = np.where(near, np.minimum(width, s.repair_tube_rad), width)
    return None


def _qp(ref, dt, v_max, a_max, lower, upper, tube, w):
    N1, n = ref.shape
    opti = ca.Opti()
    Q = opti.variable(N1, n)
    V = opti.variable(N1, n)
    A = (V[1:, :] - V[:-1, :]) / dt
    opti.minimize(ca.sumsqr(A) * dt + w * ca.sumsqr(Q - ref))
    opti.subject_to(Q[1:, :] == Q[:-1, :] + dt * (V[1:, :] + V[:-1, :]) / 2)
    vm = np.tile(v_max, (N1, 1))
    am = np.tile(a_max, (N1 - 1, 1))
    opti.subject_to(opti.bounded(-vm, V, vm))
    opti.subject_to(opti.bounded(-am, A, am))
    tube = np.asarray(tube, float).reshape(-1, 1)
    opti.subject_to(opti.bounded(np.maximum(ref - tube, lower), Q, np.minimum(ref + tube, upper)))
    opti.subject_to(Q[0, :] == ref[0:1, :])
    opti.subject_to(Q[-1, :] == ref[-1:, :])
    opti.subject_to(V[0, :] == 0)
    opti.subject_to(V[-1, :] == 0)
    opti.set_initial(Q, ref)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "max_iter": 300})
    try:
        sol = opti.solve()
    except RuntimeError:
        return None
    q = np.asarray(sol.value(Q)).reshape(N1, n)
    v = np.asarray(sol.value(V)).reshape(N1, n)
    # exact limits and exactly consistent knots (the solver meets both to ~1e-8)
    v = np.clip(v, -v_max, v_max)
    for k in range(N1 - 1):
        q[k + 1] = q[k] + dt * (v[k] + v[k + 1]) / 2
    return q, v


def smooth_plan(plan: Plan, tasks: Sequence[Task], settings: SmoothingSettings = SmoothingSettings(), *,
                checker: CollisionChecker | None = None,
                resolution_s: float = DEFAULT_RESOLUTION_S) -> tuple[Plan, SmoothingReport]:
    """Smooth every arm's trajectory, one arm at a time against the others as they are by
    then; keep a smoothed one only if the whole plan still passes the independent verifier
    (robots named in a violation go back to their shortcut trajectories, one at a time).

    Args:
        checker: the planner's collision checker for the same scene; with it, the tube is
            narrowed where a smoothed arm would touch something (far fewer rejections).
    """
    scene = plan.scene
    trajs = list(plan.trajectories)
    kept: list[tuple[str, str]] = []
    partial: list[tuple[str, str]] = []
    for r, arm in enumerate(scene.arms):
        name = arm.name
        anchors = [t for rec in plan.tasks if rec.robot == name for t in [rec.start_s, rec.finish_s]
                   + [e for _, e in rec.events]]
        anchors += [t for rec in plan.tasks if rec.robot == name for _, e in rec.events
                    for t in [e + _dwell(tasks, rec.task)]]
        for track in plan.objects:
            anchors += [t for c in track.carries if c.arm == r for t in (c.t_pick, c.t_place)]
        a_max = arm.acceleration_limits if settings.acceleration_limits is None else settings.acceleration_limits
        collides = None
        if checker is not None:
            world = PlanWorld(checker, replace(plan, trajectories=tuple(trajs)), r, resolution_m=0.004)
            collides = _collides(world, plan, r)
        sm, why = smooth_trajectory(plan.trajectories[r], anchors, arm.velocity_limits, np.asarray(a_max, float),
                                    arm.model.lower, arm.model.upper, settings, collides)
        if sm is None:
            kept.append((name, why))
        else:
            trajs[r] = sm
            if why:
                partial.append((name, why))
    candidate = replace(plan, trajectories=tuple(trajs))
    while True:
        rep = verify(candidate, tasks, resolution_s=resolution_s)
        if rep.ok:
            break
        blamed = [r for r, a in enumerate(scene.arms) if candidate.trajectories[r] is not plan.trajectories[r]
                  and any(a.name + ":" in v.what or a.name + "/" in v.what or a.name + "'" in v.what
                          for v in rep.violations)]
        if not blamed:
            blamed = [r for r in range(len(scene.arms)) if candidate.trajectories[r] is not plan.trajectories[r]]
        if not blamed:
            break
        r = blamed[0]
        trajs[r] = plan.trajectories[r]
        kept.append((scene.arms[r].name, f"smoothed trajectory failed verification: {rep.violations[0]}"))
        candidate = replace(plan, trajectories=tuple(trajs))
    smoothed = tuple(a.name for r, a in enumerate(scene.arms) if trajs[r] is not plan.trajectories[r])
    partial = [p for p in partial if p[0] in smoothed]
    return candidate, SmoothingReport(smoothed, tuple(kept), tuple(partial))


def _collides(world: PlanWorld, plan: Plan, r: int):
    """Collision flags of arm r's candidate positions at given times, carried objects included."""
    carries = [(m, c) for m, tr in enumerate(plan.objects) for c in tr.carries if c.arm == r]

    def check(t: np.ndarray, q: np.ndarray) -> np.ndarray:
        hit = np.zeros(len(t), bool)
        held = np.full(len(t), -1)
        for k, (m, c) in enumerate(carries):
            held[(t >= c.t_pick) & (t < c.t_place)] = k
        for k in np.unique(held):
            sel = held == k
            w = world if k < 0 else PlanWorld(world.checker, world.plan, r, carry=(carries[k][0], carries[k][1].grasp_in_tcp),
                                              resolution_m=world.resolution_m)
            idx = np.flatnonzero(sel)
            # consecutive samples as short straight motions, so nothing between them is skipped
            free = w.states_free(q[idx], t[idx])
            if len(idx) > 1:
                free[1:] &= w.motions_free(q[idx[:-1]], t[idx[:-1]], q[idx[1:]], t[idx[1:]])
            hit[idx] = ~free
        return hit

    return check


def _dwell(tasks, name) -> float:
    for t in tasks:
        if t.name == name:
            return float(t.dwell_s)
    return 0.0


def peak_acceleration(traj: Trajectory, dt_s: float = 1e-3) -> np.ndarray:
    """(n,) largest |joint acceleration| [rad/s^2], from velocities on a `dt_s` grid (a
    linear trajectory's velocity jumps show up as jump / dt_s)."""
    if len(traj.times) < 2:
        return np.zeros(traj.dof)
    t = np.arange(traj.start_time - dt_s, traj.end_time + 2 * dt_s, dt_s)
    return (np.abs(np.diff(traj.velocity_at(t), axis=0)) / dt_s).max(axis=0)
