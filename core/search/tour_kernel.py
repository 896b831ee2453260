"""Compiled (numba) subset DP behind the exact lower bound: for every subset of tasks, the
quickest open tour of one arm from rest through all of them (Held-Karp over 2^N subsets).
The same recurrence as a plain loop over subsets, compiled because it runs 2^N x N^2 steps."""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def open_tour_times(first, step):  # pragma: no cover - compiled
    """first (N,): rest -> task j done; step (N, N): end of task i -> task j done (inf where
    the arm cannot). Returns (2^N,): the quickest tour through each subset, ending anywhere
    (0 for the empty set, inf where a task in it is out of reach)."""
    n = first.shape[0]
    full = 1 << n
    end = np.full((full, n), np.inf)  # end[S, j]: tour through S finishing with task j
    for j in range(n):
        end[1 << j, j] = first[j]
    best = np.full(full, np.inf)
    best[0] = 0.0
    for mask in range(1, full):
        low = mask & (mask - 1)
        if low != 0:
            for j in range(n):
                if mask >> j & 1:
                    prev = mask ^ (1 << j)
                    m = np.inf
                    for i in range(n):
                        if prev >> i & 1:
                            v = end[prev, i] + step[i, j]
                            if v < m:
                                m = v
                    end[mask, j] = m
        b = np.inf
        for j in range(n):
            if end[mask, j] < b:
                b = end[mask, j]
        best[mask] = b
    return best
