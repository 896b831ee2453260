"""Cached collision-free paths of one arm in the static scene (table, bins; no other arm).

The same pairs of configurations (rest, task goals) come back in every sequence the search
evaluates, and the hard part of most motions is static (reaching into a bin, around the
table edge). So each path is planned once and polished for time (`quickest_static`), with
a seed derived from the user's seed and the query itself (the result does not depend on
the order of the calls), and the space-time planner tries it first, as quickly as the joint
limits allow after the shortest wait that works (stopping at each waypoint; then passing
them without stopping where that is free, `core.motion.nonstop`).

Most blocked motions in such scenes are blocked by something low (a bin's wall, an object
on the table), and the way round is up and over: before any tree search, each query tries
guides through the configurations that lift its start and its goal straight up
(`LIFT_HEIGHTS_M`), and the quickest free one is polished like a tree's path.
"""
from __future__ import annotations

import hashlib
from collections.abc import MutableMapping
from dataclasses import replace

import numpy as np

from core.collision.worlds import DEFAULT_RESOLUTION_M, FINAL_RESOLUTION_M, SoloWorld
from core.model.inverse_kinematics import solve_target
from core.model.scene import Scene
from core.model.tasks import ToolTarget
from core.motion.static_planner import StaticSettings, quickest_route

GUIDE_MARGIN_M = 0.001
"""Guide paths keep this much more than the clearance from the static scene, so that the
timed motions along them pass their certified check (which instants alone cannot promise)
without being planned again; a millimetre costs them next to nothing."""


LIFT_HEIGHTS_M = (0.06, 0.12, 0.20)
"""How far the guides lift the tool straight up from a query's start and goal [m]: over a
bin's wall or a cube from a pose inside or beside it."""


