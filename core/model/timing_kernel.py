"""Compiled (numba) quickest straight rest-to-rest moves: the space-time planner asks for one
or a few at a time, thousands of times per motion, where numpy's per-call overhead outweighs
the arithmetic. The same operations in the same order as `core.model.timing`'s numpy
expressions (`unit_phases`, `path_limits`), so the durations are the same to the bit."""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def min_durations(dq, velocity, acceleration, jerk, tiny):  # pragma: no cover - compiled
    """(N,) shortest duration [s] of straight rest-to-rest moves by dq (N, n) under the
    per-joint limits (n,) each: 0 for a move that does not move."""
    N, n = dq.shape
    out = np.empty(N)
    for k in range(N):
        V = np.inf
        A = np.inf
        J = np.inf
        for i in range(n):
            d = abs(dq[k, i])
            if d > tiny:
                inv = 1.0 / max(d, tiny)
                V = min(V, velocity[i] * inv)
                A = min(A, acceleration[i] * inv)
                J = min(J, jerk[i] * inv)
        if not np.isfinite(V):
            out[k] = 0.0
            continue
        if V * J >= A * A:  # the acceleration limit is reached before the velocity limit
            tj = A / J
            ta = tj + V / A
        else:
            tj = np.sqrt(V / J)
            ta = 2.0 * tj
        tv = 1.0 / V - ta
        if tv < 0:  # the velocity limit is never reached
            tj2 = A / J
            ta2 = (tj2 + np.sqrt(tj2 * tj2 + 4.0 / A)) / 2.0
            if ta2 < 2.0 * tj2:  # nor the acceleration limit
                ta = 2.0 * np.cbrt(1.0 / (2.0 * J))
            else:
                ta = ta2
            tv = 0.0
        out[k] = 2.0 * ta + tv
    return out
