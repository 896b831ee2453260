"""The whole broad phase of a batch in one compiled loop: for every state, every pair of a
flat table goes through the tests of `core.collision.sphere_levels` in turn (bounding
spheres, who holds what, the geometries' own spheres, box gaps) and only the pairs none of
them clears come out, with those that inner spheres prove in contact.

The levels run one after another over the whole batch in numpy and a few compiled loops;
between them, each level's candidates are gathered, filtered and re-indexed in Python,
which for the batches the planner checks (tens of states) costs more than the arithmetic.
Here a pair leaves the loop at the first test that clears it. The tests and their
floating-point expressions are those of `core.collision.kernels`, so the same pairs come
out, in the order `CollisionChecker._run` takes them.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from core.model.separation import box_distance_above, box_gap_one

ARM_ARM, ARM_STATIC, ARM_OBJECT, OBJECT_STATIC, OBJECT_OBJECT = 0, 1, 2, 3, 4
"""Row classes of the flat table (`model.PAIR_CLASSES`, in that order)."""

GAP_TOL_M = 1e-6
"""Added to the margin a box gap must reach to clear a pair: the pairs it clears are those
FCL's distance (less its tolerance, `checker.FCL_TOL_M`) would clear too."""


@njit(cache=True)
def fused_candidates(LP, obj_pose, holder, focus, geom_arm, geom_link, geom_origin, bound_centre, robot_box,
                     geom_touch, sphere_arm, sphere_link, sphere_centre, sphere_radius, sphere_inner, box_rotation,
                     box_centre, box_half, owner_object, geom_index, bounds, ga, gb, pad, thr, reach2, starts, counts,
                     sphere_a, sphere_b):  # pragma: no cover - compiled
    """(state, row, certain) of every candidate of B states that the sphere levels and box
    gaps do not clear, state by state, rows in table order.

    Args:
        LP: (R, B, L, 4, 4) link poses per arm (padded to the most links).
        obj_pose, holder: (B, M, 4, 4) object poses and (B, M) holding arm (-1: resting);
            (1, 1, ...) placeholders when the scene has no objects (never read then).
        focus: the arm whose pairs alone are asked for (as `_active_at`), -1 for none.
        geom_* .. geom_index: the `CollisionModel` arrays of the same names.
        bounds: (6,) the rows of each class are bounds[k] .. bounds[k + 1] (classes in the
            order of `model.PAIR_CLASSES`).
        ga, gb, pad: (P,) per row its geometries and the margin the pair must keep (0 for
            links of one arm).
        thr: (P,) the squared first-level threshold: bounding spheres of an arm pair nearer,
            or a bounding sphere nearer a box; reach2: (P,) for a sphere against a box, the
            squared distance between the centres beyond which they cannot meet.
        starts, counts, sphere_a, sphere_b: each row's sphere pairs (sphere against sphere
            for arm pairs, sphere against box gb for the boxes).
    """
    B, P, G, S = LP.shape[1], ga.shape[0], bound_centre.shape[0], sphere_centre.shape[0]
    cap = max(64, 4 * B) + P
    out_b = np.empty(cap, np.int64)
    out_r = np.empty(cap, np.int64)
    out_c = np.empty(cap, np.bool_)
    n = 0
    C = np.empty((G, 3))
    W = np.empty((S, 3))
    Ra = np.empty((3, 3))
    Rb = np.empty((3, 3))
    ca = np.empty(3)
    cb = np.empty(3)
    ha = np.empty(3)
    hb = np.empty(3)
    R = np.empty((3, 3))
    A = np.empty((3, 3))
    T = np.empty(3)
    pt_a = np.empty(3)
    pt_b = np.empty(3)
    for b in range(B):
        if n + P > cap:  # room for every row of this state
            cap = 2 * cap + P
            out_b = _grown(out_b, cap)
            out_r = _grown(out_r, cap)
            out_c = _grown(out_c, cap)
        for g in range(G):
            r, lk = geom_arm[g], geom_link[g]
            x, y, z = bound_centre[g, 0], bound_centre[g, 1], bound_centre[g, 2]
            for i in range(3):
                C[g, i] = LP[r, b, lk, i, 0] * x + LP[r, b, lk, i, 1] * y + LP[r, b, lk, i, 2] * z + LP[r, b, lk, i, 3]
        done = False  # this state's sphere centres are in W
        for row in range(bounds[ARM_ARM], bounds[ARM_ARM + 1]):
            a, o = ga[row], gb[row]
            dx = C[a, 0] - C[o, 0]
            dy = C[a, 1] - C[o, 1]
            dz = C[a, 2] - C[o, 2]
            if dx * dx + dy * dy + dz * dz >= thr[row]:
                continue
            if not done:
                _sphere_centres(LP, b, sphere_arm, sphere_link, sphere_centre, W)
                done = True
            keep = False
            sure = False
            for off in range(starts[row], starts[row] + counts[row]):
                sa, sb = sphere_a[off], sphere_b[off]
                dx = W[sa, 0] - W[sb, 0]
                dy = W[sa, 1] - W[sb, 1]
                dz = W[sa, 2] - W[sb, 2]
                d2 = dx * dx + dy * dy + dz * dz
                rr = sphere_radius[sa] + sphere_radius[sb] + pad[row]
                if d2 < rr * rr:
                    keep = True
                ia, ib = sphere_inner[sa], sphere_inner[sb]
                if ia > 0 and ib > 0 and d2 < (ia + ib + pad[row]) ** 2:
                    sure = True
            if keep:
                out_b[n], out_r[n], out_c[n] = b, row, sure
                n += 1
        for row in range(bounds[ARM_STATIC], bounds[ARM_OBJECT + 1]):
            a, o = ga[row], gb[row]
            static = row < bounds[ARM_OBJECT]
            m = geom_index[o]
            if static:
                dx = C[a, 0] - box_centre[o, 0]
                dy = C[a, 1] - box_centre[o, 1]
                dz = C[a, 2] - box_centre[o, 2]
            else:
                arm = geom_arm[a]
                h = holder[b, m]
                if h == arm and geom_touch[a]:
                    continue  # the grip is a designed contact
                if focus >= 0 and arm != focus and h != focus:
                    continue
                dx = C[a, 0] - obj_pose[b, m, 0, 3]
                dy = C[a, 1] - obj_pose[b, m, 1, 3]
                dz = C[a, 2] - obj_pose[b, m, 2, 3]
            if dx * dx + dy * dy + dz * dz >= reach2[row]:
                continue
            d2 = 0.0
            for j in range(3):
                if static:
                    e = abs(dx * box_rotation[o, 0, j] + dy * box_rotation[o, 1, j] + dz * box_rotation[o, 2, j])
                else:
                    e = abs(dx * obj_pose[b, m, 0, j] + dy * obj_pose[b, m, 1, j] + dz * obj_pose[b, m, 2, j])
                e -= box_half[o, j]
                if e > 0.0:
                    d2 += e * e
            if d2 >= thr[row]:
                continue
            for i in range(3):  # the box's frame, for the levels below
                cb[i] = box_centre[o, i] if static else obj_pose[b, m, i, 3]
                hb[i] = box_half[o, i]
                for j in range(3):
                    Rb[i, j] = box_rotation[o, i, j] if static else obj_pose[b, m, i, j]
            if not done:
                _sphere_centres(LP, b, sphere_arm, sphere_link, sphere_centre, W)
                done = True
            keep = False
            sure = False
            for off in range(starts[row], starts[row] + counts[row]):
                sa = sphere_a[off]
                d2 = 0.0
                for j in range(3):
                    local = Rb[0, j] * (W[sa, 0] - cb[0]) + Rb[1, j] * (W[sa, 1] - cb[1]) \
                        + Rb[2, j] * (W[sa, 2] - cb[2])
                    e = abs(local) - hb[j]
                    if e > 0.0:
                        d2 += e * e
                rr = sphere_radius[sa] + pad[row]
                if d2 < rr * rr:
                    keep = True
                ri = sphere_inner[sa]
                if ri > 0 and d2 < (ri + pad[row]) ** 2:
                    sure = True
            if keep and not sure and robot_box[a]:  # a box-shaped link: the two boxes' gap
                r, lk = geom_arm[a], geom_link[a]
                for i in range(3):
                    for j in range(3):
                        acc = 0.0
                        for mm in range(4):
                            acc += LP[r, b, lk, i, mm] * geom_origin[a, mm, j]
                        Ra[i, j] = acc
                    acc = 0.0
                    for mm in range(4):
                        acc += LP[r, b, lk, i, mm] * geom_origin[a, mm, 3]
                    ca[i] = acc
                    ha[i] = box_half[a, i]
                keep = box_gap_one(Ra, ca, ha, Rb, cb, hb, R, A, T) < pad[row] + GAP_TOL_M
                # two points, one in each box, nearer than the margin: too near for sure, no FCL
                sure = keep and box_distance_above(Ra, ca, ha, Rb, cb, hb, pt_a, pt_b) < pad[row]
            if keep:
                out_b[n], out_r[n], out_c[n] = b, row, sure
                n += 1
        for k in (OBJECT_STATIC, OBJECT_OBJECT):
            for row in range(bounds[k], bounds[k + 1]):
                a, o = ga[row], gb[row]
                ha_ = holder[b, geom_index[a]]
                hb_ = holder[b, geom_index[o]] if k == OBJECT_OBJECT else -1
                if focus >= 0:
                    active = ha_ == focus or hb_ == focus
                else:
                    active = ha_ >= 0 or hb_ >= 0
                if not active:
                    continue
                _object_frame(obj_pose, b, geom_index[a], box_half, a, Ra, ca, ha)
                if k == OBJECT_OBJECT:
                    _object_frame(obj_pose, b, geom_index[o], box_half, o, Rb, cb, hb)
                else:
                    _static_frame(box_rotation, box_centre, box_half, o, Rb, cb, hb)
                if box_gap_one(Ra, ca, ha, Rb, cb, hb, R, A, T) < pad[row] + GAP_TOL_M:
                    out_b[n], out_r[n] = b, row
                    out_c[n] = box_distance_above(Ra, ca, ha, Rb, cb, hb, pt_a, pt_b) < pad[row]
                    n += 1
    return out_b[:n], out_r[:n], out_c[:n]


