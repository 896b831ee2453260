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
def sphere_box_candidates(C, geoms, r2, box, pair, P, h):  # pragma: no cover - compiled
    """(state, pair[k]) where the bounding sphere of geometry geoms[k] (centre C[b, geoms[k]],
    squared radius r2[k]) meets box box[k] with half extents h[k] (3,), posed by P (B, NB, 4,
    4) per state (objects) or (1, NB, 4, 4) for every state (the static boxes): every box of
    a kind in one call. A sphere farther from the box's centre than its radius plus the
    box's half diagonal is passed over before the box test (most pairs, and half the time)."""
    B, K = C.shape[0], geoms.shape[0]
    fixed = P.shape[0] == 1
    reach2 = np.empty(K)
    for k in range(K):
        reach = np.sqrt(r2[k]) + np.sqrt(h[k, 0] * h[k, 0] + h[k, 1] * h[k, 1] + h[k, 2] * h[k, 2])
        reach2[k] = (reach * (1.0 + 1e-9) + 1e-12) ** 2  # a hair wider: rounding never drops a pair
    out_b = np.empty(B * K, np.int64)
    out_p = np.empty(B * K, np.int64)
    n = 0
    for b in range(B):
        s = 0 if fixed else b
        for k in range(K):
            x, g = box[k], geoms[k]
            dx = C[b, g, 0] - P[s, x, 0, 3]
            dy = C[b, g, 1] - P[s, x, 1, 3]
            dz = C[b, g, 2] - P[s, x, 2, 3]
            if dx * dx + dy * dy + dz * dz >= reach2[k]:
                continue
            d2 = 0.0
            for j in range(3):
                e = abs(dx * P[s, x, 0, j] + dy * P[s, x, 1, j] + dz * P[s, x, 2, j]) - h[k, j]
                if e > 0.0:
                    d2 += e * e
            if d2 < r2[k]:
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


@njit(cache=True)
def box_frames(geom_ids, b_idx, obj_pose, rotation, centre, half, owner_object, index):  # pragma: no cover
    """Rotation (N, 3, 3), centre (N, 3) and half extents (N, 3) of boxes geom_ids (N,): an
    object's from its pose in state b_idx[n] (obj_pose (B, M, 4, 4)), a static one's as it
    stands (`CollisionModel.box_rotation`, `box_centre`, `box_half`)."""
    N = geom_ids.shape[0]
    R = np.empty((N, 3, 3))
    c = np.empty((N, 3))
    h = np.empty((N, 3))
    for n in range(N):
        g = geom_ids[n]
        for i in range(3):
            h[n, i] = half[g, i]
        if owner_object[g]:
            b, m = b_idx[n], index[g]
            for i in range(3):
                c[n, i] = obj_pose[b, m, i, 3]
                for j in range(3):
                    R[n, i, j] = obj_pose[b, m, i, j]
        else:
            for i in range(3):
                c[n, i] = centre[g, i]
                for j in range(3):
                    R[n, i, j] = rotation[g, i, j]
    return R, c, h


@njit(cache=True)
def moved_bound(P, radii):  # pragma: no cover - compiled
    """(C-1,) how far any geometry point moves between consecutive link-pose sets P (C, L, 4,
    4), at most: per link, its origin's shift plus `radii` (L,) times its rotation angle; the
    worst link (see `core.collision.worlds.moved`). Links from the tip down, so that the
    arccos of a link that cannot be the worst (by the bound angle <= pi sin(angle / 2)) is
    skipped."""
    C, L = P.shape[0], P.shape[1]
    out = np.empty(max(C - 1, 0))
    for c in range(C - 1):
        best = -np.inf
        for l in range(L - 1, -1, -1):
            dx = P[c + 1, l, 0, 3] - P[c, l, 0, 3]
            dy = P[c + 1, l, 1, 3] - P[c, l, 1, 3]
            dz = P[c + 1, l, 2, 3] - P[c, l, 2, 3]
            shift = np.sqrt(dx * dx + dy * dy + dz * dz)
            tr = 0.0
            for i in range(3):
                for j in range(3):
                    tr += P[c, l, i, j] * P[c + 1, l, i, j]
            cos = min(max((tr - 1.0) / 2.0, -1.0), 1.0)
            if (shift + radii[l] * np.pi * np.sqrt(max((1.0 - cos) / 2.0, 0.0))) * (1.0 + 1e-12) + 1e-15 <= best:
                continue
            best = max(best, shift + radii[l] * np.arccos(cos))
        out[c] = best
    return out


@njit(cache=True)
def spheres_meet(ca, ra, box_a, cb, rb, box_b, margin):  # pragma: no cover - compiled
    """Whether any sphere of set a (centres (A, 3), radii (A,), bounding box (2, 3): lowest
    and highest corner) comes within `margin` of any sphere of set b (the same for B)."""
    for k in range(3):
        if box_a[0, k] - margin >= box_b[1, k] or box_b[0, k] - margin >= box_a[1, k]:
            return False
    for i in range(ca.shape[0]):
        for j in range(cb.shape[0]):
            dx = ca[i, 0] - cb[j, 0]
            dy = ca[i, 1] - cb[j, 1]
            dz = ca[i, 2] - cb[j, 2]
            reach = ra[i] + rb[j] + margin
            if dx * dx + dy * dy + dz * dz < reach * reach:
                return True
    return False
