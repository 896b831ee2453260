"""The collision model of one scene, built once: every geometry with its FCL object, the
conservative sphere covers, and the candidate pairs of each class with their named kinds.

The checker (`core.collision.checker`) only reads this; nothing here depends on a state.
"""
from __future__ import annotations

from dataclasses import dataclass

import fcl
import numpy as np

from core.collision.sphere_cover import bounding_sphere, cover, inner_radii
from core.model.scene import Scene

KINDS = ("self", "robot-robot", "robot-environment", "robot-object", "object-environment", "object-object")
"""What a contact is between; a pair table's `kind_ids` index this."""
KIND = {name: i for i, name in enumerate(KINDS)}

PAIR_CLASSES = ("arm-arm", "arm-static", "arm-object", "object-static", "object-object")
"""The pair tables: geometries of arms among themselves (self and robot-robot kinds), arm
against static box, arm against object, object against static box, object against object."""

CLEARANCE_CLASSES = ("self", "arm-arm", "arm-obstacle", "arm-object", "object-obstacle", "object-object")
"""How clearances are reported, one class per contact kind (`KINDS`, in that order): the
clearance setting applies to every class but "self" (links of one arm only must not touch)."""


@dataclass(frozen=True)
class Geometry:
    owner: str
    """'robot' | 'static' | 'object'."""
    index: int
    """Arm, obstacle or object index."""
    link: int
    """Link index for robot geometries, else -1."""
    origin: np.ndarray
    """(4, 4) in the link frame (robot), object frame (object) or world (static)."""
    name: str
    """'robot:link' or the obstacle's / object's name."""
    fcl_object: fcl.CollisionObject
    half: np.ndarray | None = None
    """Boxes: (3,) half extents actually checked."""


class PairTable:
    """Candidate geometry pairs of one class, with their sphere pairs for the second level.

    Pair p is geometries (a[p], b[p]) of kind `KINDS[kind_ids[p]]`; its sphere pairs are
    (sphere_a, sphere_b)[starts[p] : starts[p] + counts[p]]."""

    def __init__(self, kind_ids, a, b, sphere_a, sphere_b, starts, counts):
        self.kind_ids = np.asarray(kind_ids, np.int64)
        self.a = np.asarray(a, np.int64)
        self.b = np.asarray(b, np.int64)
        self.sphere_a = np.asarray(sphere_a, np.int64)
        self.sphere_b = np.asarray(sphere_b, np.int64)
        self.starts = np.asarray(starts, np.int64)
        self.counts = np.asarray(counts, np.int64)

    def subset(self, keep: np.ndarray) -> PairTable:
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
        return PairTable(self.kind_ids[keep], self.a[keep], self.b[keep], cat(sa), cat(sb), starts, counts)

    def __len__(self) -> int:
        return len(self.a)


class _PairLists:
    """A pair table being built."""

    def __init__(self):
        self.kinds, self.a, self.b, self.sa, self.sb, self.counts = [], [], [], [], [], []

    def add(self, kind: str, a: int, b: int, sa: np.ndarray, sb: np.ndarray) -> None:
        self.kinds.append(KIND[kind])
        self.a.append(a)
        self.b.append(b)
        self.counts.append(len(sa))
        self.sa.append(sa)
        self.sb.append(sb)

    def table(self) -> PairTable:
        counts = np.array(self.counts, np.int64)
        cat = (lambda xs: np.concatenate(xs).astype(np.int64) if xs else np.zeros(0, np.int64))
        return PairTable(self.kinds, self.a, self.b, cat(self.sa), cat(self.sb), np.cumsum(counts) - counts, counts)


