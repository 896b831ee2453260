"""A lower bound on the distance between two oriented boxes: their separating axes, batched
in numpy (`box_gap`) and compiled (`box_gaps`, `box_gap_one`, the same arithmetic in the same
order). Used where a cheap bound decides most pairs and only the rest need an exact distance:
the planner's broad phase and the verifier's certificate.
"""
from __future__ import annotations

import numpy as np
from numba import njit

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


@njit(cache=True)
def box_gaps(Ra, ca, ha, Rb, cb, hb):  # pragma: no cover - compiled
    """(N,) the largest gap between the projections of oriented boxes a and b onto the 15
    separating axes (six face normals, nine edge cross products),
    in the order `box_gap` computes them (compiled)."""
    N = Ra.shape[0]
    out = np.empty(N)
    R = np.empty((3, 3))
    A = np.empty((3, 3))
    T = np.empty(3)
    for n in range(N):
        out[n] = box_gap_one(Ra[n], ca[n], ha[n], Rb[n], cb[n], hb[n], R, A, T)
    return out


@njit(cache=True)
def box_gap_one(Ra, ca, ha, Rb, cb, hb, R, A, T):  # pragma: no cover - compiled
    """`box_gaps` of one pair of boxes (rotation (3, 3), centre (3,), half extents (3,) each);
    R, A (3, 3) and T (3,) are scratch."""
    for i in range(3):
        t = 0.0
        for j in range(3):
            t += Ra[j, i] * (cb[j] - ca[j])
        T[i] = t
        for k in range(3):
            s = 0.0
            for j in range(3):
                s += Ra[j, i] * Rb[j, k]
            R[i, k] = s
            A[i, k] = abs(s)
    best = -np.inf
    for i in range(3):  # a's face normals
        r = 0.0
        for k in range(3):
            r += A[i, k] * hb[k]
        best = max(best, abs(T[i]) - ha[i] - r)
    for k in range(3):  # b's face normals
        p = 0.0
        for j in range(3):
            p += Rb[j, k] * (cb[j] - ca[j])
        r = 0.0
        for i in range(3):
            r += A[i, k] * ha[i]
        best = max(best, abs(p) - hb[k] - r)
    for i in range(3):  # a's edge i crossed with b's edge k
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        for k in range(3):
            length = np.sqrt(max(1.0 - R[i, k] * R[i, k], 0.0))
            if length <= EDGE_AXIS_MIN:  # parallel edges: the face normals cover them
                continue
            k1, k2 = (k + 1) % 3, (k + 2) % 3
            p = abs(T[i2] * R[i1, k] - T[i1] * R[i2, k])
            r = ha[i1] * A[i2, k] + ha[i2] * A[i1, k] + hb[k1] * A[i, k2] + hb[k2] * A[i, k1]
            best = max(best, (p - r) / length)
    return best


ROUNDS = 6
"""`box_distance_above`: projections back and forth (each brings the points nearer)."""


@njit(cache=True)
def box_distance_above(Ra, ca, ha, Rb, cb, hb, x, y):  # pragma: no cover - compiled
    """An upper bound on the distance between oriented boxes a and b (rotation (3, 3), centre
    (3,), half extents (3,) each): the distance of two points, one in each box, found by
    projecting a's centre onto b and back onto a, `ROUNDS` times, and once more onto b (0
    where a point of one lies in the other). x, y (3,) are scratch."""
    for i in range(3):
        x[i] = ca[i]
    for _ in range(ROUNDS):
        _closest_in_box(Rb, cb, hb, x, y)
        _closest_in_box(Ra, ca, ha, y, x)
    _closest_in_box(Rb, cb, hb, x, y)
    d2 = 0.0
    for i in range(3):
        d2 += (x[i] - y[i]) ** 2
    return np.sqrt(d2)


@njit(cache=True)
def _closest_in_box(R, c, h, p, out):  # pragma: no cover - compiled
    """out (3,): the point of the box (R, c, h) nearest p (3,)."""
    for i in range(3):
        out[i] = c[i]
    for j in range(3):
        s = R[0, j] * (p[0] - c[0]) + R[1, j] * (p[1] - c[1]) + R[2, j] * (p[2] - c[2])
        s = min(max(s, -h[j]), h[j])
        for i in range(3):
            out[i] += R[i, j] * s
