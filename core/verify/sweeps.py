"""How near two arms can come while each is anywhere within a stretch of its own planned
motion, whatever the timing between them: certified lower bounds over pairs of segments,
the geometry of the plan graph (`core.model.schedule`).

An arm's group is its links and the objects only it carries (resting where it left them
when it is not holding them). For a stretch [a0, a1] of arm i's plan clock and [b0, b1] of
arm j's, every shape pair of the two groups is posed at the middle of each stretch, its
distance bounded from below there (bounding spheres and boxes, FCL where that does not
decide), and each shape's path bound over half its stretch taken off: no point of a link moves
farther than the joint path lengths (`Trajectory.variation`) times its lever arms, and an
object moves only with the arm that holds it. Whatever instants the two arms are at inside
their stretches, they are at least that far apart. Object pairs that rest throughout need
only not touch; every other pair the clearance asked for.

`segment_conflicts` splits the plane of two node chains (a quadtree over segment ranges)
until each cell is proven apart or is one segment of each arm; those it returns are the
pairs the graph must order. Shapes, bounds and FCL are the verifier's own (`core.verify.shapes`).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import fcl
import numpy as np
from numba import njit

from core.model.errors import CoreError
from core.verify.collisions import _fcl_distance
from core.verify.dynamics import plan_speeds
from core.verify.shapes import World, candidate_pairs, scene_shapes, segment_distance


@dataclass(frozen=True)
class Conflict:
    """Segment k of arm i and segment b of arm j may come nearer than required."""

    k: int
    b: int
    bound_m: float
    """The certified lower bound on their distance over the two segments [m]."""
    pair: tuple[str, str]
    """The shapes that come nearest."""


class SegmentBounds:
    """Lower bounds for pairs of arms over pairs of stretches of their plans."""

    def __init__(self, plan):
        self.plan = plan
        scene = plan.scene
        self.shapes = scene_shapes(scene)
        self.world = World(plan, self.shapes, plan.configurations_at, plan_speeds(plan))
        R = len(scene.arms)
        carriers = [{c.arm for c in track.carries} for track in plan.objects]
        for m, arms in enumerate(carriers):
            if len(arms) > 1:
                raise CoreError(f"object {scene.objects[m].name} is carried by more than one arm: a plan graph "
                                "orders arms, not objects handed between them")
        self.carrier = {m: next(iter(arms)) for m, arms in enumerate(carriers) if arms}
        self.owner = {}  # shape -> arm whose group it is in
        for s, sh in enumerate(self.shapes):
            if sh.owner == "robot":
                self.owner[s] = sh.index
            elif sh.owner == "object" and sh.index in self.carrier:
                self.owner[s] = self.carrier[sh.index]
        self.group = [np.array(sorted(s for s, r in self.owner.items() if r == a), np.int64) for a in range(R)]
        self.cap_a = [np.array([self.shapes[s].capsule[0] for s in g]).reshape(-1, 3) for g in self.group]
        self.cap_b = [np.array([self.shapes[s].capsule[1] for s in g]).reshape(-1, 3) for g in self.group]
        self.cap_r = [np.array([self.shapes[s].capsule[2] for s in g]) for g in self.group]
        where = {int(s): (r, g) for r, grp in enumerate(self.group) for g, s in enumerate(grp)}
        pairs = candidate_pairs(scene, self.shapes)
        self.cross: dict[tuple[int, int], np.ndarray] = {}
        self.pair_kind: dict[tuple[int, int], np.ndarray] = {}
        self.pair_half: dict[tuple[int, int], np.ndarray] = {}
        self.pair_ball: dict[tuple[int, int], np.ndarray] = {}
        self.slot: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
        self._both_objects: dict[tuple[int, int], list[int]] = {}
        for i in range(R):
            for j in range(i + 1, R):
                sel = [(x, y) if self.owner[x] == i else (y, x) for x, y in pairs
                       if {self.owner.get(x), self.owner.get(y)} == {i, j}]
                self.cross[(i, j)] = np.array(sel, np.int64).reshape(-1, 2)
                self.slot[(i, j)] = (np.array([where[x][1] for x, _ in sel], np.int64),
                                     np.array([where[y][1] for _, y in sel], np.int64))
                kinds = [(self.shapes[x].owner, self.shapes[y].owner) for x, y in sel]
                # per pair: 0 both capsules, 1 the first is a box (an object) against a link's ball, 2 the second
                self.pair_kind[(i, j)] = np.array([1 if k == ("object", "robot") else 2 if k == ("robot", "object")
                                                   else 0 for k in kinds], np.int64)
                self.pair_half[(i, j)] = np.array([self.shapes[x if k == ("object", "robot") else y].half
                                                   if sorted(k) == ["object", "robot"] else np.zeros(3)
                                                   for (x, y), k in zip(sel, kinds)]).reshape(-1, 3)
                self.pair_ball[(i, j)] = np.array([self.shapes[y if k == ("object", "robot") else x].radius
                                                   for (x, y), k in zip(sel, kinds)])
                self._both_objects[(i, j)] = [p for p, k in enumerate(kinds) if k == ("object", "object")]
        self.req = fcl.DistanceRequest()

    def _travel(self, r: int, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
        """(C, S) how far each shape of arm r's group can move within [t0, t1] of its clock."""
        tr = self.plan.trajectories[r]
        v = tr.variation(t0, np.maximum(t0, t1))
        out = np.zeros((len(t0), len(self.shapes)))
        for s, sh in enumerate(self.shapes):
            if self.owner.get(s) != r:
                continue
            if sh.owner == "robot":
                out[:, s] = v @ sh.lever
            else:
                lev = self.world.obj_lever[(sh.index, r)]
                out[:, s] = np.where(self._held(sh.index, t0, t1), v @ lev, 0.0)
        return out

    def _held(self, m: int, t0, t1) -> np.ndarray:
        """(C,) whether object m (carried by one arm only) is held at some time within [t0, t1]."""
        return self.world._held_during(m, self.carrier[m], t0, t1)

    def _group_poses(self, r: int, t: np.ndarray) -> np.ndarray:
        """(C, S_r, 4, 4) poses of arm r's group (`group[r]` order) at instants t (C,) of its clock."""
        arm, tr = self.plan.scene.arms[r], self.plan.trajectories[r]
        lp = arm.fk(tr.at(t))
        out = np.empty((len(t), len(self.group[r]), 4, 4))
        for g, s in enumerate(self.group[r]):
            sh = self.shapes[s]
            if sh.owner == "robot":
                out[:, g] = lp[:, sh.link] @ sh.local
                continue
            track = self.plan.objects[sh.index]
            out[:, g] = track.initial_pose
            for c in sorted(track.carries, key=lambda c: c.t_pick):
                held = (t >= c.t_pick) & (t < c.t_place)
                out[held, g] = lp[held, arm.tcp_link] @ c.grasp_in_tcp
                out[t >= c.t_place, g] = c.place_pose
        return out

    def bounds(self, i: int, j: int, a0, a1, b0, b1, need_m: float, exact: bool = False,
               open_pairs: np.ndarray | None = None):
        """For C cells (arm i anywhere in [a0, a1], arm j in [b0, b1], (C,) each, ends
        finite): (C,) lower bounds on the margin over the requirement (distance less what the
        pair must keep: at least 0 means proven apart), (C,) the nearest pair's index into
        `cross[(i, j)]` and (C, P) which pairs are not proven apart. With `exact`, FCL decides
        what the capsules leave open. `open_pairs` (C, P): the pairs to look at (the others
        are proven for a cell containing this one)."""
        pairs = self.cross[(i, j)]
        C, P = len(a0), len(pairs)
        if not P:
            return np.full(C, np.inf), np.zeros(C, np.int64), np.zeros((C, 0), bool)
        cell, p = np.nonzero(np.ones((C, P), bool) if open_pairs is None else open_pairs)
        s, u = (a0 + a1) / 2, (b0 + b1) / 2
        Ps, Pu = self._group_poses(i, s), self._group_poses(j, u)
        Ri = np.maximum(self._travel(i, a0, s), self._travel(i, s, a1))[:, self.group[i]]
        Rj = np.maximum(self._travel(j, b0, u), self._travel(j, u, b1))[:, self.group[j]]
        gx, gy = self.slot[(i, j)][0][p], self.slot[(i, j)][1][p]
        d = np.empty(len(p))
        _pair_gaps(Ps, Pu, cell, gx, gy, self.cap_a[i], self.cap_b[i], self.cap_r[i], self.cap_a[j], self.cap_b[j],
                   self.cap_r[j], self.pair_kind[(i, j)][p], self.pair_half[(i, j)][p], self.pair_ball[(i, j)][p], d)
        X, Y = pairs[p, 0], pairs[p, 1]
        need = np.full(len(p), need_m)
        for q in self._both_objects[(i, j)]:  # resting objects need only not touch
            e = np.flatnonzero(p == q)
            if len(e):
                x, y = self.shapes[X[e[0]]].index, self.shapes[Y[e[0]]].index
                c = cell[e]
                need[e] = np.where(self._held(x, a0[c], a1[c]) | self._held(y, b0[c], b1[c]), need_m, 0.0)
        margin = d - Ri[cell, gx] - Rj[cell, gy] - need
        if exact:
            for e in np.flatnonzero(margin < 0):
                c = cell[e]
                dx = _fcl_distance(self.shapes[X[e]], self.shapes[Y[e]], Ps[c, gx[e]], Pu[c, gy[e]], self.req)
                margin[e] = dx - Ri[c, gx[e]] - Rj[c, gy[e]] - need[e]
        full = np.full((C, P), np.inf)
        full[cell, p] = margin
        worst = np.argmin(full, axis=1)
        return full[np.arange(C), worst], worst, full < 0

    def pair_names(self, i: int, j: int, p: int) -> tuple[str, str]:
        x, y = self.cross[(i, j)][p]
        return self.shapes[x].name, self.shapes[y].name