@dataclass(frozen=True)
class CollisionModel:
    """Geometry of one scene in the arrays the batched broad phase reads.

    Robot geometries come first (indices below `n_robot_geoms`), then static boxes, then
    objects. Spheres (S of them) belong to robot geometries, in their link frames."""

    scene: Scene
    geoms: tuple[Geometry, ...]
    n_robot_geoms: int
    static_ids: np.ndarray
    """(K,) geometry indices of the static boxes."""
    object_ids: np.ndarray
    """(M,) geometry indices of the objects."""
    sphere_geom: np.ndarray
    """(S,) geometry of each sphere."""
    sphere_link: np.ndarray
    sphere_arm: np.ndarray
    sphere_centre: np.ndarray
    """(S, 3) centres in the link frame."""
    sphere_radius: np.ndarray
    """(S,) radii of the covering spheres (the union contains the geometry)."""
    sphere_inner: np.ndarray
    """(S,) radii of spheres inside the geometry at the same centres (overlap: a sure contact)."""
    bound_centre: np.ndarray
    """(G, 3) per robot geometry, a sphere bounding its cover, in the link frame."""
    bound_radius: np.ndarray
    geom_arm: np.ndarray
    """(G,) arm of each robot geometry."""
    geom_link: np.ndarray
    geom_index: np.ndarray
    """(all geometries,) arm, obstacle or object index of each."""
    geom_touch: np.ndarray
    """(G,) whether the geometry's link may touch an object its arm holds (hand, fingers)."""
    robot_box: np.ndarray
    """(G,) whether the robot geometry is a box."""
    geom_origin: np.ndarray
    """(G, 4, 4) each robot geometry's pose in its link frame."""
    box_half: np.ndarray
    """(all geometries, 3) half extents of every box (0 for other shapes)."""
    geom_owner_object: np.ndarray
    """(all geometries,) whether the geometry is an object (posed per state)."""
    box_rotation: np.ndarray
    """(all geometries, 3, 3) rotation of every static box in the world (identity for the rest)."""
    box_centre: np.ndarray
    """(all geometries, 3) centre of every static box in the world (0 for the rest)."""
    object_radius: np.ndarray
    """(M,) bounding radius of each object box."""
    moving: tuple
    """Per arm, per link: whether it moves at all (links welded to the base do not)."""
    geoms_by_link: list
    """[(arm, link, geometry indices)]."""
    spheres_by_link: list
    """[(arm, link, sphere indices)]."""
    pairs: dict[str, PairTable]
    """One table per name in `PAIR_CLASSES`."""

    def arm_spheres(self, arm: int, link_poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World centres (..., S_r, 3) and radii (S_r,) of arm `arm`'s covering spheres, for
        its link poses (..., L, 4, 4) (one configuration or a batch): for drawing them and
        for clearances."""
        mine = np.flatnonzero(self.sphere_arm == arm)
        P = np.asarray(link_poses)[..., self.sphere_link[mine], :, :]  # (..., S_r, 4, 4)
        centres = np.einsum("...ij,...j->...i", P[..., :3, :3], self.sphere_centre[mine]) + P[..., :3, 3]
        return centres, self.sphere_radius[mine]

    @staticmethod
    def from_scene(scene: Scene) -> CollisionModel:
        geoms: list[Geometry] = []
        sph_geom, sph_link, sph_centre, sph_radius, sph_arm, sph_inner = [], [], [], [], [], []
        gb_centre, gb_radius = [], []
        for r, arm in enumerate(scene.arms):
            for shape in arm.model.shapes:
                c, rad = cover(shape.kind, shape.size, shape.vertices)
                inner = inner_radii(shape.kind, shape.size, c)
                c_link = c @ shape.origin[:3, :3].T + shape.origin[:3, 3]
                g = len(geoms)
                half = np.asarray(shape.size, float) / 2 if shape.kind == "box" else None
                geoms.append(Geometry("robot", r, shape.link, shape.origin,
                                      f"{arm.name}:{arm.model.link_names[shape.link]}", _fcl_object(shape), half))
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
            fixed = _fcl_box(np.asarray(box.size, float))
            fixed.setTransform(fcl.Transform(box.pose[:3, :3], box.pose[:3, 3]))  # posed once: it never moves
            geoms.append(Geometry("static", k, -1, box.pose, box.name, fixed, np.asarray(box.size, float) / 2))
        for m, obj in enumerate(scene.objects):
            size = np.asarray(obj.size, float)
            geoms.append(Geometry("object", m, -1, np.eye(4), obj.name, _fcl_box(size), size / 2))
        static_ids = np.array([g for g in range(len(geoms)) if geoms[g].owner == "static"], np.int64)
        object_ids = np.array([g for g in range(len(geoms)) if geoms[g].owner == "object"], np.int64)
        sphere_geom = np.array(sph_geom, np.int64)
        sphere_link = np.array(sph_link, np.int64)
        sphere_arm = np.array(sph_arm, np.int64)
        geom_arm = np.array([g.index for g in geoms[:n_robot_geoms]], np.int64)
        geom_link = np.array([g.link for g in geoms[:n_robot_geoms]], np.int64)
        touch = [set(a.touch_links) for a in scene.arms]
        moving = tuple(a.model.moving_links() for a in scene.arms)
        object_radius = (np.array([float(np.linalg.norm(geoms[g].half)) + 1e-4 for g in object_ids])
                         if len(object_ids) else np.zeros(0))
        pairs = _pair_tables(scene, n_robot_geoms, geom_arm, geom_link, moving, sphere_geom, static_ids, object_ids)
        return CollisionModel(
            scene=scene, geoms=tuple(geoms), n_robot_geoms=n_robot_geoms, static_ids=static_ids,
            object_ids=object_ids, sphere_geom=sphere_geom, sphere_link=sphere_link, sphere_arm=sphere_arm,
            sphere_centre=np.array(sph_centre, float).reshape(-1, 3), sphere_radius=np.array(sph_radius, float),
            sphere_inner=np.array(sph_inner, float), bound_centre=np.array(gb_centre, float).reshape(-1, 3),
            bound_radius=np.array(gb_radius, float), geom_arm=geom_arm, geom_link=geom_link,
            geom_index=np.array([g.index for g in geoms], np.int64),
            geom_touch=np.array([g.link in touch[g.index] for g in geoms[:n_robot_geoms]], bool),
            robot_box=np.array([g.half is not None for g in geoms[:n_robot_geoms]], bool),
            box_half=np.array([g.half if g.half is not None else np.zeros(3) for g in geoms], float).reshape(-1, 3),
            geom_owner_object=np.array([g.owner == "object" for g in geoms], bool),
            box_rotation=np.array([g.origin[:3, :3] if g.owner == "static" else np.eye(3) for g in geoms],
                                  float).reshape(-1, 3, 3),
            box_centre=np.array([g.origin[:3, 3] if g.owner == "static" else np.zeros(3) for g in geoms],
                                float).reshape(-1, 3),
            geom_origin=np.array([g.origin for g in geoms[:n_robot_geoms]], float).reshape(-1, 4, 4),
            object_radius=object_radius, moving=moving, geoms_by_link=_group_by_link(geom_arm, geom_link),
            spheres_by_link=_group_by_link(sphere_arm, sphere_link), pairs=pairs)


def _pair_tables(scene, G, geom_arm, geom_link, moving, sphere_geom, static_ids, object_ids) -> dict[str, PairTable]:
    """Every pair that can ever collide, per class: links of one arm unless adjacent or
    disabled in the URDF, links of different arms unless both are welded to their bases,
    moving links against every static box, every robot geometry against every object, and
    objects against boxes and each other."""
    by_geom = [np.flatnonzero(sphere_geom == g) for g in range(G)]
    spheres_of = by_geom.__getitem__

    arm_arm = _PairLists()
    for ga in range(G):
        for gb in range(ga + 1, G):
            ra, rb = geom_arm[ga], geom_arm[gb]
            la, lb = geom_link[ga], geom_link[gb]
            if ra == rb:
                if la == lb or (min(la, lb), max(la, lb)) in scene.arms[ra].model.disabled_pairs:
                    continue
                kind = "self"
            else:
                if not moving[ra][la] and not moving[rb][lb]:
                    continue
                kind = "robot-robot"
            sa, sb = spheres_of(ga), spheres_of(gb)
            arm_arm.add(kind, ga, gb, np.repeat(sa, len(sb)), np.tile(sb, len(sa)))
    # welded to the table: checked once when the scene is designed, not per state
    movers = [g for g in range(G) if moving[geom_arm[g]][geom_link[g]]]
    arm_static = _against_boxes("robot-environment", movers, static_ids, by_geom)
    arm_object = _against_boxes("robot-object", range(G), object_ids, by_geom)
    o, k = np.meshgrid(object_ids, static_ids, indexing="ij")
    object_static = _bare("object-environment", o.ravel(), k.ravel())
    i, j = np.triu_indices(len(object_ids), 1)
    object_object = _bare("object-object", object_ids[i], object_ids[j])
    return {name: t for name, t in zip(PAIR_CLASSES, (arm_arm.table(), arm_static, arm_object, object_static,
                                                        object_object))}


def _against_boxes(kind: str, geoms, boxes: np.ndarray, by_geom: list[np.ndarray]) -> PairTable:
    """The table of robot geometries `geoms` against boxes, geometry by geometry: each
    geometry's spheres against the box."""
    geoms = np.asarray(list(geoms), np.int64)
    K = len(boxes)
    per = np.array([len(by_geom[g]) for g in geoms], np.int64)
    counts = np.repeat(per, K)
    sa = [np.tile(by_geom[g], K) for g in geoms]
    return PairTable(np.full(len(counts), KIND[kind]), np.repeat(geoms, K), np.tile(boxes, len(geoms)),
                     np.concatenate(sa) if sa else np.zeros(0, np.int64),
                     np.repeat(np.tile(boxes, len(geoms)), counts), np.cumsum(counts) - counts, counts)


def _bare(kind: str, a: np.ndarray, b: np.ndarray) -> PairTable:
    """A table of box pairs, without spheres."""
    n = len(a)
    return PairTable(np.full(n, KIND[kind]), a, b, np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(n, np.int64),
                     np.zeros(n, np.int64))


def _group_by_link(arm_of: np.ndarray, link_of: np.ndarray) -> list[tuple[int, int, np.ndarray]]:
    """[(arm, link, indices)] so world positions are computed one link at a time."""
    keys = sorted(set(zip(arm_of.tolist(), link_of.tolist())))
    return [(r, l, np.flatnonzero((arm_of == r) & (link_of == l))) for r, l in keys]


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
