"""Lower bounds on the distances of every candidate pair of shapes at many instants at once.

Two grades. `cheap`: bounding spheres about the shapes' origins, or a sphere against a box,
for every pair at every instant (one compiled loop over them all). `tighter` (compiled too), for
the (instant, pair) entries where the cheap bound comes near enough to matter: the larger of
that, the gap between the containing capsules' segments less their radii, and the
separating-axis gap of the containing boxes (`core.model.separation.box_gap_one`); where the
bounding spheres of two long links overlap, their capsules are often centimetres apart.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from core.model.separation import box_gap_one
from core.verify.shapes import Shape, segment_distance


class PairBounds:
    """The bounds of pairs (i, j) of `shapes`, arrays per pair built once."""

    def __init__(self, shapes: list[Shape], pairs: list[tuple[int, int]]):
        self.I = np.array([i for i, _ in pairs], np.int64).reshape(-1)
        self.J = np.array([j for _, j in pairs], np.int64).reshape(-1)
        a, b = [shapes[i] for i in self.I], [shapes[j] for j in self.J]
        ha = np.array([s.half is not None for s in a], bool)
        hb = np.array([s.half is not None for s in b], bool)
        # a sphere against a box where exactly one is a box: `sphere` is the other's index
        self.sphere_box = ha != hb
        self.sphere = np.where(hb, self.I, self.J)
        self.box = np.where(hb, self.J, self.I)
        radius = np.array([s.radius for s in shapes])
        self.r_sphere = radius[self.sphere]
        half = np.array([s.half if s.half is not None else np.zeros(3) for s in shapes]).reshape(-1, 3)
        self.half_box = half[self.box]
        self.r_sum = radius[self.I] + radius[self.J]
        self.capsules = np.array([s.capsule is not None and t.capsule is not None for s, t in zip(a, b)], bool)
        cap = [(s.capsule if s.capsule is not None else (np.zeros(3), np.zeros(3), 0.0)) for s in shapes]
        self.cap0 = np.array([c[0] for c in cap]).reshape(-1, 3)
        self.cap1 = np.array([c[1] for c in cap]).reshape(-1, 3)
        self.cap_r = np.array([c[2] for c in cap])
        self.boxes = np.array([s.box is not None and t.box is not None for s, t in zip(a, b)], bool)
        box = [(s.box if s.box is not None else (np.eye(4), np.zeros(3))) for s in shapes]
        self.box_pose = np.array([x[0] for x in box]).reshape(-1, 4, 4)
        self.box_half = np.array([x[1] for x in box]).reshape(-1, 3)

    def cheap(self, P: np.ndarray) -> np.ndarray:
        """(T, N) bounds of the N pairs at T instants, shape poses P (T, S, 4, 4)."""
        out = np.empty((P.shape[0], len(self.I)))
        _cheap_bounds(np.ascontiguousarray(P, float), self.I, self.J, self.sphere_box, self.sphere, self.box,
                      self.r_sum, self.r_sphere, self.half_box, out)
        return out

    def tighter(self, P: np.ndarray, t: np.ndarray, p: np.ndarray, cheap: np.ndarray) -> np.ndarray:
        """(E,) bounds at the entries (instant t[e], pair p[e]), at least their `cheap` (E,)."""
        out = np.array(cheap, float)
        _tighter_bounds(np.ascontiguousarray(P, float), np.asarray(t, np.int64), np.asarray(p, np.int64), self.I,
                        self.J, self.capsules, self.cap0, self.cap1, self.cap_r, self.boxes, self.box_pose,
                        self.box_half, out)
        return out


@njit(cache=True)
def _cheap_bounds(P, I, J, sphere_box, sphere, box, r_sum, r_sphere, half_box, out):  # pragma: no cover - compiled
    """out (T, N): per instant and pair, the distance of the shapes' bounding spheres' centres
    less their radii, or of a sphere's centre from a box (in the box's frame) less its radius."""
    for t in range(P.shape[0]):
        for p in range(I.shape[0]):
            if sphere_box[p]:
                s, b = sphere[p], box[p]
                dx = P[t, s, 0, 3] - P[t, b, 0, 3]
                dy = P[t, s, 1, 3] - P[t, b, 1, 3]
                dz = P[t, s, 2, 3] - P[t, b, 2, 3]
                d2 = 0.0
                for k in range(3):
                    e = abs(dx * P[t, b, 0, k] + dy * P[t, b, 1, k] + dz * P[t, b, 2, k]) - half_box[p, k]
                    if e > 0.0:
                        d2 += e * e
                out[t, p] = np.sqrt(d2) - r_sphere[p]
            else:
                i, j = I[p], J[p]
                dx = P[t, i, 0, 3] - P[t, j, 0, 3]
                dy = P[t, i, 1, 3] - P[t, j, 1, 3]
                dz = P[t, i, 2, 3] - P[t, j, 2, 3]
                out[t, p] = np.sqrt(dx * dx + dy * dy + dz * dz) - r_sum[p]


@njit(cache=True)
def _tighter_bounds(P, te, pe, I, J, capsules, cap0, cap1, cap_r, boxes, box_pose, box_half, out):  # pragma: no cover
    """out (E,): raised at each entry to the capsules' and the containing boxes' bounds."""
    ends = np.empty((4, 3))
    Ra, Rb = np.empty((3, 3)), np.empty((3, 3))
    ca, cb = np.empty(3), np.empty(3)
    R, A, T = np.empty((3, 3)), np.empty((3, 3)), np.empty(3)
    for n in range(te.shape[0]):
        t, p = te[n], pe[n]
        i, j = I[p], J[p]
        if capsules[p]:
            for e, (s, local) in enumerate(((i, cap0), (i, cap1), (j, cap0), (j, cap1))):
                for r in range(3):
                    ends[e, r] = P[t, s, r, 0] * local[s, 0] + P[t, s, r, 1] * local[s, 1] \
                        + P[t, s, r, 2] * local[s, 2] + P[t, s, r, 3]
            d = segment_distance(ends[0], ends[1], ends[2], ends[3]) - cap_r[i] - cap_r[j]
            out[n] = max(out[n], d)
        if boxes[p]:
            for s, Rs, cs in ((i, Ra, ca), (j, Rb, cb)):
                for r in range(3):
                    for k in range(3):
                        Rs[r, k] = P[t, s, r, 0] * box_pose[s, 0, k] + P[t, s, r, 1] * box_pose[s, 1, k] \
                            + P[t, s, r, 2] * box_pose[s, 2, k]
                    cs[r] = P[t, s, r, 0] * box_pose[s, 0, 3] + P[t, s, r, 1] * box_pose[s, 1, 3] \
                        + P[t, s, r, 2] * box_pose[s, 2, 3] + P[t, s, r, 3]
            out[n] = max(out[n], box_gap_one(Ra, ca, box_half[i], Rb, cb, box_half[j], R, A, T))
