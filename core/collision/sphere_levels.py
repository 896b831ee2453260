"""The broad phase of `CollisionChecker`: conservative sphere covers tested over a whole
batch at once, so that only pairs that may touch reach FCL.

Level 1 tests every geometry's bounding sphere against the others' and against the boxes
(oriented boxes, exactly); level 2 tests the candidates' own spheres (long shapes cut into
slabs); box-shaped links and objects are then held to their box gaps. All are grown by a
margin (the clearance), so a pair they clear is at least that far apart. Spheres inside
the shapes (not of convex hulls) that overlap prove a contact without FCL. A check runs
all of it in one compiled pass (`core.collision.candidate_kernel`); the numpy levels here
are its reference (`compiled=False`). `_near` turns level 1 (compiled,
`core.collision.kernels`) into lower bounds on the distances of the pairs that come near.
"""
from __future__ import annotations

import numpy as np

from core.collision.batch import NO_EXEMPT, Exempt, WorldBatch, stacked
from core.collision.candidate_kernel import GAP_TOL_M, fused_candidates
from core.collision.kernels import box_frames, points_on_links, sphere_box_candidates, sphere_pair_candidates
from core.collision.model import KIND, PAIR_CLASSES, CollisionModel, PairTable
from core.model.scene import Scene
from core.model.separation import box_distance_above, box_gaps


