"""Compiled (numba) evaluation of piecewise-cubic trajectories at many instants: the planners
and the checks sample a few instants of a trajectory thousands of times, where numpy's
per-call overhead outweighs the arithmetic. The same operations in the same order as the
numpy expressions they replace, so the values are the same to the bit."""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def evaluate(times, q, v, a, jerk, tt, order):  # pragma: no cover - compiled
    """(T, n) derivative `order` (0 position, 1 velocity, 2 acceleration, 3 jerk) at instants
    tt (T,) of the trajectory with knots times (K,) (K >= 2), q, v, a (K, n) and the jerks
    (K-1, n) between them; it holds its ends outside [times[0], times[-1]]."""
    T = tt.shape[0]
    K, n = q.shape
    first, last = times[0], times[K - 1]
    out = np.empty((T, n))
    for s in range(T):
        t = tt[s]
        lo, hi = 0, K  # the first knot later than t (searchsorted, side "right")
        while lo < hi:
            mid = (lo + hi) // 2
            if times[mid] <= t:
                lo = mid + 1
            else:
                hi = mid
        k = min(max(lo - 1, 0), K - 2)
        x = min(max(t, first), last) - times[k]
        for i in range(n):
            q0, v0, a0, j = q[k, i], v[k, i], a[k, i], jerk[k, i]
            if order == 0:
                if t >= last:
                    out[s, i] = q[K - 1, i]
                elif t <= first:
                    out[s, i] = q[0, i]
                else:
                    out[s, i] = q0 + x * (v0 + x * (a0 / 2 + x * j / 6))
            elif t >= last or t < first:
                out[s, i] = 0.0
            elif order == 1:
                out[s, i] = v0 + x * (a0 + x * j / 2)
            elif order == 2:
                out[s, i] = a0 + x * j
            else:
                out[s, i] = j
    return out
