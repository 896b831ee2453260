"""ST-RRT*'s solutions: rewiring the goal tree through a new connection, keeping the best
start-to-goal path found so far, and pruning both trees by it (OMPL's `STRRTstar`, as
`core.motion.strrt` runs it)."""
from __future__ import annotations

import math

import numpy as np

from core.motion.query import EPS as _EPS
from core.motion.strrt_tree import REACHED as _REACHED

_TIME_WEIGHT = 0.5


class Solutions:
    """The solution bookkeeping of one ST-RRT* run (`strrt._Run`, which holds the trees,
    the time bound and the solutions these methods read and update)."""

    def _rewire_goal(self, added: int) -> bool:
        """Hang earlier goal-tree neighbours of `added` below it when that reaches an earlier
        goal; True if a connected node thereby arrives earlier than the current best."""
        g = self.goal_tree
        n = g.size
        ds = self._space(g.q[:n], g.q[added])
        dt = g.t[added] - g.t[:n]  # neighbour earlier than added: it moves forward to added
        d = (1 - _TIME_WEIGHT) * ds + _TIME_WEIGHT * dt
        goal_t = g.t[g.root[:n]]
        ok = g.alive[:n] & (dt > _EPS) & (ds <= dt + 1e-7) & (goal_t > g.t[g.root[added]] + _EPS)
        ok[added] = False
        cand = np.flatnonzero(ok)
        if len(cand) == 0:
            return False
        k = int(math.ceil(self.k_rrt * math.log(g.count() + 1)))
        cand = cand[np.argsort(d[cand], kind="stable")][:k]
        # a node cannot be rewired below its own descendant
        anc, j = set(), added
        while j >= 0:
            anc.add(j)
            j = g.parent[j]
        cand = np.array([c for c in cand if c not in anc], np.int64)
        if len(cand) == 0:
            return False
        free = self.world.motions_free(g.q[cand], g.t[cand], np.broadcast_to(g.q[added], (len(cand), g.q.shape[1])),
                                       np.full(len(cand), g.t[added]))
        improved = False
        connected = {c[0] for c in self.connections}
        for c in cand[free]:
            g.set_parent(int(c), added)
            if any(j in connected for j in g.subtree(int(c))):
                improved = True
        return improved and g.t[g.root[added]] < self.time_bound

    def _update_solution(self) -> None:
        """Take the best live connection as the solution; tighten the bound and prune."""
        while True:
            best, pair = self.best_time, None
            for gi, si in self.connections:
                if self.goal_tree.alive[gi] and self.start_tree.alive[si]:
                    tg = float(self.goal_tree.t[self.goal_tree.root[gi]])
                    if tg < best - 1e-9:
                        best, pair = tg, (gi, si)
            if pair is None:
                return
            self.solutions += 1
            if self.solutions == 1:
                self.first_time = best
            self.best_time = best
            self.best_path = self._path(*pair)
            self.bounded = True
            self.time_bound = best
            self.old_goals += self.new_goals
            self.new_goals = []
            self._prune()

    def _path(self, gi: int, si: int):
        chain_s, j = [], si
        while j >= 0:
            chain_s.append(j)
            j = int(self.start_tree.parent[j])
        chain_s.reverse()
        chain_g, j = [], gi
        while j >= 0:
            chain_g.append(j)
            j = int(self.goal_tree.parent[j])
        t = np.concatenate([self.start_tree.t[chain_s], self.goal_tree.t[chain_g]])
        q = np.vstack([self.start_tree.q[chain_s], self.goal_tree.q[chain_g]])
        keep = np.concatenate([[True], np.diff(t) > _EPS])
        return t[keep], q[keep]

    def _prune(self) -> None:
        st, g, qg = self.start_tree, self.goal_tree, self.query.q_goal
        # start tree: drop nodes that cannot reach the goal within the bound
        n = st.size
        late = st.alive[:n] & (st.t[:n] + self._space(st.q[:n], qg) > self.time_bound + 1e-9)
        late[0] = False
        for i in np.flatnonzero(late):
            if st.alive[i]:
                st.kill(int(i))
        # goal tree: remove goals beyond the bound, try to re-attach their subtrees
        valid = [i for i in self.old_goals if g.alive[i] and g.t[i] <= self.time_bound + 1e-9]
        invalid = [i for i in self.old_goals if g.alive[i] and g.t[i] > self.time_bound + 1e-9]
        self.old_goals = valid
        for r in invalid:
            queue = list(g.children[r])
            for c in queue:
                g.detach(c)
            g.alive[r] = False
            while queue:
                c = queue.pop(0)
                attached = False
                if valid and g.t[c] + float(self._space(g.q[c], qg)) <= self.time_bound + 1e-9:
                    # mark the subtree dead while the rest of the tree tries to reach it
                    sub = g.subtree(c)
                    g.alive[sub] = False
                    gs, last = self._connect(g, False, g.q[c].copy(), float(g.t[c]))
                    if gs == _REACHED:
                        p = int(g.parent[last])
                        g.alive[sub] = True
                        g.alive[last] = False
                        g.detach(last)
                        g.set_parent(c, p)
                        attached = True
                if not attached:
                    kids = list(g.children[c])
                    for k in kids:
                        g.detach(k)
                    g.alive[c] = False
                    queue.extend(kids)
