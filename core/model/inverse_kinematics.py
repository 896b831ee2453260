"""Damped least squares inverse kinematics of one tool pose, from many seeds at once.

The one local solver of the project: the planning layer turns tasks into goals with it, and
the motion layer lifts a configuration straight up with it (the guides of static paths,
`core.motion.static_paths`). Each step is projected onto the joint limits.
"""
from __future__ import annotations

import numpy as np

from core.model.ik_kernel import DAMPING, GIVE_UP_EVERY, GIVE_UP_M, MAX_STEP_RAD, dls_solve
from core.model.scene import Arm
from core.model.tasks import ToolTarget
from core.model.transforms import cross, rotation_log

POSITION_TOL_M = 1e-4
ANGLE_TOL_RAD = 1e-3


def solve_target(arm: Arm, target: ToolTarget, seeds: np.ndarray, *, max_iter: int = 200,
                 enough: int = 12) -> np.ndarray:
    """Run DLS IK from every seed, stopping once `enough` seeds have converged; compiled
    (`core.model.ik_kernel`; `_solve_target_numpy` is the same steps in numpy).

    Args:
        seeds: (S, n) start configurations.
    Returns:
        (k, n) converged solutions within joint limits (k may be 0).
    """
    model = arm.model
    q = np.ascontiguousarray(model.clip(np.array(seeds, dtype=float)).reshape(-1, model.dof))
    if not len(q):
        return q
    z_goal = np.ascontiguousarray(target.rotation[:, 2], dtype=float)
    chain, cols, mult, revolute, axes = model._jacobian_chain(arm.tcp_link)
    done = dls_solve(q, np.asarray(model.lower, float), np.asarray(model.upper, float),
                     np.ascontiguousarray(target.position, dtype=float),
                     np.ascontiguousarray(target.rotation, dtype=float), bool(target.free_yaw),
                     _perpendicular(z_goal), int(max_iter), int(enough), POSITION_TOL_M, ANGLE_TOL_RAD,
                     int(arm.tcp_link), chain, cols, mult, revolute, np.ascontiguousarray(axes),
                     np.asarray(arm.base, dtype=float), *model._kernel_tree)
    return q[done]


def _solve_target_numpy(arm: Arm, target: ToolTarget, seeds: np.ndarray, *, max_iter: int = 200,
                        enough: int = 12) -> np.ndarray:
    model = arm.model
    q = model.clip(np.array(seeds, dtype=float))
    z_goal = target.rotation[:, 2]
    done = np.zeros(len(q), dtype=bool)
    last_best = np.inf
    for it in range(max_iter):
        P = arm.fk(q)
        T = P[:, arm.tcp_link]
        e = np.empty((len(q), 6))
        e[:, :3] = target.position - T[:, :3, 3]
        if target.free_yaw:
            e[:, 3:] = _axis_error(T[:, :3, 2], z_goal)
        else:
            e[:, 3:] = rotation_log(target.rotation @ np.swapaxes(T[:, :3, :3], 1, 2))
        pos_err = np.linalg.norm(e[:, :3], axis=1)
        ang_err = np.linalg.norm(e[:, 3:], axis=1)
        done = (pos_err < POSITION_TOL_M) & (ang_err < ANGLE_TOL_RAD)
        if done.all() or done.sum() >= enough:
            break
        if it % GIVE_UP_EVERY == GIVE_UP_EVERY - 1:
            # no seed has come within 1 cm and the best one stopped improving: give up early
            best = float(pos_err.min())
            if not done.any() and best > GIVE_UP_M and best > 0.9 * last_best:
                break
            last_best = best
        J = model.jacobian(P, arm.tcp_link)
        JJt = J @ np.swapaxes(J, 1, 2) + DAMPING * np.eye(6)
        dq = np.einsum("bji,bj->bi", J, np.linalg.solve(JJt, e[..., None])[..., 0])
        scale = np.minimum(1.0, MAX_STEP_RAD / np.maximum(np.abs(dq).max(axis=1), 1e-12))
        dq *= scale[:, None]
        dq[done] = 0.0
        q = model.clip(q + dq)
    return q[done]


def _axis_error(z: np.ndarray, z_goal: np.ndarray) -> np.ndarray:
    """Rotation vector (B, 3) turning axes z (B, 3) onto z_goal (3,), well-defined at 180 deg."""
    c = cross(z, z_goal)
    s = np.linalg.norm(c, axis=1)
    cos = z @ z_goal
    angle = np.arctan2(s, cos)
    axis = np.where(s[:, None] > 1e-9, c / np.maximum(s, 1e-12)[:, None], _perpendicular(z_goal))
    return axis * angle[:, None]


def _perpendicular(v: np.ndarray) -> np.ndarray:
    a = np.array([1.0, 0.0, 0.0]) if abs(v[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    p = cross(v, a)
    return p / np.linalg.norm(p)
