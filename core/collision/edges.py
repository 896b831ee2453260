"""Many motions checked coarse to fine: a motion is free when every one of its samples is.

Most blocked motions show it at a sample in eight, so every motion's first and last sample
and every eighth one in between are checked first, in one batch, and the remaining samples
only of the motions still free, in a second batch. The verdicts are the same as checking
every sample (nothing is skipped for a motion that could still be free); blocked motions
cost a fraction of their samples.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

COARSE_STRIDE = 8


def edges_free(edge: np.ndarray, n_edges: int, free_at: Callable[[np.ndarray], np.ndarray],
               stride: int = COARSE_STRIDE, known: np.ndarray | None = None) -> np.ndarray:
    """(n_edges,) True where every sample of the motion is free.

    Args:
        edge: (K,) motion index of each sample.
        free_at: (k,) sample indices -> (k,) whether those samples are free.
        known: (n_edges,) False for motions already known blocked (too quick for the joint
            limits, say): none of their samples is checked.
    """
    edge = np.asarray(edge, np.int64)
    ok = np.ones(n_edges, bool) if known is None else np.asarray(known, bool).copy()
    if len(edge) == 0:
        return ok
    order = np.argsort(edge, kind="stable")
    sorted_edge = edge[order]
    first = np.searchsorted(sorted_edge, sorted_edge, side="left")
    last = np.searchsorted(sorted_edge, sorted_edge, side="right") - 1
    rank = np.arange(len(edge)) - first
    coarse = np.zeros(len(edge), bool)
    coarse[order] = (rank % stride == 0) | (np.arange(len(edge)) == last)
    idx = np.flatnonzero(coarse & ok[edge])
    np.logical_and.at(ok, edge[idx], free_at(idx))
    rest = np.flatnonzero(~coarse & ok[edge])
    if len(rest):
        np.logical_and.at(ok, edge[rest], free_at(rest))
    return ok