class StaticPaths:
    """Per arm (and carried object), static paths between configurations, planned once."""

    def __init__(self, scene: Scene, *, seed: int = 0, settings: StaticSettings | None = None,
                 resolution_m: float = DEFAULT_RESOLUTION_M, final_resolution_m: float = FINAL_RESOLUTION_M,
                 clearance_m: float = 0.0):
        """Args:
            clearance_m: how far the paths keep from the static scene and the objects."""
        self.final_resolution_m = final_resolution_m
        self.clearance_m = clearance_m
        self.scene = scene
        self.seed = seed
        self.settings = settings or StaticSettings()
        self.layout_settings = replace(self.settings, restarts=1,
                                       polish_iterations=self.settings.polish_iterations // 2)
        """For a path among one layout's objects: one run, half the polish."""
        self.one_off_settings = replace(self.settings, restarts=1, polish_iterations=0)
        """For a path from a configuration unlikely to come back: one run, as it comes."""
        self.estimate_settings = replace(self.settings, restarts=1)
        """For the estimate's timing of every blocked hop, up front: one run, polished (it must
        stay about as quick as the planner's guides; four runs cost grid-2 3 s of every budget)."""
        self.resolution_m = resolution_m
        self._worlds: dict = {}
        self._cache: dict = {}
        self._lifts: dict = {}
        self._checkers: dict = {}
        self.shared: MutableMapping | None = None
        """A store other processes write to as well (`share`)."""
        self.planned = 0
        self.hits = 0
        self.shared_hits = 0

    def share(self, store: MutableMapping | None) -> None:
        """Also look paths up in, and add them to, `store`, a mapping other processes use too
        (the search's workers: a `multiprocessing.Manager` dict). Every path depends on its
        query only, so taking another worker's answer changes no plan; it saves planning the
        same path once per worker (bin-2: 40% of a cold worker's time goes to static paths).
        Values are stored as 1-tuples (a query without a path is stored too). None: no
        longer shared."""
        self.shared = store

    def world(self, arm: int, carry: tuple[int, np.ndarray] | None = None,
              layout: tuple[np.ndarray | None, ...] | None = None, resolution_m: float | None = None) -> SoloWorld:
        res = self.resolution_m if resolution_m is None else resolution_m
        key = (arm, _obj_key(carry), _layout_key(layout), res)
        if key not in self._worlds:
            self._worlds[key] = SoloWorld(self.scene, arm, carry, layout, res, self.clearance_m + GUIDE_MARGIN_M,
                                           checkers=self._checkers)
        return self._worlds[key]

    def path(self, arm: int, qa: np.ndarray, qb: np.ndarray, carry: tuple[int, np.ndarray] | None = None,
             layout: tuple[np.ndarray | None, ...] | None = None, *, one_off: bool = False,
             estimate: bool = False) -> np.ndarray | None:
        """(K, n) path from qa to qb free of the static scene and of the resting objects in
        `layout` (see `SoloWorld`), or None if none was found.

        With objects, the path planned without any (the same for every layout) is taken when
        it is free of them too, which it mostly is; where it is not, the path planned among
        just the objects it runs into, when free of the rest; only then one for the whole
        layout. The objects move in every sequence, so paths per whole layout would rarely
        be asked for twice. Every answer depends only on the query, never on what was asked
        before (parallel workers agree).

        Args:
            one_off: a path whose polish would not pay (from a point along an escape, which
                rarely comes back): planned for the layout at once, with `one_off_settings`.
            estimate: for the estimate's timing: `estimate_settings`. Each effort is cached
                apart (so no answer depends on which was asked first), except the paths found
                straight or along a guide: those depend on the effort only through its
                polish, so the efforts that polish alike (the planner's and the estimate's)
                share them, and the planner takes the estimate's paths ready-made.
        """
        key = (arm, _digest(qa), _digest(qb), _obj_key(carry), _layout_key(layout), (one_off, estimate))
        # a path found straight or along a guide depends on the effort only through its polish
        st = (self.one_off_settings if one_off else self.estimate_settings if estimate
              else self.settings if layout is None else self.layout_settings)
        guided = key[:-1] + (("guided", st.polish_iterations, st.polish_step_rad),)
        for k in (key, guided):
            if k in self._cache:
                self.hits += 1
                return self._cache[k]
            got = self._shared_get(k)
            if got is not None:
                self.shared_hits += 1
                self._cache[k] = got[0]
                return got[0]
        a = self.scene.arms[arm]
        p = None
        if layout is not None and any(x is not None for x in layout) and not (one_off or estimate):
            bare = self.path(arm, qa, qb, carry, None)
            if bare is not None:
                hit = self._blocking(arm, carry, layout, bare)
                if hit is None:
                    p = bare
                elif _layout_key(hit) != _layout_key(layout):
                    sub = self.path(arm, qa, qb, carry, hit)
                    if sub is not None and self._free(arm, carry, layout, sub):
                        p = sub
        if p is None:
            world = self.world(arm, carry, layout)
            self.planned += 1
            rng = np.random.default_rng(  # the query's seed, whatever the effort
                [self.seed, int.from_bytes(hashlib.sha1(repr(key[:-1]).encode()).digest()[:8], "little")]
            )
            guides = lambda: self.guides(arm, qa, qb)  # asked for only when the straight way is blocked
            p, route = quickest_route(world, 0.0, qa, qb, a.model.lower, a.model.upper, rng, a.limits, st, guides)
            if p is not None and not self._fine_ok(arm, carry, layout, p):
                # planned at the coarse step; a guide that grazes at the final step is planned again there
                # (a guide blocked at the coarse step is at the final one too: the route stays what it was)
                fine = self.world(arm, carry, layout, self.final_resolution_m)
                p, route = quickest_route(fine, 0.0, qa, qb, a.model.lower, a.model.upper, rng, a.limits, st, guides)
            if route in ("straight", "guide"):
                self._cache[guided] = p
                self._shared_put(guided, p)
        self._cache[key] = p
        self._shared_put(key, p)
        return p

    def guides(self, arm: int, qa: np.ndarray, qb: np.ndarray) -> tuple[np.ndarray, ...]:
        """Candidate paths qa -> qb up and over: per lift height, through both lifted
        configurations, through the start's alone and through the goal's alone (those that
        the arm can reach)."""
        out = []
        for la, lb in zip(self.lifted(arm, qa), self.lifted(arm, qb)):
            for way in ((la, lb), (la,), (lb,)):
                if all(q is not None for q in way):
                    out.append(np.vstack([qa, *way, qb]))
        return tuple(out)

    def lifted(self, arm: int, q: np.ndarray) -> tuple[np.ndarray | None, ...]:
        """Per `LIFT_HEIGHTS_M`, the configuration next to q whose tool is that much higher,
        same orientation (None where the arm cannot reach it)."""
        key = (arm, _digest(q))
        if key not in self._lifts:
            a = self.scene.arms[arm]
            tcp = a.tcp_pose(np.asarray(q, float)[None])[0]
            out = []
            for h in LIFT_HEIGHTS_M:
                up = ToolTarget(tcp[:3, 3] + np.array([0.0, 0.0, h]), tcp[:3, :3])
                got = solve_target(a, up, np.asarray(q, float)[None], max_iter=100, enough=1)
                out.append(got[0] if len(got) else None)
            self._lifts[key] = tuple(out)
        return self._lifts[key]

    def _shared_get(self, key):
        if self.shared is None:
            return None
        try:
            return self.shared.get(key)
        except (OSError, EOFError):  # the store's process is gone (the search is ending): plan here
            self.shared = None
            return None

    def _shared_put(self, key, p) -> None:
        if self.shared is None:
            return
        try:
            self.shared[key] = (p,)
        except (OSError, EOFError):
            self.shared = None

    def _blocking(self, arm, carry, layout, p):
        """`layout` reduced to the objects path p runs into (None: it runs into none): those
        in contact at one of the samples its check looks at, at the search's step or the
        final one. Path p is free of the static scene, so these are exactly the objects that
        would block it each alone; one pass over the samples names them all. (A sample is in
        collision exactly where it has a contact, so no contact is `_free`'s verdict too.)"""
        qs = [self.world(arm, carry, layout).samples(p[:-1], p[1:])[1]]
        if self.final_resolution_m < self.resolution_m:
            qs.append(self.world(arm, carry, layout, self.final_resolution_m).samples(p[:-1], p[1:])[1])
        found = self.world(arm, carry, layout).contacts(np.vstack(qs), once=True)
        if not found:
            return None
        names = {c for x in found for c in (x.a, x.b)}
        hit = tuple(x if x is not None and self.scene.objects[m].name in names else None
                    for m, x in enumerate(layout))
        return hit if any(x is not None for x in hit) else layout

    def _free(self, arm, carry, layout, p) -> bool:
        """Whether path p is free in `layout` at the search's and at the final step."""
        return bool(self.world(arm, carry, layout).motions_free(p[:-1], None, p[1:], None).all()) \
            and self._fine_ok(arm, carry, layout, p)

    def _fine_ok(self, arm, carry, layout, p) -> bool:
        if self.final_resolution_m >= self.resolution_m:
            return True
        fine = self.world(arm, carry, layout, self.final_resolution_m)
        return bool(fine.motions_free(p[:-1], None, p[1:], None).all())


def _layout_key(layout):
    """None for no resting objects at all (no layout, or every object carried or away)."""
    if layout is None or all(p is None for p in layout):
        return None
    return tuple(None if p is None else _digest(p) for p in layout)


def _obj_key(obj):
    return None if obj is None else (obj[0], _digest(obj[1]))


def _digest(x: np.ndarray) -> bytes:
    return np.round(np.asarray(x, float), 6).tobytes()
