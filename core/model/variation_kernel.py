"""Compiled (numba) joint path lengths of piecewise-cubic trajectories: the certified motion
checks ask for them on many short intervals of a few trajectories, where numpy's per-call
overhead outweighs the arithmetic."""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _piece(q0, v0, a0, j, x):  # pragma: no cover - compiled
    """Path length of t (v0 + t (a0 / 2 + t j / 6)) over [0, x]: the sum of |q| differences
    between the roots of its velocity v0 + a0 t + j t^2 / 2 inside (0, x)."""
    r1, r2 = x, x
    if abs(j) > 1e-12:
        disc = a0 * a0 - 2.0 * j * v0
        if disc >= 0.0:
            sq = np.sqrt(disc)
            big = -(a0 + (sq if a0 >= 0.0 else -sq)) / 2.0
            if big != 0.0:
                r1 = big / (j / 2.0)
                r2 = v0 / big
    elif a0 != 0.0:
        r1 = -v0 / a0
    lo = min(r1, r2)
    hi = max(r1, r2)
    lo = min(max(lo, 0.0), x)
    hi = min(max(hi, 0.0), x)
    qa = lo * (v0 + lo * (a0 / 2.0 + lo * j / 6.0))
    qb = hi * (v0 + hi * (a0 / 2.0 + hi * j / 6.0))
    qx = x * (v0 + x * (a0 / 2.0 + x * j / 6.0))
    return abs(qa) + abs(qb - qa) + abs(qx - qb)


@njit(cache=True)
def knot_variation(times, v, a, jerk):  # pragma: no cover - compiled
    """(K, n) joint path length from the first knot to each knot."""
    K, n = v.shape
    out = np.zeros((K, n))
    for k in range(K - 1):
        h = times[k + 1] - times[k]
        for i in range(n):
            out[k + 1, i] = out[k, i] + _piece(0.0, v[k, i], a[k, i], jerk[k, i], h)
    return out


@njit(cache=True)
def cumulative_variation(times, v, a, jerk, knots, t):  # pragma: no cover - compiled
    """(T, n) joint path length from the first knot to each instant t (held still outside)."""
    K, n = v.shape
    T = t.shape[0]
    out = np.empty((T, n))
    for s in range(T):
        ts = min(max(t[s], times[0]), times[K - 1])
        k = np.searchsorted(times, ts, side="right") - 1
        if k > K - 2:
            k = K - 2
        if k < 0:
            k = 0
        x = ts - times[k]
        for i in range(n):
            out[s, i] = knots[k, i] + _piece(0.0, v[k, i], a[k, i], jerk[k, i], x)
    return out