@njit(cache=True)
def _pair_gaps(Ps, Pu, cell, gx, gy, a_i, b_i, r_i, a_j, b_j, r_j, kind, half, ball, out):  # pragma: no cover
    """Per entry e, the distance of shape gx[e] of arm i's group posed by Ps[cell[e]] and
    shape gy[e] of arm j's posed by Pu[cell[e]] (poses (C, S, 4, 4)), bounded from below: the
    gap between their capsules (segment ends a, b (S, 3) in the shape's frame, radius r),
    and for a link against an object (kind 1: the object is the first, 2: the second) the
    larger of that and the gap between the object's box (half sizes `half`) and the link's
    bounding ball (radius `ball`)."""
    p0, p1, q0, q1 = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    for e in range(out.shape[0]):
        A, B = Ps[cell[e], gx[e]], Pu[cell[e], gy[e]]
        x, y = gx[e], gy[e]
        for k in range(3):
            p0[k] = A[k, 0] * a_i[x, 0] + A[k, 1] * a_i[x, 1] + A[k, 2] * a_i[x, 2] + A[k, 3]
            p1[k] = A[k, 0] * b_i[x, 0] + A[k, 1] * b_i[x, 1] + A[k, 2] * b_i[x, 2] + A[k, 3]
            q0[k] = B[k, 0] * a_j[y, 0] + B[k, 1] * a_j[y, 1] + B[k, 2] * a_j[y, 2] + B[k, 3]
            q1[k] = B[k, 0] * b_j[y, 0] + B[k, 1] * b_j[y, 1] + B[k, 2] * b_j[y, 2] + B[k, 3]
        d = segment_distance(p0, p1, q0, q1) - r_i[x] - r_j[y]
        if kind[e] != 0:
            box, ball_at = (A, B) if kind[e] == 1 else (B, A)
            g2 = 0.0
            for k in range(3):  # the ball's centre in the box's frame, outside the box
                local = (box[0, k] * (ball_at[0, 3] - box[0, 3]) + box[1, k] * (ball_at[1, 3] - box[1, 3])
                         + box[2, k] * (ball_at[2, 3] - box[2, 3]))
                over = max(abs(local) - half[e, k], 0.0)
                g2 += over * over
            d = max(d, np.sqrt(g2) - ball[e])
        out[e] = d


