"""A lower bound on the distance between two oriented boxes, batched: their separating axes.
Used where a cheap bound decides most pairs and only the rest need an exact distance (the
verifier's certificate; the planner's broad phase has it compiled, tested against this).
"""
from __future__ import annotations

import numpy as np

EDGE_AXIS_MIN = 1e-6
"""An edge cross product shorter than this is no axis (the edges are parallel; the face
normals cover them)."""


def box_gap(Ra, ca, ha, Rb, cb, hb) -> np.ndarray:
    """(N,) a lower bound on the distance between oriented boxes a and b (rotation (N, 3, 3),
    centre (N, 3), half extents (N, 3) each; <= 0 where they may touch): the largest gap
    between their projections onto the 15 separating axes, the six face normals and the
    nine cross products of their edges (the gap along any unit axis is at most the
    distance). With the edge axes the bound is within a fraction of a millimetre of the
    distance where a box passes over another's edge, where the face normals alone fall
    millimetres short."""
    d = (cb - ca)[:, :, None]
    At = np.swapaxes(Ra, 1, 2)
    R = At @ Rb  # R[n, i, k] = Ra_i . Rb_k
    A = np.abs(R)
    T = (At @ d)[..., 0]  # b's centre in a's frame
    along_a = np.abs(T) - ha - (A @ hb[:, :, None])[..., 0]
    along_b = np.abs(np.swapaxes(Rb, 1, 2) @ d)[..., 0] - hb - (np.swapaxes(A, 1, 2) @ ha[:, :, None])[..., 0]
    best = np.maximum(along_a.max(axis=1), along_b.max(axis=1))
    for i in range(3):
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        for k in range(3):
            k1, k2 = (k + 1) % 3, (k + 2) % 3
            length = np.sqrt(np.maximum(1.0 - R[:, i, k] ** 2, 0.0))
            p = np.abs(T[:, i2] * R[:, i1, k] - T[:, i1] * R[:, i2, k])
            r = ha[:, i1] * A[:, i2, k] + ha[:, i2] * A[:, i1, k] + hb[:, k1] * A[:, i, k2] + hb[:, k2] * A[:, i, k1]
            edge = length > EDGE_AXIS_MIN
            best = np.maximum(best, np.where(edge, (p - r) / np.where(edge, length, 1.0), -np.inf))
    return best
