"""Compiled (numba) loops of the broad phase's first level: only the candidate pairs, not
dense (B, G, G) arrays, and no `nonzero` over them. Same tests as the numpy expressions they
replace, in the same (state, pair) order; they only decide which pairs go on to the exact
levels, so the verdicts do not depend on them."""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def sphere_pair_candidates(C, pa, pb, thr):  # pragma: no cover - compiled
    """(state, pair) where bounding spheres pa[p], pb[p] of C (B, G, 3) are closer than
    sqrt(thr[p]): the squared centre distance below thr."""
    B, P = C.shape[0], pa.shape[0]
    out_b = np.empty(B * P, np.int64)
    out_p = np.empty(B * P, np.int64)
    n = 0
    for b in range(B):
        for p in range(P):
            i, j = pa[p], pb[p]
            dx = C[b, i, 0] - C[b, j, 0]
            dy = C[b, i, 1] - C[b, j, 1]
            dz = C[b, i, 2] - C[b, j, 2]
            if dx * dx + dy * dy + dz * dz < thr[p]:
                out_b[n] = b
                out_p[n] = p
                n += 1
    return out_b[:n], out_p[:n]


@njit(cache=True)
def _point_box_d2(C, b, g, R, c, h):  # pragma: no cover - compiled
    """Squared distance from point C[b, g] to the box with rotation R (3, 3), centre c (3,)
    and half extents h (3,)."""
    d2 = 0.0
    for j in range(3):
        local = (C[b, g, 0] - c[0]) * R[0, j] + (C[b, g, 1] - c[1]) * R[1, j] + (C[b, g, 2] - c[2]) * R[2, j]
        e = abs(local) - h[j]
        if e > 0.0:
            d2 += e * e
    return d2


@njit(cache=True)
def sphere_box_candidates(C, geoms, r2, box, pair, P, h):  # pragma: no cover - compiled
    """(state, pair[k]) where the bounding sphere of geometry geoms[k] (centre C[b, geoms[k]],
    squared radius r2[k]) meets box box[k] with half extents h[k] (3,), posed by P (B, NB, 4,
    4) per state (objects) or (1, NB, 4, 4) for every state (the static boxes): every box of
    a kind in one call."""
    B, K = C.shape[0], geoms.shape[0]
    fixed = P.shape[0] == 1
    out_b = np.empty(B * K, np.int64)
    out_p = np.empty(B * K, np.int64)
    n = 0
    for b in range(B):
        s = 0 if fixed else b
        for k in range(K):
            x = box[k]
            if _point_box_d2(C, b, geoms[k], P[s, x, :3, :3], P[s, x, :3, 3], h[k]) < r2[k]:
                out_b[n] = b
                out_p[n] = pair[k]
                n += 1
    return out_b[:n], out_p[:n]


@njit(cache=True)
def points_on_links(P, states, links, local, cols, out):  # pragma: no cover - compiled
    """World positions of points fixed to one arm's links: out[s, cols[k]] = P[states[s],
    links[k]] applied to local[k], for P (B, L, 4, 4) link poses, local (K, 3)."""
    for s in range(states.shape[0]):
        b = states[s]
        for k in range(links.shape[0]):
            lk, c = links[k], cols[k]
            x, y, z = local[k, 0], local[k, 1], local[k, 2]
            for i in range(3):
                out[s, c, i] = P[b, lk, i, 0] * x + P[b, lk, i, 1] * y + P[b, lk, i, 2] * z + P[b, lk, i, 3]