class SphereLevels:
    """The sphere levels over a `CollisionModel` (the base of `CollisionChecker`, which sets
    `scene`, `model`, `compiled`, `clearance_m` and the `_cache` of per-call tables)."""

    scene: Scene
    model: CollisionModel
    compiled: bool
    clearance_m: float
    _cache: dict

    def _tables_for(self, focus: int | None, exempt: Exempt = NO_EXEMPT) -> dict[str, PairTable]:
        key = ("tables", focus, exempt)
        if key not in self._cache:
            t = self.model.pairs
            ga = self.model.geom_arm
            out = dict(t)
            if focus is not None:
                out["arm-arm"] = t["arm-arm"].subset((ga[t["arm-arm"].a] == focus) | (ga[t["arm-arm"].b] == focus))
                out["arm-static"] = t["arm-static"].subset(ga[t["arm-static"].a] == focus)
                # other arms vs objects stay: an object carried by the focus arm may hit them
            if exempt:
                for name, tab in out.items():
                    lo, hi = np.minimum(tab.a, tab.b), np.maximum(tab.a, tab.b)
                    drop = np.array([(int(x), int(y)) in exempt for x, y in zip(lo, hi)], bool)
                    if drop.any():
                        out[name] = tab.subset(~drop)
            self._cache[key] = out
        return self._cache[key]

    def _required(self, t: PairTable, p: np.ndarray) -> np.ndarray:
        """(P,) the clearance pairs p of table t must keep: 0 for links of one arm."""
        return np.where(t.kind_ids[p] == KIND["self"], 0.0, self.clearance_m)

    def _dense_masks(self, focus, exempt, margin):
        """Per focus: (G, G) pair ids of the self/robot-robot table (-1: not a candidate),
        (G, K) ids of the robot-static table, (G, M) ids of the robot-object table, and the
        squared first-level threshold of each arm-arm candidate."""
        key = ("dense", focus, exempt, margin)
        if key not in self._cache:
            t = self._tables_for(focus, exempt)
            G, K, M = self.model.n_robot_geoms, len(self.model.static_ids), len(self.model.object_ids)
            ss = np.full((G, G), -1, np.int64)
            ss[t["arm-arm"].a, t["arm-arm"].b] = np.arange(len(t["arm-arm"]))
            sb = np.full((G, max(K, 1)), -1, np.int64)
            if K:
                col = np.searchsorted(self.model.static_ids, t["arm-static"].b)
                sb[t["arm-static"].a, col] = np.arange(len(t["arm-static"]))
            so = np.full((G, max(M, 1)), -1, np.int64)
            if M:
                col = np.searchsorted(self.model.object_ids, t["arm-object"].b)
                so[t["arm-object"].a, col] = np.arange(len(t["arm-object"]))
            # squared first-level distance of each candidate pair, -1 where the pair is not checked
            r = self.model.bound_radius
            pad = np.full((G, G), margin)
            if margin == self.clearance_m:
                pad[t["arm-arm"].a, t["arm-arm"].b] = self._required(t["arm-arm"], np.arange(len(t["arm-arm"])))
            ss_thr = np.where(ss >= 0, (r[:, None] + r[None, :] + pad) ** 2, -1.0)
            self._cache[key] = (ss, sb, so, ss_thr)
        return self._cache[key]

    def _object_poses(self, batch: WorldBatch):
        B, M = batch.size, len(self.scene.objects)
        if not M:
            return None, None
        if batch.object_poses is None and "resting" not in self._cache:
            self._cache["resting"] = np.stack([o.pose for o in self.scene.objects])
        obj_pose = batch.object_poses if batch.object_poses is not None else np.broadcast_to(
            self._cache["resting"], (B, M, 4, 4))
        holder = batch.holder if batch.holder is not None else np.full((B, M), -1, np.int64)
        return obj_pose, holder

    def _candidates(self, batch: WorldBatch, focus, exempt, margin, broad_phase):
        """Link poses, object poses, and the (state, table, pair) candidates that the sphere
        levels could not clear at `margin`, with the candidates proven in contact."""
        B = batch.size
        link_poses = batch.poses(self.scene)  # (B, L_r, 4, 4) per arm
        obj_pose, holder = self._object_poses(batch)
        tables = self._tables_for(focus, exempt)
        if broad_phase and self.compiled:
            return link_poses, obj_pose, self._fused(link_poses, obj_pose, holder, focus, exempt, tables, margin)
        if broad_phase:
            level1 = self._level1(link_poses, obj_pose, holder, focus, exempt, tables, margin)
        else:
            level1 = {name: tuple(np.nonzero(np.ones((B, len(t)), bool))) for name, t in tables.items() if len(t)}
        sphere_cache = {}
        candidates = []  # (table, state idx array, pair idx array, certain)
        for name, (b_idx, p_idx) in level1.items():
            t = tables[name]
            if len(b_idx) and name in ("arm-object", "object-static", "object-object") and (
                    focus is not None or name != "arm-object" or (holder >= 0).any()):
                # (an arm meets every object when none is held and no focus is set)
                keep = self._active_at(name, t, b_idx, p_idx, holder, focus)
                b_idx, p_idx = b_idx[keep], p_idx[keep]
            certain = np.zeros(len(b_idx), bool)
            if len(b_idx) and broad_phase and name in ("arm-arm", "arm-static", "arm-object"):
                b_idx, p_idx, certain = self._level2(name, t, b_idx, p_idx, link_poses, obj_pose, sphere_cache,
                                                     margin)
            if len(b_idx) and broad_phase and name in ("arm-static", "arm-object"):
                keep = certain | self._boxes_near(t, b_idx, p_idx, link_poses, obj_pose, margin)
                b_idx, p_idx, certain = b_idx[keep], p_idx[keep], certain[keep]
            if len(b_idx) and broad_phase and name != "arm-arm":
                certain = certain | self._boxes_too_near(name, t, b_idx, p_idx, link_poses, obj_pose, margin)
            if len(b_idx):
                candidates.append((t, b_idx, p_idx, certain))
        return link_poses, obj_pose, candidates

    def _boxes_too_near(self, name, t, b_idx, p_idx, link_poses, obj_pose, margin) -> np.ndarray:
        """(C,) which candidates are two boxes (a box-shaped link or an object against a box)
        with a point in each nearer than the margin (`box_distance_above`): too near for sure."""
        out = np.zeros(len(b_idx), bool)
        if name in ("arm-static", "arm-object"):
            sel, a, b = self._robot_box_pairs(t, b_idx, p_idx, link_poses, obj_pose)
            if not len(sel):
                return out
            (Ra, ca, ha), (Rb, cb, hb) = a, b
        else:
            sel = np.arange(len(b_idx))
            Ra, ca, ha = self._box_frames(t.a[p_idx], b_idx, obj_pose)
            Rb, cb, hb = self._box_frames(t.b[p_idx], b_idx, obj_pose)
        pad = self._required(t, p_idx[sel]) if margin == self.clearance_m else np.full(len(sel), margin)
        x, y = np.empty(3), np.empty(3)
        out[sel] = [box_distance_above(*(np.ascontiguousarray(v[k], float) for v in (Ra, ca, ha, Rb, cb, hb)), x, y)
                    < pad[k] for k in range(len(sel))]
        return out


    def _fused(self, link_poses, obj_pose, holder, focus, exempt, tables, margin) -> list:
        """`_candidates`' list, from one pass of `fused_candidates` over the batch."""
        cls, p_of, args = self._flat_table(focus, exempt, margin)
        if not len(cls):
            return []
        LP = stacked(link_poses) if len(link_poses) > 1 else link_poses[0][None]
        if LP is None:  # copied together, padded to the most links
            LP = np.zeros((len(link_poses), link_poses[0].shape[0], max(P.shape[1] for P in link_poses), 4, 4))
            for r, P in enumerate(link_poses):
                LP[r, :, :P.shape[1]] = P
        m = self.model
        if obj_pose is None:
            obj_pose, holder = _NO_POSES, _NO_HOLDER
        b, row, certain = fused_candidates(
            LP, np.ascontiguousarray(obj_pose), np.ascontiguousarray(holder, np.int64),
            -1 if focus is None else int(focus), m.geom_arm, m.geom_link, m.geom_origin, m.bound_centre, m.robot_box,
            m.geom_touch, m.sphere_arm, m.sphere_link, m.sphere_centre, m.sphere_radius, m.sphere_inner,
            m.box_rotation, m.box_centre, m.box_half, m.geom_owner_object, m.geom_index, *args)
        out = []
        k = cls[row]
        for j, name in enumerate(PAIR_CLASSES):
            sel = k == j
            if sel.any():
                out.append((tables[name], b[sel], p_of[row[sel]], certain[sel]))
        return out

    def _flat_table(self, focus, exempt, margin):
        """The rows `fused_candidates` reads, per focus, exemptions and margin: the tables of
        `_tables_for` one after another (the box tables box by box, as the first level lists
        them), each row's class, its pair in its table, and the kernel's per-row arrays."""
        key = ("flat", focus, exempt, margin)
        if key not in self._cache:
            m = self.model
            tables = self._tables_for(focus, exempt)
            cls, ga, gb, pad, thr, reach2, p_of, starts, counts, sa, sb = ([] for _ in range(11))
            offset = 0
            for j, name in enumerate(PAIR_CLASSES):
                t = tables[name]
                order = np.arange(len(t))
                if name in ("arm-static", "arm-object"):
                    order = np.lexsort((t.a, t.b))  # box by box, geometries in order
                req = self._required(t, order) if margin == self.clearance_m else np.full(len(order), margin)
                r = m.bound_radius[t.a[order]] if name != "object-static" and name != "object-object" else None
                if name == "arm-arm":
                    th = (r + m.bound_radius[t.b[order]] + req) ** 2
                    rc2 = np.zeros(len(order))
                elif r is not None:
                    th = (r + margin) ** 2
                    reach = np.sqrt(th) + np.linalg.norm(m.box_half[t.b[order]], axis=1)
                    rc2 = (reach * (1.0 + 1e-9) + 1e-12) ** 2
                else:
                    th = rc2 = np.zeros(len(order))
                    req = np.full(len(order), margin)
                cls.append(np.full(len(order), j))
                ga.append(t.a[order])
                gb.append(t.b[order])
                pad.append(req)
                thr.append(th)
                reach2.append(rc2)
                p_of.append(order)
                starts.append(t.starts[order] + offset)
                counts.append(t.counts[order])
                sa.append(t.sphere_a)
                sb.append(t.sphere_b)
                offset += len(t.sphere_a)
            cat = (lambda xs, dt: np.ascontiguousarray(np.concatenate(xs), dt))
            cls_ = cat(cls, np.int64)
            bounds = np.searchsorted(cls_, np.arange(len(PAIR_CLASSES) + 1)).astype(np.int64)
            args = (bounds, cat(ga, np.int64), cat(gb, np.int64), cat(pad, float), cat(thr, float),
                    cat(reach2, float), cat(starts, np.int64), cat(counts, np.int64), cat(sa, np.int64),
                    cat(sb, np.int64))
            self._cache[key] = (cls_, cat(p_of, np.int64), args)
        return self._cache[key]

    def _kernel_inputs(self, focus, exempt, margin):
        """Per focus, what the compiled first level reads and that never changes: the squared
        first-level distance of each arm-arm pair, and the inputs of `sphere_box_candidates`
        for the static boxes (posed once for every state)."""
        key = ("kernel", focus, exempt, margin)
        if key not in self._cache:
            t = self._tables_for(focus, exempt)["arm-arm"]
            r = self.model.bound_radius
            statics = self.model.static_ids
            geoms, r2, k, pair, half = self._box_candidates(self._dense_masks(focus, exempt, margin)[1], statics,
                                                            margin)
            frames = np.array([self.model.geoms[g].origin for g in statics], float).reshape(1, -1, 4, 4)
            pad = self._required(t, np.arange(len(t))) if margin == self.clearance_m else np.full(len(t), margin)
            self._cache[key] = ((r[t.a] + r[t.b] + pad) ** 2, (geoms, r2, k, pair, frames, half))
        return self._cache[key]

    def _object_kernel_inputs(self, focus, exempt, margin):
        """Per focus, the inputs of `sphere_box_candidates` for the objects but their poses
        (per state): the box of candidate k is object `index` of the batch's object poses."""
        key = ("object kernel", focus, exempt, margin)
        if key not in self._cache:
            objects = self.model.object_ids
            geoms, r2, k, pair, half = self._box_candidates(self._dense_masks(focus, exempt, margin)[2], objects,
                                                            margin)
            index = np.array([self.model.geoms[objects[j]].index for j in k], np.int64).reshape(-1)
            self._cache[key] = (geoms, r2, index, pair, half)
        return self._cache[key]

    def _box_candidates(self, ids: np.ndarray, box_geoms, margin: float) -> tuple[np.ndarray, ...]:
        """Every (geometry, box) pair checked, box by box, from a (G, K) table of pair ids
        (-1: not checked) against the K box geometries `box_geoms`: geometry, its squared
        bounding radius grown by `margin`, box column, pair id and the box's half extents (N, 3)."""
        k, geoms = np.nonzero(ids[:, :len(box_geoms)].T >= 0)
        half = np.array([self.model.geoms[g].half for g in box_geoms], float).reshape(-1, 3)
        return (np.ascontiguousarray(geoms, np.int64), (self.model.bound_radius[geoms] + margin) ** 2,
                np.ascontiguousarray(k, np.int64), np.ascontiguousarray(ids[geoms, k], np.int64),
                np.ascontiguousarray(half[k]))

    def _per_arm(self, groups, local: np.ndarray) -> dict:
        """Per arm: (link of each point, its local position, its column), for the kernel."""
        key = ("points", id(groups))
        if key not in self._cache:
            arms: dict = {}
            for r, l, idx in groups:
                links, cols = arms.setdefault(r, ([], []))
                links.extend([l] * len(idx))
                cols.extend(idx.tolist())
            self._cache[key] = {r: (np.array(links, np.int64), np.ascontiguousarray(local[cols]),
                                    np.array(cols, np.int64)) for r, (links, cols) in arms.items()}
        return self._cache[key]

    def _link_points(self, link_poses, groups, local: np.ndarray, states=slice(None)) -> np.ndarray:
        """World positions (B', K, 3) of points fixed to links, for some or all states.

        Args:
            groups: [(arm, link, indices)], as `CollisionModel.geoms_by_link`.
            local: (K, 3) points in their link frames.
        """
        if self.compiled:
            sel = np.arange(link_poses[0].shape[0]) if isinstance(states, slice) else np.asarray(states, np.int64)
            out = np.empty((len(sel), len(local), 3))
            for r, (links, pts, cols) in self._per_arm(groups, local).items():
                points_on_links(link_poses[r], sel, links, pts, cols, out)
            return out
        first = link_poses[0][states]
        out = np.empty((first.shape[0], len(local), 3))
        for r, l, idx in groups:
            P = link_poses[r][states, l]
            out[:, idx] = (P[:, None, :3, :3] @ local[idx][None, :, :, None])[..., 0] + P[:, None, :3, 3]
        return out

    def _level1(self, link_poses, obj_pose, holder, focus, exempt, tables, margin):
        """Geometry bounding spheres against each other and against boxes, dense over the
        batch, grown by `margin`: returns per table the (state, pair) candidates that were
        not cleared."""
        ss_id, sb_id, so_id, ss_thr = self._dense_masks(focus, exempt, margin)
        C = self._link_points(link_poses, self.model.geoms_by_link, self.model.bound_centre)
        out = {}
        t = tables["arm-arm"]
        r = self.model.bound_radius + margin
        pair_thr, boxes = self._kernel_inputs(focus, exempt, margin) if self.compiled else (None, None)
        if len(t) and self.compiled:
            out["arm-arm"] = sphere_pair_candidates(C, t.a, t.b, pair_thr)
        elif len(t):  # the numpy reference: dense over every pair of geometries
            sq = np.einsum("bgi,bgi->bg", C, C)
            d2 = C @ np.swapaxes(C, 1, 2)
            d2 *= -2.0
            d2 += sq[:, :, None]
            d2 += sq[:, None, :]
            b_idx, ga, gb = np.nonzero(d2 < ss_thr)
            out["arm-arm"] = (b_idx, ss_id[ga, gb])
        if len(tables["arm-static"]) and self.compiled:
            out["arm-static"] = sphere_box_candidates(C, *boxes)
        elif len(tables["arm-static"]):
            parts = []
            for k, g_static in enumerate(self.model.static_ids):
                geo = self.model.geoms[g_static]
                near = (_points_box_d2(C, geo.origin[:3, :3], geo.origin[:3, 3], geo.half) < r * r) & (sb_id[:, k] >= 0)
                b_idx, g = np.nonzero(near)
                parts.append((b_idx, sb_id[g, k]))
            out["arm-static"] = _cat(parts)
        if len(tables["arm-object"]) and self.compiled:
            geoms, r2, obj, pair, half = self._object_kernel_inputs(focus, exempt, margin)
            out["arm-object"] = sphere_box_candidates(C, geoms, r2, obj, pair, np.ascontiguousarray(obj_pose), half)
        elif len(tables["arm-object"]):
            parts = []
            for k, g_obj in enumerate(self.model.object_ids):
                P = obj_pose[:, self.model.geoms[g_obj].index]
                d2 = _points_box_d2(C, P[:, :3, :3], P[:, None, :3, 3], self.model.geoms[g_obj].half)
                near = (d2 < r * r) & (so_id[:, k] >= 0)
                b_idx, g = np.nonzero(near)
                parts.append((b_idx, so_id[g, k]))
            out["arm-object"] = _cat(parts)
        B = C.shape[0]
        held = holder is not None and bool((holder >= 0).any())
        for name in ("object-static", "object-object"):
            t = tables[name]
            if not len(t) or not held:  # pairs of resting objects are never checked
                continue
            b_idx, p_idx = np.nonzero(np.ones((B, len(t)), bool))
            # pairs of resting objects are never checked: drop them before any geometry
            keep = self._active_at(name, t, b_idx, p_idx, holder, focus)
            b_idx, p_idx = b_idx[keep], p_idx[keep]
            if not len(b_idx):
                continue
            # both are boxes: their gap along either's face normals bounds their distance
            Ra, ca, ha = self._box_frames(t.a[p_idx], b_idx, obj_pose)
            Rb, cb, hb = self._box_frames(t.b[p_idx], b_idx, obj_pose)
            near = box_gap(Ra, ca, ha, Rb, cb, hb) < margin + GAP_TOL_M
            out[name] = (b_idx[near], p_idx[near])
        return out

    def _boxes_near(self, t, b_idx, p_idx, link_poses, obj_pose, margin) -> np.ndarray:
        """(C,) False for the candidates (arm geometry against a box) whose arm geometry is a
        box too and whose box gap (`box_gap`) clears them at `margin`; True for the rest."""
        near = np.ones(len(b_idx), bool)
        sel, gap = self._robot_box_gaps(t, b_idx, p_idx, link_poses, obj_pose)
        if len(sel):
            pad = self._required(t, p_idx[sel]) if margin == self.clearance_m else np.full(len(sel), margin)
            near[sel] = gap < pad + GAP_TOL_M
        return near

    def _robot_box_gaps(self, t, b_idx, p_idx, link_poses, obj_pose) -> tuple[np.ndarray, np.ndarray]:
        """Of candidates (state b_idx, pair p_idx of table t: an arm geometry against a box),
        those whose arm geometry is a box too (indices (S,)), and their box gaps (S,)."""
        sel, a, b = self._robot_box_pairs(t, b_idx, p_idx, link_poses, obj_pose)
        return sel, (box_gap(*a, *b) if len(sel) else np.zeros(0))

    def _robot_box_pairs(self, t, b_idx, p_idx, link_poses, obj_pose):
        """Of candidates (state b_idx, pair p_idx of table t: an arm geometry against a box),
        those whose arm geometry is a box too (indices (S,)), and both boxes' frames:
        (rotation (S, 3, 3), centre (S, 3), half extents (S, 3)) each (None when S is 0)."""
        sel = np.flatnonzero(self.model.robot_box[t.a[p_idx]])
        if not len(sel):
            return sel, None, None
        ga, bs = t.a[p_idx[sel]], b_idx[sel]
        Pa = np.empty((len(sel), 4, 4))
        for r in np.unique(self.model.geom_arm[ga]):
            of = self.model.geom_arm[ga] == r
            Pa[of] = link_poses[r][bs[of], self.model.geom_link[ga[of]]] @ self.model.geom_origin[ga[of]]
        return sel, (Pa[:, :3, :3], Pa[:, :3, 3], self.model.box_half[ga]), self._box_frames(t.b[p_idx[sel]], bs,
                                                                                            obj_pose)

    def _active_at(self, name, t, b_idx, p_idx, holder, focus) -> np.ndarray:
        """Which (state, pair) candidates apply, given who holds which object in that state:
        the touch links of an arm never meet the object it holds (the grip is a designed
        contact), and two objects that both rest never meet."""
        if name == "arm-object":
            arm = self.model.geom_arm[t.a[p_idx]]
            obj = self.model.geom_index[t.b[p_idx]]
            h = holder[b_idx, obj]
            active = ~((h == arm) & self.model.geom_touch[t.a[p_idx]])
            if focus is not None:
                active &= (arm == focus) | (h == focus)
            return active
        ha = holder[b_idx, self.model.geom_index[t.a[p_idx]]]
        if name == "object-static":
            return (ha == focus) if focus is not None else (ha >= 0)
        hb = holder[b_idx, self.model.geom_index[t.b[p_idx]]]
        if focus is not None:
            return (ha == focus) | (hb == focus)
        return (ha >= 0) | (hb >= 0)

    def _level2(self, name, t, b_idx, p_idx, link_poses, obj_pose, cache, margin):
        """The geometries' own spheres, grown by `margin`, for the candidates whose bounding
        spheres met (the numpy reference of what `fused_candidates` does)."""
        rep, offs, W, sa, bs = self._sphere_pairs(t, b_idx, p_idx, link_poses, cache)
        pad = (self._required(t, p_idx) if margin == self.clearance_m else np.full(len(p_idx), margin))[rep]
        # spheres inside the shapes nearer than the margin: the shapes are too (a sure contact)
        if name == "arm-arm":
            sb = t.sphere_b[offs]
            d = W[bs, sa] - W[bs, sb]
            d2 = np.einsum("ij,ij->i", d, d)
            rr = self.model.sphere_radius[sa] + self.model.sphere_radius[sb] + pad
            ov = d2 < rr * rr
            ia, ib = self.model.sphere_inner[sa], self.model.sphere_inner[sb]
            # a zero inner radius (convex hulls) says nothing: its centre need not be inside
            sure = (ia > 0) & (ib > 0) & (d2 < (ia + ib + pad) ** 2)
        else:
            R, c, h = self._box_frames(t.sphere_b[offs], b_idx[rep], obj_pose)
            d2 = sphere_box_d2(W[bs, sa], R, c, h)
            ov = d2 < (self.model.sphere_radius[sa] + pad) ** 2
            ri = self.model.sphere_inner[sa]
            sure = (ri > 0) & (d2 < (ri + pad) ** 2)
        keep = np.zeros(len(b_idx), dtype=bool)
        np.logical_or.at(keep, rep, ov)
        certain = np.zeros(len(b_idx), dtype=bool)
        np.logical_or.at(certain, rep, sure)
        return b_idx[keep], p_idx[keep], certain[keep]

    def _sphere_pairs(self, t, b_idx, p_idx, link_poses, cache):
        """The sphere pairs of candidates (state b_idx, pair p_idx of table t): the candidate
        of each (rep), its offset into the table's sphere lists, the world sphere centres W
        of the states involved (cached across tables of one batch), the first sphere of
        each and its state's row in W."""
        counts = t.counts[p_idx]
        rep = np.repeat(np.arange(len(b_idx)), counts)
        first = np.cumsum(counts) - counts
        offs = t.starts[p_idx][rep] + (np.arange(len(rep)) - first[rep])
        W, b_local = self._sphere_centres(b_idx, link_poses, cache)
        return rep, offs, W, t.sphere_a[offs], b_local[rep]

    def _sphere_centres(self, b_idx, link_poses, cache):
        """World sphere centres W (B', S, 3) of the states in b_idx (cached across the tables
        of one batch) and each candidate's row in W."""
        if len(b_idx) and (b_idx[1:] >= b_idx[:-1]).all():  # the levels list candidates state by state
            new = np.empty(len(b_idx), bool)
            new[0] = True
            np.not_equal(b_idx[1:], b_idx[:-1], out=new[1:])
            b_sub, b_local = b_idx[new], np.cumsum(new) - 1
        else:
            b_sub, b_local = np.unique(b_idx, return_inverse=True)
        key = b_sub.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = self._link_points(link_poses, self.model.spheres_by_link, self.model.sphere_centre, b_sub)
        return cache[key], b_local

    def _box_frames(self, geom_ids, b_idx, obj_pose):
        """Rotation (N, 3, 3), centre (N, 3) and half extents (N, 3) of boxes (static or object)."""
        m = self.model
        if self.compiled:
            return box_frames(np.ascontiguousarray(geom_ids, np.int64), np.ascontiguousarray(b_idx, np.int64),
                              obj_pose if obj_pose is not None else _NO_POSES, m.box_rotation, m.box_centre,
                              m.box_half, m.geom_owner_object, m.geom_index)
        R, c = m.box_rotation[geom_ids], m.box_centre[geom_ids]  # copies: static boxes as they stand
        h = m.box_half[geom_ids]
        moving = m.geom_owner_object[geom_ids]
        if moving.any():
            P = obj_pose[b_idx[moving], m.geom_index[geom_ids[moving]]]
            R[moving] = P[:, :3, :3]
            c[moving] = P[:, :3, 3]
        return R, c, h


