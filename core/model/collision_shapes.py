"""A link's collision primitives as read from a URDF (meshes as convex hulls) and the pairs
an SRDF disables: what `RobotModel.from_urdf` builds its shape list from."""
from __future__ import annotations

import logging
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from core.model.errors import URDFError


@dataclass(frozen=True)
class CollisionShape:
    """One collision primitive of a link, in that link's frame.

    Meshes are replaced by their convex hull (conservative, and FCL checks convex shapes
    far faster than triangle soups).
    """

    link: int
    """Index into `RobotModel.link_names`."""
    kind: str
    """'box' | 'cylinder' | 'sphere' | 'convex'."""
    origin: np.ndarray
    """(4, 4) pose of the shape in the link frame."""
    size: tuple[float, ...] = ()
    """box: (x, y, z) full extents [m]; cylinder: (radius, length) [m]; sphere: (radius,)."""
    vertices: np.ndarray | None = None
    """convex: (V, 3) hull vertices in the shape frame [m]."""
    faces: np.ndarray | None = None
    """convex: (F, 3) triangle indices of the hull."""


def shape_from_urdf(path, link_name, k, link_index, col, handler) -> CollisionShape:
    where = f"URDF {path}: link '{link_name}' collision {k}"
    origin = np.eye(4) if col.origin is None else np.asarray(col.origin, dtype=float)
    g = col.geometry
    if g.box is not None:
        return CollisionShape(link_index, "box", origin, tuple(float(v) for v in g.box.size))
    if g.cylinder is not None:
        return CollisionShape(link_index, "cylinder", origin, (float(g.cylinder.radius), float(g.cylinder.length)))
    if g.sphere is not None:
        return CollisionShape(link_index, "sphere", origin, (float(g.sphere.radius),))
    if g.mesh is not None:
        import trimesh

        if not g.mesh.filename:
            raise URDFError(f"{where}: a mesh without a filename")
        quiet = logging.getLogger("yourdfpy.urdf")
        level = quiet.level
        quiet.setLevel(logging.ERROR)  # its own "Unable to resolve" warning: our error says more
        try:
            fname = handler(g.mesh.filename)
        finally:
            quiet.setLevel(level)
        if not os.path.isfile(fname):
            looked = fname if os.path.isabs(fname) else os.path.join(os.path.dirname(os.path.abspath(path)), fname)
            raise URDFError(f"{where}: mesh file '{g.mesh.filename}' does not exist (looked for {looked}); "
                            "without it the link would have no collision geometry")
        try:
            mesh = trimesh.load(fname, force="mesh")
        except Exception as exc:
            raise URDFError(f"{where}: cannot load mesh '{fname}': {exc}") from exc
        if g.mesh.scale is not None:
            mesh.apply_scale(np.broadcast_to(np.asarray(g.mesh.scale, dtype=float), (3,)))
        hull = mesh.convex_hull
        return CollisionShape(
            link_index, "convex", origin, (), np.asarray(hull.vertices, float), np.asarray(hull.faces, np.int64)
        )
    raise URDFError(f"{where}: unsupported geometry")


def srdf_disabled_pairs(srdf_path: str, index: dict[str, int]) -> set[tuple[int, int]]:
    try:
        root = ET.parse(srdf_path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise URDFError(f"cannot read SRDF {srdf_path}: {exc}") from exc
    pairs = set()
    for el in root.iter("disable_collisions"):
        a, b = el.get("link1"), el.get("link2")
        if a in index and b in index:
            i, j = sorted((index[a], index[b]))
            pairs.add((i, j))
    return pairs


def bounding_radius(shape: CollisionShape) -> float:
    """Radius of a sphere about the shape origin that contains the shape [m]."""
    if shape.kind == "box":
        return float(np.linalg.norm(shape.size) / 2)
    if shape.kind == "cylinder":
        return float(np.hypot(shape.size[0], shape.size[1] / 2))
    if shape.kind == "sphere":
        return float(shape.size[0])
    return float(np.linalg.norm(shape.vertices, axis=1).max())
