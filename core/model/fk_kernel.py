"""Compiled (numba) forward kinematics over a flattened kinematic tree.

The planner's motion checks ask for the link poses of a handful of configurations at a time
(one RRT edge, two polish edges), thousands of times per path; numpy's per-link operations
then cost more in call overhead than in arithmetic. One compiled loop over configurations
and links does the products (parent rotation times the joint's local rotation in Rodrigues
form, A + sin(v) A K + (1 - cos(v)) A K^2) without that overhead.
"""
from __future__ import annotations

import numpy as np
from numba import njit

FIXED, REVOLUTE, PRISMATIC = 0, 1, 2
"""Joint type codes of `RobotModel.joint_type`."""


@njit(cache=True)
def fk_tree(q, base, parent, joint_type, source, mult, offset, origin_t, A, Ks, K2s, axis, out):  # pragma: no cover
    """Fill out (B, L, 4, 4) with the poses of L links for B configurations q (B, n).

    Args:
        base: (4, 4) pose of link 0.
        parent, joint_type, source: (L,) int arrays of the tree (links in topological order).
        mult, offset: (L,) joint value = q[source] * mult + offset.
        origin_t: (L, 3) joint origin translations; A, Ks, K2s: (L, 3, 3) origin rotation A,
            A K and A K^2 (K the skew matrix of the joint axis); axis: (L, 3).
    """
    B, L = q.shape[0], parent.shape[0]
    M = np.empty((3, 3))
    for b in range(B):
        for r in range(4):
            for c in range(4):
                out[b, 0, r, c] = base[r, c]
        for i in range(1, L):
            p = parent[i]
            for r in range(3):
                acc = out[b, p, r, 3]
                for k in range(3):
                    acc += out[b, p, r, k] * origin_t[i, k]
                out[b, i, r, 3] = acc
            jt = joint_type[i]
            if jt == REVOLUTE:
                v = q[b, source[i]] * mult[i] + offset[i]
                s, c1 = np.sin(v), 1.0 - np.cos(v)
                for r in range(3):
                    for c in range(3):
                        M[r, c] = A[i, r, c] + s * Ks[i, r, c] + c1 * K2s[i, r, c]
            else:
                for r in range(3):
                    for c in range(3):
                        M[r, c] = A[i, r, c]
            for r in range(3):
                for c in range(3):
                    acc = 0.0
                    for k in range(3):
                        acc += out[b, p, r, k] * M[k, c]
                    out[b, i, r, c] = acc
            if jt == PRISMATIC:  # slide along the axis
                v = q[b, source[i]] * mult[i] + offset[i]
                for r in range(3):
                    acc = 0.0
                    for k in range(3):
                        acc += out[b, i, r, k] * axis[i, k]
                    out[b, i, r, 3] += acc * v
            out[b, i, 3, 0] = 0.0
            out[b, i, 3, 1] = 0.0
            out[b, i, 3, 2] = 0.0
            out[b, i, 3, 3] = 1.0
