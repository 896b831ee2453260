"""Collision checking for a scene of several arms, static boxes and movable objects.

Two stages, so that the common, clearly free state never reaches FCL:

1. a batched numpy broad phase on conservative sphere covers (geometry bounding spheres
   first, then the geometry's own spheres; boxes are tested exactly as oriented boxes);
2. python-fcl on the pairs the broad phase could not clear, one state at a time, stopping at
   the first collision of a state.

The broad phase may say "maybe", never "free" where FCL says "collision" (tests check this).
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import fcl
import numpy as np

from core.collision.sphere_cover import bounding_sphere, cover, inner_radii
from core.model.scene import Scene

OBJECT_MARGIN_M = 1e-3
"""Movable objects are checked shrunk by this much per side, so an object resting on the
table or in a bin is not in collision with its support."""

KINDS = ("self", "robot-robot", "robot-environment", "robot-object", "object-environment", "object-object")


@dataclass(frozen=True)
class Contact:
    """One colliding pair in one state of a batch."""

    state: int
    kind: str
    """One of `KINDS`."""
    a: str
    """'robot:link' or object/obstacle name."""
    b: str

    def __str__(self) -> str:
        return f"{self.kind} collision between {self.a} and {self.b}"


@dataclass(frozen=True)
class WorldBatch:
    """B world states: every arm's configuration and every object's pose and holder."""

    q: tuple[np.ndarray, ...]
    """Per arm, (B, n_r) joint positions."""
    object_poses: np.ndarray | None = None
    """(B, M, 4, 4) object poses; None means every object at its initial pose."""
    holder: np.ndarray | None = None
    """(B, M) index of the arm holding each object, -1 when it rests; None means all rest."""

    @property
    def size(self) -> int:
        return int(self.q[0].shape[0])


@dataclass(frozen=True)
class _Geometry:
    owner: str  # 'robot' | 'static' | 'object'
    index: int  # arm, obstacle or object index
    link: int  # link index for robot geometries, else -1
    origin: np.ndarray  # (4, 4) in link frame (robot) / object frame / world (static)
    name: str
    fcl_object: fcl.CollisionObject
    half: np.ndarray | None = None  # boxes: (3,) half extents actually checked


class _PairTable:
    """Candidate geometry pairs of one class, with their sphere pairs for stage 1b."""

    def __init__(self, kind_ids, a, b, sphere_a, sphere_b, starts, counts):
        self.kind_ids = np.asarray(kind_ids, np.int64)
        self.a = np.asarray(a, np.int64)
        self.b = np.asarray(b, np.int64)
        self.sphere_a = np.asarray(sphere_a, np.int64)
        self.sphere_b = np.asarray(sphere_b, np.int64)
        self.starts = np.asarray(starts, np.int64)
        self.counts = np.asarray(counts, np.int64)

    def subset(self, keep: np.ndarray) -> _PairTable:
        sa, sb, starts, counts = [], [], [], []
        pos = 0
        for p in np.flatnonzero(keep):
            s, c = self.starts[p], self.counts[p]
            sa.append(self.sphere_a[s : s + c])
            sb.append(self.sphere_b[s : s + c])
            starts.append(pos)
            counts.append(c)
            pos += c
        cat = (lambda xs: np.concatenate(xs) if xs else np.zeros(0, np.int64))
        return _PairTable(self.kind_ids[keep], self.a[keep], self.b[keep], cat(sa), cat(sb), starts, counts)

    def __len__(self) -> int:
        return len(self.a)


class CollisionChecker:
    """Checks batches of world states of one `Scene`.

    Call `check` for a verdict per state, `contacts` to name the colliding pairs,
    `check_arm` to test one arm against the others at the same instants, and
    `check_motion` for a straight joint-space motion of one arm.
    """

    def __init__(self, scene: Scene):
        self.scene = scene
        self._request = fcl.CollisionRequest()
        geoms: list[_Geometry] = []
        sph_geom, sph_link, sph_centre, sph_radius, sph_arm, sph_inner = [], [], [], [], [], []
        gb_centre, gb_radius = [], []  # bounding sphere per robot geometry, link frame
        self._moving = [a.model.moving_links() for a in scene.arms]
        for r, arm in enumerate(scene.arms):
            for shape in arm.model.shapes:
                c, rad = cover(shape.kind, shape.size, shape.vertices)
                inner = inner_radii(shape.kind, shape.size, c)
                c_link = c @ shape.origin[:3, :3].T + shape.origin[:3, 3]
                g = len(geoms)
                half = np.asarray(shape.size, float) / 2 if shape.kind == "box" else None
                geoms.append(
                    _Geometry("robot", r, shape.link, shape.origin,
                              f"{arm.name}:{arm.model.link_names[shape.link]}", _fcl_object(shape), half)
                )
                for k in range(len(rad)):
                    sph_geom.append(g)
                    sph_link.append(shape.link)
                    sph_centre.append(c_link[k])
                    sph_radius.append(rad[k])
                    sph_inner.append(inner[k])
                    sph_arm.append(r)
                bc, br = bounding_sphere(c_link, rad)
                gb_centre.append(bc)
                gb_radius.append(br)
        n_robot_geoms = len(geoms)
        for k, box in enumerate(scene.obstacles):
            geoms.append(_Geometry("static", k, -1, box.pose, box.name,
                                   _fcl_box(np.asarray(box.size, float)), np.asarray(box.size, float) / 2))
        for m, obj in enumerate(scene.objects):
            size = np.maximum(np.asarray(obj.size, float) - 2 * OBJECT_MARGIN_M, 1e-4)
            geoms.append(_Geometry("object", m, -1, np.eye(4), obj.name, _fcl_box(size), size / 2))
        self._geoms = geoms
        self._n_robot_geoms = n_robot_geoms
        self._static_ids = np.array([g for g in range(len(geoms)) if geoms[g].owner == "static"], np.int64)
        self._object_ids = np.array([g for g in range(len(geoms)) if geoms[g].owner == "object"], np.int64)

        self._sph_geom = np.array(sph_geom, np.int64)
        self._sph_link = np.array(sph_link, np.int64)
        self._sph_centre = np.array(sph_centre, float).reshape(-1, 3)
        self._sph_radius = np.array(sph_radius, float)
        self._sph_inner = np.array(sph_inner, float)
        self._sph_arm = np.array(sph_arm, np.int64)
        self._gb_centre = np.array(gb_centre, float).reshape(-1, 3)
        self._gb_radius = np.array(gb_radius, float)
        self._geom_arm = np.array([g.index for g in geoms[:n_robot_geoms]], np.int64)
        self._geom_link = np.array([g.link for g in geoms[:n_robot_geoms]], np.int64)

        self._touch = [set(a.touch_links) for a in scene.arms]
        self._obj_radius = (
            np.array([float(np.linalg.norm(geoms[g].half)) + 1e-4 for g in self._object_ids])
            if len(self._object_ids)
            else np.zeros(0)
        )

        self._geom_index = np.array([g.index for g in geoms], np.int64)
        self._geom_touch = np.array([g.link in self._touch[g.index] for g in geoms[:n_robot_geoms]], bool)
        self._geoms_by_link = _group_by_link(self._geom_arm, self._geom_link)
        self._spheres_by_link = _group_by_link(self._sph_arm, self._sph_link)
        self._tables = self._build_tables()
        self._focus_cache: dict[int | None, dict[str, _PairTable]] = {None: self._tables}

    # ------------------------------------------------------------------ pair tables
    def _spheres_of(self, g: int) -> np.ndarray:
        return np.flatnonzero(self._sph_geom == g)

    def _build_tables(self) -> dict[str, _PairTable]:
        arms = self.scene.arms
        G = self._n_robot_geoms
        ss = ([], [], [], [], [], [], [])  # kind, a, b, sa, sb, starts, counts
        for ga in range(G):
            for gb in range(ga + 1, G):
                ra, rb = self._geom_arm[ga], self._geom_arm[gb]
                la, lb = self._geom_link[ga], self._geom_link[gb]
                if ra == rb:
                    if la == lb or (min(la, lb), max(la, lb)) in arms[ra].model.disabled_pairs:
                        continue
                    kind = 0
                else:
                    if not self._moving[ra][la] and not self._moving[rb][lb]:
                        continue
                    kind = 1
                A, B = np.meshgrid(self._spheres_of(ga), self._spheres_of(gb), indexing="ij")
                _append_pair(ss, kind, ga, gb, A.ravel(), B.ravel())
        sb = ([], [], [], [], [], [], [])
        so = ([], [], [], [], [], [], [])
        for g in range(G):
            if not self._moving[self._geom_arm[g]][self._geom_link[g]]:
                continue  # welded to the table: checked once when the scene is designed, not per state
            s = self._spheres_of(g)
            for k in self._static_ids:
                _append_pair(sb, 2, g, int(k), s, np.full(len(s), int(k)))
        for g in range(G):
            s = self._spheres_of(g)
            for k in self._object_ids:
                _append_pair(so, 3, g, int(k), s, np.full(len(s), int(k)))
        oe = ([], [], [], [], [], [], [])
        for k in self._object_ids:
            for j in self._static_ids:
                _append_pair(oe, 4, int(k), int(j), [], [])
        oo = ([], [], [], [], [], [], [])
        for i, k in enumerate(self._object_ids):
            for j in self._object_ids[i + 1 :]:
                _append_pair(oo, 5, int(k), int(j), [], [])
        return {name: _PairTable(*t) for name, t in
                (("ss", ss), ("sb", sb), ("so", so), ("oe", oe), ("oo", oo))}

    def _tables_for(self, focus: int | None) -> dict[str, _PairTable]:
        if focus not in self._focus_cache:
            t = self._tables
            ga = self._geom_arm
            out = {
                "ss": t["ss"].subset((ga[t["ss"].a] == focus) | (ga[t["ss"].b] == focus)),
                "sb": t["sb"].subset(ga[t["sb"].a] == focus),
                # other arms vs objects stay: an object carried by the focus arm may hit them
                "so": t["so"],
                "oe": t["oe"],
                "oo": t["oo"],
            }
            self._focus_cache[focus] = out
        return self._focus_cache[focus]

    # ------------------------------------------------------------------ public API
    def check(self, batch: WorldBatch, *, focus: int | None = None, broad_phase: bool = True) -> np.ndarray:
        """(B,) bool, True where the state is in collision.

        Args:
            focus: only pairs that involve this arm (or an object it holds) are checked; the
                others are assumed checked already (the space-time planner's case).
            broad_phase: False sends every candidate pair to FCL (for benchmarks and tests).
        """
        hit = np.zeros(batch.size, dtype=bool)
        for lo, part in _chunks(batch):
            self._run(part, focus, broad_phase, hit[lo : lo + part.size], None)
        return hit

    def contacts(self, batch: WorldBatch, *, focus: int | None = None) -> list[Contact]:
        """Every colliding pair of every state, named (one entry per state and pair of names)."""
        out: list[Contact] = []
        for lo, part in _chunks(batch):
            found: list[Contact] = []
            self._run(part, focus, True, np.zeros(part.size, dtype=bool), found)
            out.extend(Contact(c.state + lo, c.kind, c.a, c.b) for c in found)
        return list(dict.fromkeys(out))

    def check_arm(self, arm: int, q: np.ndarray, others: Sequence[np.ndarray] | None = None, *,
                  object_poses: np.ndarray | None = None, holder: np.ndarray | None = None) -> np.ndarray:
        """Check arm `arm` at configurations q (B, n) against the other arms at the same instants.

        Args:
            others: per arm, (B, n_r) or (n_r,) configurations (the entry for `arm` is ignored);
                None puts every other arm at its rest pose.
        Returns:
            (B,) bool collision flags.
        """
        q = np.atleast_2d(np.asarray(q, float))
        B = q.shape[0]
        qs = []
        for r, a in enumerate(self.scene.arms):
            if r == arm:
                qs.append(q)
            else:
                v = a.rest if others is None else np.asarray(others[r], float)
                qs.append(np.broadcast_to(v, (B, a.model.dof)) if v.ndim == 1 else v)
        return self.check(WorldBatch(tuple(qs), object_poses, holder), focus=arm)

    def check_motion(self, arm: int, q_from: np.ndarray, q_to: np.ndarray, *, resolution_rad: float = 0.02,
                     others: Sequence[np.ndarray] | Callable[[np.ndarray], Sequence[np.ndarray]] | None = None,
                     object_poses: np.ndarray | None = None, holder: np.ndarray | None = None) -> bool:
        """True if the straight joint-space motion q_from -> q_to of one arm is collision-free.

        The motion is sampled so no joint moves more than `resolution_rad` between samples;
        q_from itself is not checked (the caller has). `others` is either fixed configurations
        or a function of the motion fractions s (K,) returning (K, n_r) per arm - how the
        space-time planner puts the other arms where they are at each instant.
        """
        q, _, s = _motion_samples(q_from, q_to, resolution_rad)
        o = others(s) if callable(others) else others
        return not bool(np.any(self.check_arm(arm, q, o, object_poses=object_poses, holder=holder)))

    def check_motions(self, arm: int, q_from: np.ndarray, q_to: np.ndarray, *, resolution_rad: float = 0.02,
                      others: Sequence[np.ndarray] | None = None) -> np.ndarray:
        """Many straight motions of one arm in one batched call (what a planner's extend step needs).

        Args:
            q_from, q_to: (E, n) motion endpoints; q_from itself is not checked.
            others: per arm, fixed (n_r,) configurations of the other arms (None: at rest).
        Returns:
            (E,) bool, True where the motion is collision-free.
        """
        q, edge, _ = _motion_samples(q_from, q_to, resolution_rad)
        hit = self.check_arm(arm, q, others)
        blocked = np.zeros(len(np.atleast_2d(q_from)), dtype=bool)
        np.logical_or.at(blocked, edge, hit)
        return ~blocked

    def check_configuration(self, configs: Sequence[np.ndarray]) -> list[Contact]:
        """Contacts of one full-scene state (one configuration per arm, objects at rest)."""
        return self.contacts(WorldBatch(tuple(np.atleast_2d(np.asarray(c, float)) for c in configs)))

    # ------------------------------------------------------------------ internals
    def _dense_masks(self, focus):
        """Per focus: (G, G) pair ids of the self/robot-robot table (-1: not a candidate),
        (G, K) ids of the robot-static table, (G, M) ids of the robot-object table."""
        key = ("dense", focus)
        if key not in self._focus_cache:
            t = self._tables_for(focus)
            G, K, M = self._n_robot_geoms, len(self._static_ids), len(self._object_ids)
            ss = np.full((G, G), -1, np.int64)
            ss[t["ss"].a, t["ss"].b] = np.arange(len(t["ss"]))
            sb = np.full((G, max(K, 1)), -1, np.int64)
            if K:
                col = np.searchsorted(self._static_ids, t["sb"].b)
                sb[t["sb"].a, col] = np.arange(len(t["sb"]))
            so = np.full((G, max(M, 1)), -1, np.int64)
            if M:
                col = np.searchsorted(self._object_ids, t["so"].b)
                so[t["so"].a, col] = np.arange(len(t["so"]))
            # squared contact distance of each candidate pair, -1 where the pair is not checked
            r = self._gb_radius
            ss_thr = np.where(ss >= 0, (r[:, None] + r[None, :]) ** 2, -1.0)
            self._focus_cache[key] = (ss, sb, so, ss_thr)
        return self._focus_cache[key]

    def _run(self, batch: WorldBatch, focus, broad_phase, hit, contacts):
        B = batch.size
        arms = self.scene.arms
        link_poses = [a.fk(batch.q[r]) for r, a in enumerate(arms)]  # (B, L_r, 4, 4) each
        M = len(self.scene.objects)
        if M:
            obj_pose = batch.object_poses if batch.object_poses is not None else np.broadcast_to(
                np.stack([o.pose for o in self.scene.objects]), (B, M, 4, 4))
            holder = batch.holder if batch.holder is not None else np.full((B, M), -1, np.int64)
        else:
            obj_pose = holder = None
        tables = self._tables_for(focus)
        if broad_phase:
            level1 = self._level1(link_poses, obj_pose, holder, focus, tables)
        else:
            level1 = {name: tuple(np.nonzero(np.ones((B, len(t)), bool))) for name, t in tables.items() if len(t)}
        sphere_cache = {}
        candidates = []  # (state idx array, table, pair idx array)
        for name, (b_idx, p_idx) in level1.items():
            t = tables[name]
            if len(b_idx) and name in ("so", "oe", "oo"):
                keep = self._active_at(name, t, b_idx, p_idx, holder, focus)
                b_idx, p_idx = b_idx[keep], p_idx[keep]
            if len(b_idx) and broad_phase and name in ("ss", "sb", "so"):
                b_idx, p_idx, certain = self._level2(name, t, b_idx, p_idx, link_poses, obj_pose, sphere_cache)
                # inner spheres overlap: a proven collision, no FCL call needed
                hit[b_idx[certain]] = True
                if contacts is not None:
                    for b, p in zip(b_idx[certain].tolist(), p_idx[certain].tolist()):
                        contacts.append(
                            Contact(b, KINDS[t.kind_ids[p]], self._geoms[t.a[p]].name, self._geoms[t.b[p]].name)
                        )
                b_idx, p_idx = b_idx[~certain], p_idx[~certain]
            if len(b_idx):
                candidates.append((b_idx, t, p_idx))
        if not candidates:
            return
        b_all = np.concatenate([c[0] for c in candidates])
        order = np.argsort(b_all, kind="stable")
        table_of = np.concatenate([np.full(len(c[0]), i) for i, c in enumerate(candidates)])[order]
        pair_of = np.concatenate([c[2] for c in candidates])[order]
        b_all = b_all[order]
        for b, ti, p in zip(b_all.tolist(), table_of.tolist(), pair_of.tolist()):
            if hit[b] and contacts is None:
                continue
            t = candidates[ti][1]
            ga, gb = int(t.a[p]), int(t.b[p])
            if self._narrow(ga, gb, b, link_poses, obj_pose):
                hit[b] = True
                if contacts is not None:
                    contacts.append(Contact(b, KINDS[t.kind_ids[p]], self._geoms[ga].name, self._geoms[gb].name))

    @staticmethod
    def _link_points(link_poses, groups, local: np.ndarray, states=slice(None)) -> np.ndarray:
        """World positions (B', K, 3) of points fixed to links, for some or all states.

        Args:
            groups: [(arm, link, indices)] from `_group_by_link`.
            local: (K, 3) points in their link frames.
        """
        first = link_poses[0][states]
        out = np.empty((first.shape[0], len(local), 3))
        for r, l, idx in groups:
            P = link_poses[r][states, l]
            out[:, idx] = (P[:, None, :3, :3] @ local[idx][None, :, :, None])[..., 0] + P[:, None, :3, 3]
        return out

    def _level1(self, link_poses, obj_pose, holder, focus, tables):
        """Geometry bounding spheres against each other and against boxes, dense over the
        batch: returns per table the (state, pair) candidates that were not cleared."""
        ss_id, sb_id, so_id, ss_thr = self._dense_masks(focus)
        C = self._link_points(link_poses, self._geoms_by_link, self._gb_centre)
        out = {}
        if len(tables["ss"]):
            sq = np.einsum("bgi,bgi->bg", C, C)
            d2 = C @ np.swapaxes(C, 1, 2)
            d2 *= -2.0
            d2 += sq[:, :, None]
            d2 += sq[:, None, :]
            b_idx, ga, gb = np.nonzero(d2 < ss_thr)
            out["ss"] = (b_idx, ss_id[ga, gb])
        r = self._gb_radius
        if len(tables["sb"]):
            parts = []
            for k, g_static in enumerate(self._static_ids):
                geo = self._geoms[g_static]
                near = (_points_box_d2(C, geo.origin[:3, :3], geo.origin[:3, 3], geo.half) < r * r) & (sb_id[:, k] >= 0)
                b_idx, g = np.nonzero(near)
                parts.append((b_idx, sb_id[g, k]))
            out["sb"] = _cat(parts)
        if len(tables["so"]):
            parts = []
            for k, g_obj in enumerate(self._object_ids):
                P = obj_pose[:, self._geoms[g_obj].index]
                d2 = _points_box_d2(C, P[:, :3, :3], P[:, None, :3, 3], self._geoms[g_obj].half)
                near = (d2 < r * r) & (so_id[:, k] >= 0)
                b_idx, g = np.nonzero(near)
                parts.append((b_idx, so_id[g, k]))
            out["so"] = _cat(parts)
        B = C.shape[0]
        for name in ("oe", "oo"):
            t = tables[name]
            if not len(t):
                continue
            b_idx, p_idx = np.nonzero(np.ones((B, len(t)), bool))
            # pairs of resting objects are never checked: drop them before any geometry
            keep = self._active_at(name, t, b_idx, p_idx, holder, focus)
            b_idx, p_idx = b_idx[keep], p_idx[keep]
            if name == "oe":
                R, c, h = self._box_frames(t.b[p_idx], b_idx, obj_pose)
                oc, orad = self._object_spheres(t.a[p_idx], b_idx, obj_pose)
                near = _sphere_box(oc, orad, R, c, h)
            else:
                ca, ra = self._object_spheres(t.a[p_idx], b_idx, obj_pose)
                cb, rb = self._object_spheres(t.b[p_idx], b_idx, obj_pose)
                d = ca - cb
                near = np.einsum("ij,ij->i", d, d) < (ra + rb) ** 2
            out[name] = (b_idx[near], p_idx[near])
        return out

    def _active_at(self, name, t, b_idx, p_idx, holder, focus) -> np.ndarray:
        """Which (state, pair) candidates apply, given who holds which object in that state."""
        if name == "so":
            arm = self._geom_arm[t.a[p_idx]]
            obj = self._geom_index[t.b[p_idx]]
            h = holder[b_idx, obj]
            active = ~((h == arm) & self._geom_touch[t.a[p_idx]])
            if focus is not None:
                active &= (arm == focus) | (h == focus)
            return active
        ha = holder[b_idx, self._geom_index[t.a[p_idx]]]
        if name == "oe":
            return (ha == focus) if focus is not None else (ha >= 0)
        hb = holder[b_idx, self._geom_index[t.b[p_idx]]]
        if focus is not None:
            return (ha == focus) | (hb == focus)
        return (ha >= 0) | (hb >= 0)

    def _level2(self, name, t, b_idx, p_idx, link_poses, obj_pose, cache):
        """The geometries' own spheres, for the candidates whose bounding spheres met."""
        counts = t.counts[p_idx]
        rep = np.repeat(np.arange(len(b_idx)), counts)
        first = np.cumsum(counts) - counts
        offs = t.starts[p_idx][rep] + (np.arange(len(rep)) - first[rep])
        b_sub, b_local = np.unique(b_idx, return_inverse=True)
        key = b_sub.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = self._link_points(link_poses, self._spheres_by_link, self._sph_centre, b_sub)
        W = cache[key]
        sa, bs = t.sphere_a[offs], b_local[rep]
        if name == "ss":
            sb = t.sphere_b[offs]
            d = W[bs, sa] - W[bs, sb]
            d2 = np.einsum("ij,ij->i", d, d)
            rr = self._sph_radius[sa] + self._sph_radius[sb]
            ov = d2 < rr * rr
            ri = self._sph_inner[sa] + self._sph_inner[sb]
            sure = d2 < ri * ri
        else:
            R, c, h = self._box_frames(t.sphere_b[offs], b_idx[rep], obj_pose)
            d2 = _sphere_box_d2(W[bs, sa], R, c, h)
            ov = d2 < self._sph_radius[sa] ** 2
            sure = d2 < self._sph_inner[sa] ** 2
        keep = np.zeros(len(b_idx), dtype=bool)
        np.logical_or.at(keep, rep, ov)
        certain = np.zeros(len(b_idx), dtype=bool)
        np.logical_or.at(certain, rep, sure)
        return b_idx[keep], p_idx[keep], certain[keep]

    def _box_frames(self, geom_ids, b_idx, obj_pose):
        """Rotation (N, 3, 3), centre (N, 3) and half extents (N, 3) of boxes (static or object)."""
        N = len(geom_ids)
        R = np.empty((N, 3, 3))
        c = np.empty((N, 3))
        h = np.empty((N, 3))
        for g in np.unique(geom_ids):
            sel = geom_ids == g
            geo = self._geoms[g]
            h[sel] = geo.half
            if geo.owner == "static":
                R[sel] = geo.origin[:3, :3]
                c[sel] = geo.origin[:3, 3]
            else:
                P = obj_pose[b_idx[sel], geo.index]
                R[sel] = P[:, :3, :3]
                c[sel] = P[:, :3, 3]
        return R, c, h

    def _object_spheres(self, geom_ids, b_idx, obj_pose):
        m = self._geom_index[geom_ids]
        return obj_pose[b_idx, m, :3, 3], self._obj_radius[m]

    def _pose_of(self, g: int, b: int, link_poses, obj_pose) -> np.ndarray:
        geo = self._geoms[g]
        if geo.owner == "robot":
            return link_poses[geo.index][b, geo.link] @ geo.origin
        if geo.owner == "object":
            return obj_pose[b, geo.index]
        return geo.origin

    def _narrow(self, ga, gb, b, link_poses, obj_pose) -> bool:
        oa, ob = self._geoms[ga].fcl_object, self._geoms[gb].fcl_object
        Ta = self._pose_of(ga, b, link_poses, obj_pose)
        Tb = self._pose_of(gb, b, link_poses, obj_pose)
        oa.setTransform(fcl.Transform(Ta[:3, :3], Ta[:3, 3]))
        ob.setTransform(fcl.Transform(Tb[:3, :3], Tb[:3, 3]))
        return fcl.collide(oa, ob, self._request, fcl.CollisionResult()) > 0


def _motion_samples(q_from, q_to, resolution_rad):
    """Samples of straight motions so no joint moves more than `resolution_rad` between them.

    Args:
        q_from, q_to: (n,) or (E, n) endpoints; the start itself is not sampled.
    Returns:
        q (K, n) samples, edge (K,) index of each sample's motion, s (K,) fraction along it.
    """
    q_from, q_to = np.atleast_2d(np.asarray(q_from, float)), np.atleast_2d(np.asarray(q_to, float))
    steps = np.maximum(1, np.ceil(np.max(np.abs(q_to - q_from), axis=1) / resolution_rad - 1e-9).astype(np.int64))
    edge = np.repeat(np.arange(len(steps)), steps)
    k = np.arange(len(edge)) - np.repeat(np.cumsum(steps) - steps, steps) + 1
    s = k / steps[edge]
    return q_from[edge] + s[:, None] * (q_to[edge] - q_from[edge]), edge, s


CHUNK_STATES = 512
"""States per internal batch, so the dense first level stays in cache (measured on grid-2:
15.4 us per state in chunks of 512, 18.9 us in one batch of 2,000)."""


def _chunks(batch: WorldBatch):
    """(offset, sub-batch) slices of at most CHUNK_STATES states."""
    n = batch.size
    if n <= CHUNK_STATES:
        yield 0, batch
        return
    for lo in range(0, n, CHUNK_STATES):
        sl = slice(lo, lo + CHUNK_STATES)
        yield lo, WorldBatch(tuple(q[sl] for q in batch.q),
                             None if batch.object_poses is None else batch.object_poses[sl],
                             None if batch.holder is None else batch.holder[sl])


def _group_by_link(arm_of: np.ndarray, link_of: np.ndarray) -> list[tuple[int, int, np.ndarray]]:
    """[(arm, link, indices)] so world positions are computed one link at a time."""
    keys = sorted(set(zip(arm_of.tolist(), link_of.tolist())))
    return [(r, l, np.flatnonzero((arm_of == r) & (link_of == l))) for r, l in keys]


def _cat(parts):
    if not parts:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def _append_pair(table, kind, a, b, sa, sb):
    kinds, A, Bs, SA, SB, starts, counts = table
    kinds.append(kind)
    A.append(a)
    Bs.append(b)
    starts.append(len(SA))
    counts.append(len(sa))
    SA.extend(int(x) for x in sa)
    SB.extend(int(x) for x in sb)


def _points_box_d2(points, R, c, h) -> np.ndarray:
    """(B, G) squared distances from points (B, G, 3) to one box per state or one for all:
    rotation R (3, 3) or (B, 3, 3), centre c (3,) or (B, 1, 3), half extents h (3,)."""
    excess = np.maximum(np.abs((points - c) @ R) - h, 0.0)
    return np.einsum("bgi,bgi->bg", excess, excess)


def _sphere_box_d2(centres, R, c, h) -> np.ndarray:
    """(N,) squared distance from points (N, 3) to oriented boxes: rotation R (N, 3, 3), centre c, half h."""
    local = np.einsum("nij,ni->nj", R, centres - c)
    excess = np.maximum(np.abs(local) - h, 0.0)
    return np.einsum("ij,ij->i", excess, excess)


def _sphere_box(centres, radii, R, c, h) -> np.ndarray:
    """(N,) bool: spheres (N, 3), (N,) overlap the oriented boxes."""
    return _sphere_box_d2(centres, R, c, h) < radii * radii


def _fcl_box(size: np.ndarray) -> fcl.CollisionObject:
    return fcl.CollisionObject(fcl.Box(*size.tolist()))


def _fcl_object(shape) -> fcl.CollisionObject:
    if shape.kind == "box":
        return fcl.CollisionObject(fcl.Box(*shape.size))
    if shape.kind == "cylinder":
        return fcl.CollisionObject(fcl.Cylinder(shape.size[0], shape.size[1]))
    if shape.kind == "sphere":
        return fcl.CollisionObject(fcl.Sphere(shape.size[0]))
    faces = np.hstack([np.full((len(shape.faces), 1), 3), shape.faces]).ravel()
    return fcl.CollisionObject(fcl.Convex(shape.vertices, len(shape.faces), faces))
