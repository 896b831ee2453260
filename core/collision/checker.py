"""Collision checking for a scene of several arms, static boxes and movable objects.

Two stages, so that the common, clearly free state never reaches FCL:

1. a batched numpy broad phase on conservative sphere covers (geometry bounding spheres
   first, then the geometry's own spheres; boxes are tested exactly as oriented boxes);
2. python-fcl on the pairs the broad phase could not clear, one state at a time, stopping at
   the first collision of a state.

The broad phase may say "maybe", never "free" where FCL says "collision" (tests check this).

With a clearance c, "free" means every pair is at least c apart (links of one arm: apart),
the spheres and boxes of the broad phase grown by c and FCL asked for the distance; the
pairs of a designed contact (`core.model.contacts`) can be exempted per call. `distances`
gives the exact distance of every pair nearer than a given margin: what the certified
motion checks (`core.collision.certify`) are built on.
"""
from __future__ import annotations

from collections.abc import Sequence

import fcl
import numpy as np

from core.collision.batch import CHUNK_STATES, NO_EXEMPT, Contact, Exempt, NearPairs, WorldBatch, _chunks
from core.collision.model import KIND, KINDS, CollisionModel, PairTable
from core.collision.sphere_levels import GAP_TOL_M, SphereLevels, box_gap, sphere_box_d2
from core.model.scene import Scene

__all__ = ["CHUNK_STATES", "KINDS", "NO_EXEMPT", "CollisionChecker", "CollisionModel", "Contact", "Exempt", "NearPairs",
           "WorldBatch"]


