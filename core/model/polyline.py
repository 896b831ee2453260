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


def polyline_distance(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """(T,) distance of each point (T, 3) from the polyline `path` (P, 3) [m]."""
    return nearest_on(points, path)[0]