_NO_POSES = np.zeros((1, 1, 4, 4))
"""What the compiled box frames read when the scene has no objects (never indexed then)."""
_NO_HOLDER = np.full((1, 1), -1, np.int64)


def box_gap(Ra, ca, ha, Rb, cb, hb) -> np.ndarray:
    """`core.model.separation.box_gap` (the same bound, the same arithmetic), compiled
    (`core.model.separation.box_gaps`)."""
    return box_gaps(*(np.ascontiguousarray(x, float) for x in (Ra, ca, ha, Rb, cb, hb)))


def _cat(parts):
    if not parts:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def _points_box_d2(points, R, c, h) -> np.ndarray:
    """(B, G) squared distances from points (B, G, 3) to one box per state or one for all:
    rotation R (3, 3) or (B, 3, 3), centre c (3,) or (B, 1, 3), half extents h (3,)."""
    excess = np.maximum(np.abs((points - c) @ R) - h, 0.0)
    return np.einsum("bgi,bgi->bg", excess, excess)


def sphere_box_d2(centres, R, c, h) -> np.ndarray:
    """(N,) squared distance from points (N, 3) to oriented boxes: rotation R (N, 3, 3), centre c, half h."""
    local = np.einsum("nij,ni->nj", R, centres - c)
    excess = np.maximum(np.abs(local) - h, 0.0)
    return np.einsum("ij,ij->i", excess, excess)