Cells = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""(k0, k1, b0, b1) (C,) each: segments k0..k1-1 of arm i against b0..b1-1 of arm j -> (C,) bool."""


def segment_conflicts(sb: SegmentBounds, i: int, j: int, ti: np.ndarray, tj: np.ndarray, need_m: float,
                      ordered: Callable[[int, int], bool] | None = None, skip: Cells | None = None,
                      settle: Cells | None = None) -> list[Conflict]:
    """Segment pairs (segment k of arm i: its motion from node k to node k+1 of its chain at
    times ti (K_i,), the last one up to its last node, where it then stays) that are not proven
    to keep `need_m` apart whatever their timing, found by splitting segment ranges until each
    cell is proven or single.

    Args:
        ordered: (k, b) -> whether the pair is ordered anyway; such a pair is returned on
            the capsules' bound alone, the others only when FCL does not prove them apart.
        skip: cells whose every pair is ordered anyway: not looked at.
        settle: of the cells not proven apart, those the caller orders as a whole (it
            records how); they are not split further.
    """
    ei, ej = ti[1:], tj[1:]
    out: list[Conflict] = []
    work = np.array([[0, len(ti) - 1, 0, len(tj) - 1]], np.int64)
    pairs_open = None
    while len(work):
        if skip is not None:
            keep = ~skip(*work.T)
            work = work[keep]
            pairs_open = pairs_open[keep] if pairs_open is not None else None
            if not len(work):
                break
        k0, k1, b0, b1 = work.T
        leaf = (k1 - k0 == 1) & (b1 - b0 == 1)
        margin, worst, still = sb.bounds(i, j, ti[k0], ei[k1 - 1], tj[b0], ej[b1 - 1], need_m, open_pairs=pairs_open)
        open_ = margin < 0
        if settle is not None and open_.any():
            c = np.flatnonzero(open_ & ~leaf)
            open_[c[settle(k0[c], k1[c], b0[c], b1[c])]] = False
        idx = np.flatnonzero(open_ & leaf)
        loose = np.array([ordered is None or not ordered(int(k0[c]), int(b0[c])) for c in idx], bool)
        if loose.any():
            c = idx[loose]
            margin[c], worst[c], _ = sb.bounds(i, j, ti[k0[c]], ei[k1[c] - 1], tj[b0[c]], ej[b1[c] - 1], need_m,
                                               exact=True, open_pairs=still[c])
        for c in idx:
            if margin[c] < 0:
                out.append(Conflict(int(k0[c]), int(b0[c]), float(margin[c] + need_m),
                                    sb.pair_names(i, j, int(worst[c]))))
        go = open_ & ~leaf
        split, pairs_open = work[go], still[go]
        if not len(split):
            break
        # split the range that lasts longer (the one with more segments when it is a single one)
        k0, k1, b0, b1 = split.T
        span_i = ei[k1 - 1] - ti[k0]
        span_j = ej[b1 - 1] - tj[b0]
        on_i = ((k1 - k0 > 1) & ((span_i >= span_j) | (b1 - b0 == 1)))
        km, bm = (k0 + k1) // 2, (b0 + b1) // 2
        a = np.where(on_i[:, None], np.stack([k0, km, b0, b1], 1), np.stack([k0, k1, b0, bm], 1))
        b = np.where(on_i[:, None], np.stack([km, k1, b0, b1], 1), np.stack([k0, k1, bm, b1], 1))
        work = np.concatenate([a, b])
        pairs_open = np.concatenate([pairs_open, pairs_open])
    return sorted(out, key=lambda c: (c.k, c.b))