@njit(cache=True)
def _sphere_centres(LP, b, sphere_arm, sphere_link, sphere_centre, W):  # pragma: no cover - compiled
    """W (S, 3): world centres of every covering sphere in state b (as `points_on_links`)."""
    for s in range(sphere_centre.shape[0]):
        r, lk = sphere_arm[s], sphere_link[s]
        x, y, z = sphere_centre[s, 0], sphere_centre[s, 1], sphere_centre[s, 2]
        for i in range(3):
            W[s, i] = LP[r, b, lk, i, 0] * x + LP[r, b, lk, i, 1] * y + LP[r, b, lk, i, 2] * z + LP[r, b, lk, i, 3]


@njit(cache=True)
def _object_frame(obj_pose, b, m, half, g, R, c, h):  # pragma: no cover - compiled
    """R, c, h: rotation, centre and half extents of object m (geometry g) in state b."""
    for i in range(3):
        c[i] = obj_pose[b, m, i, 3]
        h[i] = half[g, i]
        for j in range(3):
            R[i, j] = obj_pose[b, m, i, j]


@njit(cache=True)
def _static_frame(rotation, centre, half, g, R, c, h):  # pragma: no cover - compiled
    """R, c, h: rotation, centre and half extents of static box g."""
    for i in range(3):
        c[i] = centre[g, i]
        h[i] = half[g, i]
        for j in range(3):
            R[i, j] = rotation[g, i, j]


@njit(cache=True)
def _grown(x, cap):  # pragma: no cover - compiled
    y = np.empty(cap, x.dtype)
    y[: x.shape[0]] = x
    return y
