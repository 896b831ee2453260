"""The node store of one ST-RRT* tree: growable arrays, parents, roots and children, with
pruned nodes masked out in place (indices stay valid)."""
from __future__ import annotations

import numpy as np

TRAPPED, ADVANCED, REACHED = 0, 1, 2
"""Outcomes of one extend step."""


class Tree:
    """Growable node arrays of one tree; dead nodes (pruned) stay in place, masked out."""

    def __init__(self, n: int):
        cap = 256
        self.q = np.empty((cap, n))
        self.t = np.empty(cap)
        self.parent = np.full(cap, -1, np.int64)
        self.root = np.full(cap, -1, np.int64)
        self.alive = np.zeros(cap, bool)
        self.children: list[list[int]] = []
        self.size = 0

    def add(self, q, t, parent: int) -> int:
        i = self.size
        if i == len(self.t):
            for name in ("q", "t", "parent", "root", "alive"):
                a = getattr(self, name)
                b = np.empty((2 * len(a),) + a.shape[1:], a.dtype)
                b[: len(a)] = a
                setattr(self, name, b)
        self.q[i], self.t[i], self.parent[i], self.alive[i] = q, t, parent, True
        self.root[i] = i if parent < 0 else self.root[parent]
        self.children.append([])
        if parent >= 0:
            self.children[parent].append(i)
        self.size += 1
        return i

    def count(self) -> int:
        return int(self.alive[: self.size].sum())

    def subtree(self, i: int) -> list[int]:
        out, stack = [], [i]
        while stack:
            j = stack.pop()
            out.append(j)
            stack.extend(self.children[j])
        return out

    def detach(self, i: int) -> None:
        p = self.parent[i]
        if p >= 0:
            self.children[p].remove(i)
        self.parent[i] = -1

    def kill(self, i: int) -> None:
        for j in self.subtree(i):
            self.alive[j] = False
        self.detach(i)

    def set_parent(self, i: int, p: int) -> None:
        self.detach(i)
        self.parent[i] = p
        self.children[p].append(i)
        r = self.root[p]
        for j in self.subtree(i):
            self.root[j] = r
