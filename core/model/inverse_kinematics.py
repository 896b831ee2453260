"""Damped least squares inverse kinematics of one tool pose, from many seeds at once.

The one local solver of the project: the planning layer turns tasks into goals with it, and
the motion layer lifts a configuration straight up with it (the guides of static paths,
`core.motion.static_paths`). Each step is projected onto the joint limits.
"""
from __future__ import annotations

import numpy as np

from core.model.scene import Arm
from core.model.tasks import ToolTarget
from core.model.transforms import cross, rotation_log

POSITION_TOL_M = 1e-4
ANGLE_TOL_RAD = 1e-3


def solve_target(arm: Arm, target: ToolTarget, seeds: np.ndarray, *, max_iter: int = 200,
                 enough: int = 12) -> np.ndarray:
    """Run DLS IK from every seed, stopping once `enough` seeds have converged.

    Args:
        seeds: (S, n) start configurations.
    Returns:
        (k, n) converged solutions within joint limits (k may be 0).
    """
    model = arm.model
    q = model.clip(np.array(seeds, dtype=float))
    z_goal = target.rotation[:, 2]
    damping = 1e-3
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
        if it % 40 == 39:
            # no seed has come within 1 cm and the best one stopped improving: give up early
            best = float(pos_err.min())
            if not done.any() and best > 0.01 and best > 0.9 * last_best:
                break
            last_best = best
        J = model.jacobian(P, arm.tcp_link)
        JJt = J @ np.swapaxes(J, 1, 2) + damping * np.eye(6)
        dq = np.einsum("bji,bj->bi", J, np.linalg.solve(JJt, e[..., None])[..., 0])
        scale = np.minimum(1.0, 0.4 / np.maximum(np.abs(dq).max(axis=1), 1e-12))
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