class CollisionChecker(SphereLevels):
    """Checks batches of world states of one `Scene`.

    Call `check` for a verdict per state, `contacts` to name the colliding pairs,
    `check_arm` to test one arm against the others at the same instants (straight
    joint-space motions: `core.collision.joint_motions`; timed motions among moving arms:
    `core.collision.worlds`), and `distances` for the exact distances of the pairs that come
    near (the certified checks: `core.collision.certify`).
    """

    def __init__(self, scene: Scene, *, compiled: bool = True, clearance_m: float = 0.0):
        """
        Args:
            compiled: the first level's compiled loops (`core.collision.kernels`); False
                runs the numpy reference (the benchmark's baseline, the tests' oracle).
            clearance_m: how far apart every pair must stay to count as free [m] (links of
                one arm: apart); 0 is plain collision checking.
        """
        if not clearance_m >= 0:
            raise ValueError(f"the clearance must be at least 0, got {clearance_m}")
        self.scene = scene
        self.compiled = compiled
        self.clearance_m = float(clearance_m)
        self.model = CollisionModel.from_scene(scene)
        self._request = fcl.CollisionRequest()
        self._dist_request = fcl.DistanceRequest()
        self._cache: dict = {}
        self._posed_for: tuple = (None, None, {})
        """The poses the FCL objects were last set from, and per geometry the state."""

    def __reduce__(self):
        # FCL objects do not pickle: a checker travels as its scene and is rebuilt (Ray workers)
        return (_rebuild, (self.scene, self.compiled, self.clearance_m))

    def with_clearance(self, clearance_m: float) -> CollisionChecker:
        """The same scene checked with another clearance (this one if it is the same; built
        once per clearance)."""
        c = float(clearance_m)
        if c == self.clearance_m:
            return self
        key = ("sibling", c)
        if key not in self._cache:
            self._cache[key] = CollisionChecker(self.scene, compiled=self.compiled, clearance_m=c)
        return self._cache[key]

    # ------------------------------------------------------------------ designed contacts
    def exempt_pairs(self, *, arm: int | None = None, links: tuple[int, ...] = (), obj: int | None = None,
                     target: tuple[str, int]) -> Exempt:
        """The geometry pairs of one designed contact (`core.model.contacts`): links `links`
        of arm `arm` (or object `obj`) against `target`, ('static', k) or ('object', m)."""
        m = self.model
        kind, k = target
        tgt = int(m.static_ids[k]) if kind == "static" else int(m.object_ids[k])
        if obj is not None:
            mine = [int(m.object_ids[obj])]
        else:
            mine = [g for g in range(m.n_robot_geoms) if m.geom_arm[g] == arm and m.geom_link[g] in links]
        return frozenset((min(g, tgt), max(g, tgt)) for g in mine if g != tgt)


    # ------------------------------------------------------------------ public API
    def check(self, batch: WorldBatch, *, focus: int | None = None, broad_phase: bool = True,
              exempt: Exempt = NO_EXEMPT) -> np.ndarray:
        """(B,) bool, True where the state is in collision (or closer than the clearance).

        Args:
            focus: only pairs that involve this arm (or an object it holds) are checked; the
                others are assumed checked already (the space-time planner's case).
            broad_phase: False sends every candidate pair to FCL (for benchmarks and tests).
            exempt: pairs of designed contacts in force, left unchecked.
        """
        hit = np.zeros(batch.size, dtype=bool)
        for lo, part in _chunks(batch):
            self._run(part, focus, exempt, broad_phase, hit[lo : lo + part.size], None)
        return hit

    def contacts(self, batch: WorldBatch, *, focus: int | None = None, exempt: Exempt = NO_EXEMPT,
                 once: bool = False) -> list[Contact]:
        """Every colliding (or too near) pair of every state, named (one entry per state and
        pair of names).

        Args:
            once: name each pair of names once, at one state where it is found, without its
                distance: what is in the way along many states, for a fraction of the
                narrow-phase calls (a pair already named is not measured again)."""
        out: list[Contact] = []
        named: set | None = set() if once else None
        for lo, part in _chunks(batch):
            found: list[Contact] = []
            self._run(part, focus, exempt, True, np.zeros(part.size, dtype=bool), found, named)
            out.extend(Contact(c.state + lo, c.kind, c.a, c.b, c.distance_m) for c in found)
        return list(dict.fromkeys(out))

    def distances(self, batch: WorldBatch, *, within_m: float, focus: int | None = None,
                  exempt: Exempt = NO_EXEMPT) -> NearPairs:
        """Every pair that may be nearer than `within_m` in some state, with a lower bound
        on its distance from the sphere covers (they contain the shapes; -1 where inner
        spheres prove a collision). A pair not listed is at least `within_m` apart in that
        state. `pair_distances` gives the exact distances where the bound is not enough."""
        parts = []
        for lo, part in _chunks(batch):
            p = self._near(part, focus, exempt, float(within_m))
            parts.append(NearPairs(p.state + lo, p.a, p.b, p.distance, p.required, p.contact))
        return NearPairs(*(np.concatenate([getattr(p, f) for p in parts]) for f in
                           ("state", "a", "b", "distance", "required", "contact")))

    def pair_distances(self, batch: WorldBatch, state: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(P,) exact distances [m] of geometry pairs (a[p], b[p]) in states state[p] of the
        batch (at most 0 where they collide)."""
        link_poses = batch.poses(self.scene)  # (B, L_r, 4, 4) per arm
        obj_pose = self._object_poses(batch)[0]
        return np.array([self._distance(int(x), int(y), int(s), link_poses, obj_pose)
                         for s, x, y in zip(state, a, b)], float)

    def check_arm(self, arm: int, q: np.ndarray, others: Sequence[np.ndarray] | None = None, *,
                  object_poses: np.ndarray | None = None, holder: np.ndarray | None = None,
                  exempt: Exempt = NO_EXEMPT) -> np.ndarray:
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
        return self.check(WorldBatch(tuple(qs), object_poses, holder), focus=arm, exempt=exempt)

    def check_configuration(self, configs: Sequence[np.ndarray]) -> list[Contact]:
        """Contacts of one full-scene state (one configuration per arm, objects at rest)."""
        return self.contacts(WorldBatch(tuple(np.atleast_2d(np.asarray(c, float)) for c in configs)))

    # ------------------------------------------------------------------ internals


    def _near(self, batch: WorldBatch, focus, exempt, within: float) -> NearPairs:
        """`distances` of one chunk: the first level at `within`, then per candidate the
        smallest gap between its spheres (or its bounding sphere and a box)."""
        link_poses = batch.poses(self.scene)  # (B, L_r, 4, 4) per arm
        obj_pose, holder = self._object_poses(batch)
        tables = self._tables_for(focus, exempt)
        level1 = self._level1(link_poses, obj_pose, holder, focus, exempt, tables, within)
        cache: dict = {}
        st, ga, gb, dist, req, sure = [], [], [], [], [], []
        for name, (b_idx, p_idx) in level1.items():
            t = tables[name]
            if len(b_idx) and name in ("arm-object", "object-static", "object-object"):
                keep = self._active_at(name, t, b_idx, p_idx, holder, focus)
                b_idx, p_idx = b_idx[keep], p_idx[keep]
            if not len(b_idx):
                continue
            d, c = self._gaps(name, t, b_idx, p_idx, link_poses, obj_pose, cache)
            near = d < within
            st.append(b_idx[near])
            ga.append(np.minimum(t.a, t.b)[p_idx][near])
            gb.append(np.maximum(t.a, t.b)[p_idx][near])
            dist.append(d[near])
            req.append(self._required(t, p_idx)[near])
            sure.append(c[near])
        cat = (lambda xs, dt: np.concatenate(xs).astype(dt) if xs else np.zeros(0, dt))
        return NearPairs(cat(st, np.int64), cat(ga, np.int64), cat(gb, np.int64), cat(dist, float), cat(req, float),
                         cat(sure, bool))

    def _gaps(self, name, t, b_idx, p_idx, link_poses, obj_pose, cache) -> tuple[np.ndarray, np.ndarray]:
        """(C,) lower bounds on the distances of candidates (state b_idx, pair p_idx of table
        t): the smallest gap between the pair's covering spheres, or for two boxes (objects,
        static boxes, box-shaped links) the larger of that and their box gap (less
        `GAP_TOL_M`, as FCL's distances are less theirs); and (C,) whether spheres inside both
        shapes overlap (a proven contact)."""
        if name in ("object-static", "object-object"):
            Ra, ca, ha = self._box_frames(t.a[p_idx], b_idx, obj_pose)  # an object's box centre is its sphere's
            Rb, cb, hb = self._box_frames(t.b[p_idx], b_idx, obj_pose)
            radius = self.model.object_radius[self.model.geom_index[t.a[p_idx]]]
            if name == "object-static":
                sphere = np.sqrt(sphere_box_d2(ca, Rb, cb, hb)) - radius
            else:
                sphere = np.linalg.norm(ca - cb, axis=1) - radius - self.model.object_radius[
                    self.model.geom_index[t.b[p_idx]]]
            return np.maximum(sphere, box_gap(Ra, ca, ha, Rb, cb, hb) - GAP_TOL_M), np.zeros(len(b_idx), bool)
        rep, offs, W, sa, bs = self._sphere_pairs(t, b_idx, p_idx, link_poses, cache)
        if name == "arm-arm":
            sb = t.sphere_b[offs]
            d = np.linalg.norm(W[bs, sa] - W[bs, sb], axis=1)
            gap = d - self.model.sphere_radius[sa] - self.model.sphere_radius[sb]
            ia, ib = self.model.sphere_inner[sa], self.model.sphere_inner[sb]
            sure = (ia > 0) & (ib > 0) & (d < ia + ib)
        else:
            R, c, h = self._box_frames(t.sphere_b[offs], b_idx[rep], obj_pose)
            d = np.sqrt(sphere_box_d2(W[bs, sa], R, c, h))
            gap = d - self.model.sphere_radius[sa]
            sure = (self.model.sphere_inner[sa] > 0) & (d < self.model.sphere_inner[sa])
        out = np.full(len(b_idx), np.inf)
        np.minimum.at(out, rep, gap)
        proven = np.zeros(len(b_idx), bool)
        np.logical_or.at(proven, rep, sure)
        if name != "arm-arm":  # a box-shaped link against a box: their box gap, where it says more
            sel, box = self._robot_box_gaps(t, b_idx, p_idx, link_poses, obj_pose)
            out[sel] = np.maximum(out[sel], box - GAP_TOL_M)
        return out, proven

    def _run(self, batch: WorldBatch, focus, exempt, broad_phase, hit, contacts, named: set | None = None):
        """Flags `hit` where a state collides; with `contacts`, names every colliding pair
        into it; with `named` too (a set of pairs of names), each pair of names once,
        without its distance (`contacts(once=True)`)."""
        link_poses, obj_pose, candidates = self._candidates(batch, focus, exempt, self.clearance_m, broad_phase)
        queue = []
        for t, b_idx, p_idx, certain in candidates:
            # inner spheres overlap: a proven collision, no FCL call needed
            hit[b_idx[certain]] = True
            if contacts is not None:  # named with their distance when they only come too near
                for b, p in zip(b_idx[certain].tolist(), p_idx[certain].tolist()):
                    d = None if named is not None else self._distance(int(t.a[p]), int(t.b[p]), b, link_poses,
                                                                      obj_pose)
                    self._name(contacts, named, b, t, p, d)
            if (~certain).any():
                queue.append((b_idx[~certain], t, p_idx[~certain]))
        if not queue:
            return
        b_all = np.concatenate([c[0] for c in queue])
        order = np.argsort(b_all, kind="stable")
        table_of = np.concatenate([np.full(len(c[0]), i) for i, c in enumerate(queue)])[order]
        pair_of = np.concatenate([c[2] for c in queue])[order]
        b_all = b_all[order]
        for b, ti, p in zip(b_all.tolist(), table_of.tolist(), pair_of.tolist()):
            if hit[b] and contacts is None:
                continue
            t = queue[ti][1]
            ga, gb = int(t.a[p]), int(t.b[p])
            if named is not None and self._names(ga, gb) in named:
                continue
            need = 0.0 if t.kind_ids[p] == KIND["self"] else self.clearance_m
            if need > 0:
                d = self._distance(ga, gb, b, link_poses, obj_pose)
                touching = d < need
            else:
                d, touching = None, self._narrow(ga, gb, b, link_poses, obj_pose)
            if touching:
                hit[b] = True
                if contacts is not None:
                    self._name(contacts, named, b, t, p, d)

    def _name(self, contacts: list, named: set | None, b: int, t: PairTable, p: int, d: float | None) -> None:
        """Name pair p of table t in state b into `contacts`, with its distance d where that
        is more than zero (it only comes too near); with `named`, only a pair of names not
        named yet, and without a distance."""
        if named is None:
            contacts.append(self._contact(b, t, p, d if d is not None and d > 0 else None))
            return
        names = self._names(int(t.a[p]), int(t.b[p]))
        if names not in named:
            named.add(names)
            contacts.append(self._contact(b, t, p))

    def _names(self, ga: int, gb: int) -> tuple[str, str]:
        return self.model.geoms[ga].name, self.model.geoms[gb].name

    def _contact(self, b: int, t: PairTable, p: int, distance: float | None = None) -> Contact:
        g = self.model.geoms
        return Contact(b, KINDS[t.kind_ids[p]], g[t.a[p]].name, g[t.b[p]].name, distance)


    def _pose_of(self, g: int, b: int, link_poses, obj_pose) -> np.ndarray:
        geo = self.model.geoms[g]
        if geo.owner == "robot":
            return link_poses[geo.index][b, geo.link] @ geo.origin
        if geo.owner == "object":
            return obj_pose[b, geo.index]
        return geo.origin

    def _posed(self, ga, gb, b, link_poses, obj_pose):
        """The FCL objects of geometries ga and gb, posed as in state b (static boxes are
        posed once, when the model is built). A geometry already posed for state b of the
        same poses (the same arrays: one check's) is not posed again."""
        if self._posed_for[0] is not link_poses or self._posed_for[1] is not obj_pose:
            self._posed_for = (link_poses, obj_pose, {})  # held, so that no other arrays get their ids
        at = self._posed_for[2]
        out = []
        for g in (ga, gb):
            geo = self.model.geoms[g]
            if geo.owner != "static" and at.get(g) != b:
                T = self._pose_of(g, b, link_poses, obj_pose)
                geo.fcl_object.setTransform(fcl.Transform(T[:3, :3], T[:3, 3]))
                at[g] = b
            out.append(geo.fcl_object)
        return out

    def _narrow(self, ga, gb, b, link_poses, obj_pose) -> bool:
        oa, ob = self._posed(ga, gb, b, link_poses, obj_pose)
        return fcl.collide(oa, ob, self._request, fcl.CollisionResult()) > 0

    def _distance(self, ga, gb, b, link_poses, obj_pose) -> float:
        """FCL's distance of two geometries in state b, less `FCL_TOL_M`; -1 when they collide."""
        oa, ob = self._posed(ga, gb, b, link_poses, obj_pose)
        d = fcl.distance(oa, ob, self._dist_request, fcl.DistanceResult())
        return -1.0 if d < 0 else float(d) - FCL_TOL_M


FCL_TOL_M = 1e-6
"""Taken off every distance FCL reports, so that its convergence tolerance (about 1e-9 m
measured on boxes and cylinders) can never make a pair look farther than it is."""


def _rebuild(scene: Scene, compiled: bool, clearance_m: float = 0.0) -> CollisionChecker:
    return CollisionChecker(scene, compiled=compiled, clearance_m=clearance_m)


