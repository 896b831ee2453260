"""Conservative sphere covers of collision primitives, for the numpy broad phase.

A cover is a set of spheres whose union contains the whole solid shape, so "all spheres
apart" proves "shapes apart"; the converse need not hold. Long shapes are cut into slabs so
the cover stays tight (one sphere around a 30 cm link would flag nearly everything).
"""
from __future__ import annotations

import math

import numpy as np

PAD_M = 1e-4
"""Added to every radius so rounding can never turn a touching pair into "free"."""


def cover(kind: str, size: tuple[float, ...], vertices: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Spheres covering a shape given in its own frame.

    Returns:
        centres (k, 3) in the shape frame [m], radii (k,) [m].
    """
    if kind == "sphere":
        c, r = np.zeros((1, 3)), np.array([size[0]])
    elif kind == "cylinder":
        c, r = _cover_cylinder(*size)
    elif kind == "box":
        c, r = _cover_box(np.asarray(size, float))
    elif kind == "convex":
        c, r = _cover_convex(np.asarray(vertices, float))
    else:
        raise ValueError(f"unknown shape kind '{kind}'")
    return c, r + PAD_M


def bounding_sphere(centres: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, float]:
    """One sphere containing every sphere of a cover (centre (3,), radius)."""
    mid = (centres.min(axis=0) + centres.max(axis=0)) / 2.0
    return mid, float(np.max(np.linalg.norm(centres - mid, axis=1) + radii))


def _cover_cylinder(radius: float, length: float) -> tuple[np.ndarray, np.ndarray]:
    k = max(1, math.ceil(length / (1.2 * radius)))
    seg = length / k
    z = -length / 2 + seg * (np.arange(k) + 0.5)
    centres = np.stack([np.zeros(k), np.zeros(k), z], axis=1)
    return centres, np.full(k, math.hypot(radius, seg / 2))


def _cover_box(size: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    axis = int(np.argmax(size))
    others = np.delete(size, axis)
    k = max(1, math.ceil(size[axis] / (1.2 * max(others.max(), 1e-9))))
    seg = size[axis] / k
    half = size / 2.0
    half[axis] = seg / 2
    centres = np.zeros((k, 3))
    centres[:, axis] = -size[axis] / 2 + seg * (np.arange(k) + 0.5)
    return centres, np.full(k, float(np.linalg.norm(half)))


def _cover_convex(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Slabs along the principal axis; each slab's piece of the hull is the hull of the
    vertices inside the slab plus the points where hull edges cross its two planes, so a
    sphere around those points covers the piece exactly (a sphere is convex)."""
    import trimesh

    hull = trimesh.convex.convex_hull(vertices)
    V = np.asarray(hull.vertices)
    mean = V.mean(axis=0)
    _, _, vt = np.linalg.svd(V - mean, full_matrices=False)
    u = vt[0]
    s = (V - mean) @ u
    lo, hi = float(s.min()), float(s.max())
    width = float(np.ptp((V - mean) @ vt[1:].T, axis=0).max())
    k = max(1, min(8, math.ceil((hi - lo) / max(1.2 * width, 1e-9))))
    edges = np.asarray(hull.edges_unique)
    planes = lo + (hi - lo) * np.arange(k + 1) / k
    centres, radii = [], []
    for a, b in zip(planes[:-1], planes[1:]):
        pts = [V[(s >= a - 1e-12) & (s <= b + 1e-12)]]
        for plane in (a, b):
            sa, sb = s[edges[:, 0]], s[edges[:, 1]]
            crossing = (sa - plane) * (sb - plane) < 0
            if np.any(crossing):
                t = (plane - sa[crossing]) / (sb[crossing] - sa[crossing])
                pa, pb = V[edges[crossing, 0]], V[edges[crossing, 1]]
                pts.append(pa + t[:, None] * (pb - pa))
        P = np.concatenate(pts)
        mid = (P.min(axis=0) + P.max(axis=0)) / 2
        centres.append(mid)
        radii.append(float(np.linalg.norm(P - mid, axis=1).max()))
    return np.array(centres), np.array(radii)


def inner_radii(kind: str, size: tuple[float, ...], centres: np.ndarray) -> np.ndarray:
    """Radius of the largest sphere at each cover centre that lies inside the shape.

    Two such inner spheres overlapping prove the shapes collide, so a state can be declared
    in collision without asking FCL. Zero where no inner sphere is known (convex hulls).
    """
    centres = np.asarray(centres, float)
    if kind == "sphere":
        return np.array([size[0]])
    if kind == "cylinder":
        r, length = size
        return np.maximum(np.minimum(r, length / 2 - np.abs(centres[:, 2])), 0.0)
    if kind == "box":
        half = np.asarray(size, float) / 2
        return np.maximum(np.min(half - np.abs(centres), axis=1), 0.0)
    return np.zeros(len(centres))
