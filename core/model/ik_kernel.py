"""Compiled (numba) damped least squares iterations of `inverse_kinematics.solve_target`.

Goals are solved for every task and arm up front and a lifted configuration for every guide
of a static path: thousands of iterations over a few seeds each, where numpy's per-step
call overhead cost more than the arithmetic (bin-2's `Problem.build` spent two thirds of its
time there). One compiled loop runs the same steps: forward kinematics (`fk_kernel.fk_tree`),
the pose error, the geometric Jacobian of the tool link, the damped step, its scaling to at
most `MAX_STEP_RAD` per joint, and the projection onto the joint limits.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from core.model.fk_kernel import fk_tree

MAX_STEP_RAD = 0.4
"""Largest change of any joint in one step [rad]."""
DAMPING = 1e-3
GIVE_UP_EVERY = 40
"""Every this many steps, a run in which no seed is within `GIVE_UP_M` and the best one
improved by less than a tenth since the last look stops."""
GIVE_UP_M = 0.01


@njit(cache=True)
def _rotation_log(R, out):  # pragma: no cover - compiled
    """Axis-angle vector of rotation R (3, 3) into out (3,); robust near 0 and pi (as
    `transforms.rotation_log`)."""
    cos = (R[0, 0] + R[1, 1] + R[2, 2] - 1.0) / 2.0
    cos = min(1.0, max(-1.0, cos))
    angle = np.arccos(cos)
    sin = np.sin(angle)
    if sin >= 1e-6:
        scale = angle / (2.0 * sin)
    else:
        scale = 0.5
    out[0] = (R[2, 1] - R[1, 2]) * scale
    out[1] = (R[0, 2] - R[2, 0]) * scale
    out[2] = (R[1, 0] - R[0, 1]) * scale
    if sin < 1e-6 and cos < 0.0:  # the antisymmetric part vanishes: the axis from the symmetric part
        d = np.empty(3)
        for i in range(3):
            d[i] = max((R[i, i] + 1.0) / 2.0, 0.0)
        k = 0
        for i in range(1, 3):
            if d[i] > d[k]:
                k = i
        a = np.sqrt(d)
        for j in range(3):
            if j != k:
                a[j] = np.copysign(a[j], R[k, j] + R[j, k])
        norm = np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
        for j in range(3):
            out[j] = a[j] / norm * np.pi


@njit(cache=True)
def _axis_error(z, goal, perp, out):  # pragma: no cover - compiled
    """Rotation vector turning axis z (3,) onto goal (3,) into out (3,), well defined at 180
    degrees (about `perp`, a unit vector perpendicular to goal)."""
    c0 = z[1] * goal[2] - z[2] * goal[1]
    c1 = z[2] * goal[0] - z[0] * goal[2]
    c2 = z[0] * goal[1] - z[1] * goal[0]
    s = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
    angle = np.arctan2(s, z[0] * goal[0] + z[1] * goal[1] + z[2] * goal[2])
    if s > 1e-9:
        out[0], out[1], out[2] = c0 / s * angle, c1 / s * angle, c2 / s * angle
    else:
        out[0], out[1], out[2] = perp[0] * angle, perp[1] * angle, perp[2] * angle


@njit(cache=True)
def _cholesky_solve(M, rhs, out):  # pragma: no cover - compiled
    """Solve M x = rhs for a symmetric positive definite M (6, 6), overwriting M with its
    Cholesky factor (a damped J J^T is one; LAPACK's solver costs seconds to compile)."""
    m = M.shape[0]
    for j in range(m):
        d = M[j, j]
        for k in range(j):
            d -= M[j, k] * M[j, k]
        d = np.sqrt(d)
        M[j, j] = d
        for i in range(j + 1, m):
            acc = M[i, j]
            for k in range(j):
                acc -= M[i, k] * M[j, k]
            M[i, j] = acc / d
    for i in range(m):  # L y = rhs
        acc = rhs[i]
        for k in range(i):
            acc -= M[i, k] * out[k]
        out[i] = acc / M[i, i]
    for i in range(m - 1, -1, -1):  # L^T x = y
        acc = out[i]
        for k in range(i + 1, m):
            acc -= M[k, i] * out[k]
        out[i] = acc / M[i, i]


@njit(cache=True)
def dls_solve(q, lower, upper, position, rotation, free_yaw, perp, max_iter, enough, pos_tol, ang_tol, tcp,
              chain, cols, chain_mult, revolute, chain_axes, base, parent, joint_type, source, mult, offset,
              origin_t, A, Ks, K2s, axis):  # pragma: no cover - compiled
    """Iterate the seeds q (S, n) in place towards the tool pose (position (3,), rotation
    (3, 3); only its z axis with `free_yaw`) until every seed or `enough` of them have
    converged (within pos_tol [m] and ang_tol [rad]), `max_iter` steps, or the run gives up;
    returns (S,) which seeds converged.

    Args:
        tcp: the tool link; chain, cols, chain_mult, revolute, chain_axes: its moving
            joints from the tool link up (`RobotModel._jacobian_chain`).
        base ... axis: the world pose of the root and the tree (`RobotModel._kernel_tree`).
    """
    S, n = q.shape
    L = parent.shape[0]
    P = np.empty((S, L, 4, 4))
    done = np.zeros(S, np.bool_)
    pos_err = np.empty(S)
    e = np.empty((S, 6))
    R = np.empty((3, 3))
    z = np.empty(3)
    goal = rotation[:, 2].copy()
    J = np.empty((6, n))
    JJt = np.empty((6, 6))
    x = np.empty(6)
    last_best = np.inf
    for it in range(max_iter):
        fk_tree(q, base, parent, joint_type, source, mult, offset, origin_t, A, Ks, K2s, axis, P)
        n_done = 0
        for b in range(S):
            for i in range(3):
                e[b, i] = position[i] - P[b, tcp, i, 3]
            if free_yaw:
                for i in range(3):
                    z[i] = P[b, tcp, i, 2]
                _axis_error(z, goal, perp, e[b, 3:])
            else:
                for i in range(3):  # rotation T^T: target rotation @ tcp rotation transposed
                    for j in range(3):
                        acc = 0.0
                        for k in range(3):
                            acc += rotation[i, k] * P[b, tcp, j, k]
                        R[i, j] = acc
                _rotation_log(R, e[b, 3:])
            pe = np.sqrt(e[b, 0] ** 2 + e[b, 1] ** 2 + e[b, 2] ** 2)
            ae = np.sqrt(e[b, 3] ** 2 + e[b, 4] ** 2 + e[b, 5] ** 2)
            pos_err[b] = pe
            done[b] = pe < pos_tol and ae < ang_tol
            if done[b]:
                n_done += 1
        if n_done == S or n_done >= enough:
            break
        if it % GIVE_UP_EVERY == GIVE_UP_EVERY - 1:
            best = pos_err.min()
            if n_done == 0 and best > GIVE_UP_M and best > 0.9 * last_best:
                break
            last_best = best
        for b in range(S):
            if done[b]:
                continue
            J[:, :] = 0.0
            for c in range(chain.shape[0]):
                link = chain[c]
                w0 = P[b, link, 0, 0] * chain_axes[c, 0] + P[b, link, 0, 1] * chain_axes[c, 1] \
                    + P[b, link, 0, 2] * chain_axes[c, 2]
                w1 = P[b, link, 1, 0] * chain_axes[c, 0] + P[b, link, 1, 1] * chain_axes[c, 1] \
                    + P[b, link, 1, 2] * chain_axes[c, 2]
                w2 = P[b, link, 2, 0] * chain_axes[c, 0] + P[b, link, 2, 1] * chain_axes[c, 1] \
                    + P[b, link, 2, 2] * chain_axes[c, 2]
                m, col = chain_mult[c], cols[c]
                if revolute[c]:
                    d0 = P[b, tcp, 0, 3] - P[b, link, 0, 3]
                    d1 = P[b, tcp, 1, 3] - P[b, link, 1, 3]
                    d2 = P[b, tcp, 2, 3] - P[b, link, 2, 3]
                    J[0, col] += (w1 * d2 - w2 * d1) * m
                    J[1, col] += (w2 * d0 - w0 * d2) * m
                    J[2, col] += (w0 * d1 - w1 * d0) * m
                    J[3, col] += w0 * m
                    J[4, col] += w1 * m
                    J[5, col] += w2 * m
                else:
                    J[0, col] += w0 * m
                    J[1, col] += w1 * m
                    J[2, col] += w2 * m
            for i in range(6):
                for j in range(6):
                    acc = 0.0
                    for k in range(n):
                        acc += J[i, k] * J[j, k]
                    JJt[i, j] = acc + (DAMPING if i == j else 0.0)
            _cholesky_solve(JJt, e[b], x)
            largest = 0.0
            dq = np.empty(n)
            for k in range(n):
                acc = 0.0
                for i in range(6):
                    acc += J[i, k] * x[i]
                dq[k] = acc
                largest = max(largest, abs(acc))
            scale = min(1.0, MAX_STEP_RAD / max(largest, 1e-12))
            for k in range(n):
                q[b, k] = min(upper[k], max(lower[k], q[b, k] + dq[k] * scale))
    return done
