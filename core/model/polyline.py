"""Points against a polyline in space: how far each is from it, and where along it."""
from __future__ import annotations

import numpy as np


def nearest_on(points: np.ndarray, path: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per point of `points` (T, 3), its distance from the polyline `path` (P, 3) and the
    arc length (from path[0]) of the polyline's point nearest to it: (T,), (T,) [m]."""
    x = np.atleast_2d(np.asarray(points, float))
    p = np.atleast_2d(np.asarray(path, float))
    if len(p) == 1:
        return np.linalg.norm(x - p[0], axis=1), np.zeros(len(x))
    a, ab = p[:-1], np.diff(p, axis=0)  # (S, 3)
    seg = np.linalg.norm(ab, axis=1)
    start = np.concatenate([[0.0], np.cumsum(seg)[:-1]])
    L2 = np.maximum(seg ** 2, 1e-24)
    u = np.clip(np.einsum("tsi,si->ts", x[:, None, :] - a[None], ab) / L2, 0.0, 1.0)  # (T, S)
    d = np.linalg.norm(a[None] + u[..., None] * ab[None] - x[:, None, :], axis=2)
    k = np.argmin(d, axis=1)
    rows = np.arange(len(x))
    return d[rows, k], start[k] + u[rows, k] * seg[k]


def resampled(path: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The polyline `path` (P, 3) with points inserted so that none is more than `step` from
    the next, its vertices kept: the points (K, 3), their arc lengths (K,), and the index
    in them of each vertex (P,)."""
    p = np.atleast_2d(np.asarray(path, float))
    out, at = [p[:1]], [0]
    for a, b in zip(p[:-1], p[1:]):
        n = max(1, int(np.ceil(float(np.linalg.norm(b - a)) / step)))
        out.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
        at.append(at[-1] + n)
    pts = np.vstack(out)
    return pts, np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))]), np.array(at)


def polyline_distance(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """(T,) distance of each point (T, 3) from the polyline `path` (P, 3) [m]."""
    return nearest_on(points, path)[0]


def progress_along(points: np.ndarray, path: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`nearest_on` for points (T, 3) that move along the polyline `path` in order: on a
    closed one (first and last points within a tenth of a millimetre) the arc length is
    continued past the end instead of starting again at 0 (unwrapped as an angle)."""
    dist, along = nearest_on(points, path)
    p = np.atleast_2d(np.asarray(path, float))
    if len(p) > 2 and float(np.linalg.norm(p[0] - p[-1])) <= 1e-4:
        length = float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())
        along = np.unwrap(along / length * 2 * np.pi) * length / (2 * np.pi)
        along -= np.round(along[0] / length) * length  # starting at the start, not a lap on
    return dist, along


def drawn_along(points: np.ndarray, paths: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Of the candidate `paths` (one line in each direction it may be drawn), the one the
    points (T, 3) progress along furthest, with `progress_along` of the points on it."""
    found = [(p,) + progress_along(points, p) for p in paths]
    return max(found, key=lambda f: float(f[2][-1] - f[2][0]) - float(np.linalg.norm(points[0] - f[0][0])))
