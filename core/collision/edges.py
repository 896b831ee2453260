"""Many motions checked coarse to fine: a motion is free when every one of its samples is.

Most blocked motions show it at a sample in eight, so every motion's first and last sample
and every eighth one in between are checked first, in one batch, and the remaining samples
only of the motions still free, in a second batch. The verdicts are the same as checking
every sample (nothing is skipped for a motion that could still be free); blocked motions
cost a fraction of their samples.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence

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
    coarse = _coarse(edge, stride)
    idx = np.flatnonzero(coarse & ok[edge])
    np.logical_and.at(ok, edge[idx], free_at(idx))
    rest = np.flatnonzero(~coarse & ok[edge])
    if len(rest):
        np.logical_and.at(ok, edge[rest], free_at(rest))
    return ok


def first_free(edge: np.ndarray, n_edges: int, free_at: Callable[[np.ndarray], np.ndarray],
               groups: Sequence[Sequence[int]], stride: int = COARSE_STRIDE, known: np.ndarray | None = None) -> int:
    """Index of the first of `groups` (motion indices, in order of preference) whose motions
    are all free, or -1: the coarse samples of every motion in one batch, then the other
    samples group by group, in order, until a group is free. The answer of checking every
    sample of every group, without the remaining samples of the groups after the one taken
    (a polish that keeps the best of eight free moves checks about a quarter of them).

    Args:
        edge, free_at, known: as `edges_free`.
    """
    edge = np.asarray(edge, np.int64)
    ok = np.ones(n_edges, bool) if known is None else np.asarray(known, bool).copy()
    coarse = _coarse(edge, stride)
    idx = np.flatnonzero(coarse & ok[edge])
    np.logical_and.at(ok, edge[idx], free_at(idx))
    whole = np.zeros(n_edges, bool)  # every sample checked
    for i, g in enumerate(groups):
        g = np.asarray(g, np.int64)
        if not ok[g].all():
            continue
        todo = np.zeros(n_edges, bool)
        todo[g] = ~whole[g]
        rest = np.flatnonzero(~coarse & todo[edge])
        if len(rest):
            np.logical_and.at(ok, edge[rest], free_at(rest))
        whole[g] = True
        if ok[g].all():
            return i
    return -1


def _coarse(edge: np.ndarray, stride: int) -> np.ndarray:
    """(K,) the samples checked first: each motion's first, last and every `stride`-th."""
    order = np.argsort(edge, kind="stable")
    sorted_edge = edge[order]
    first = np.searchsorted(sorted_edge, sorted_edge, side="left")
    last = np.searchsorted(sorted_edge, sorted_edge, side="right") - 1
    rank = np.arange(len(edge)) - first
    coarse = np.zeros(len(edge), bool)
    coarse[order] = (rank % stride == 0) | (np.arange(len(edge)) == last)
    return coarse
