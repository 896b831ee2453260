"""Makespan estimates in which the arms wait for each other, to rank neighbours.

`estimate` ignores the other arms, which is exact where they keep apart and says nothing
where they share the workspace (bin-2: it hardly ranks random sequences by their planned
makespans). This model times the same
motions (straight, or along the estimate's static path where the straight line hits the
bins) but lets each one start only when it does not meet the motions of the pairs before
it in the sequence: both sampled at `samples` points in time, the arms as their covering
spheres. A motion that would meet one waits in steps of `wait_step_s`, as the planner's
direct motions do (earlier pairs keep their plans; later ones make way). It ignores escapes,
the tree search and detours, so it is still optimistic; how well each of the two ranks
planned makespans is what `benchmarks/bench_estimate.py` measures.

It costs milliseconds per sequence (the conflicts of each pair of motions are computed
once, when first needed), so the search uses it to pick which of the neighbours it
drew to plan, not to polish starts over thousands of them.
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np

from core.model.timing import path_times
from core.search.estimate import _carry, _StaticTiming, carrying
from core.search.sequence import Pair, Problem


@dataclass(frozen=True)
class _Motion:
    duration: float
    centres: np.ndarray
    """(K, S, 3) the arm's covering spheres at K instants evenly spread over the motion."""
    radii: np.ndarray
    """(S,)"""


class ConflictEstimate:
    """`estimate(seq)` with the arms waiting for each other (see the module docstring)."""

    def __init__(self, problem: Problem, *, samples: int = 8, wait_step_s: float = 0.05, max_wait_s: float = 20.0):
        self.problem = problem
        self.samples = samples
        self.wait_step_s = wait_step_s
        self.max_wait_s = max_wait_s
        self._timing = [_StaticTiming(problem, r) for r in range(problem.n_robots)]
        self._motions: dict = {}
        self._meets: dict = {}
        self._dwell = [t.dwell_s for t in problem.scenario.tasks]

    def __call__(self, seq: tuple[Pair, ...]) -> float:
        finishes = self.finishes(seq)
        return max(finishes) if finishes else 0.0

    def finishes(self, seq: tuple[Pair, ...]) -> list[float]:
        """When each pair is done [s] (non-decreasing under `Problem.serial`, as the planner's
        pairs; inf from a pair its robot cannot do)."""
        R = self.problem.n_robots
        line = self.problem.rule.timeline(R)
        last, free = [-1] * R, line.free
        out: list[float] = []
        # per arm, its motions so far in time order: keys, starts, ends (each arm's timeline only grows)
        keys: list[list] = [[] for _ in range(R)]
        starts: list[list[float]] = [[] for _ in range(R)]
        ends: list[list[float]] = [[] for _ in range(R)]
        for t, r in seq:
            goal = self.problem.reach.goals.get((t, r))
            if goal is None:
                return out + [float("inf")] * (len(seq) - len(out))
            s = free[r]
            confs, poses = goal.chain()
            chain = [(r, last[r], t, 0)] + [(r, t, t, k) for k in range(1, len(confs))]
            for key, at_pose in zip(chain, poses):
                m = self._motion(key)
                waited = 0.0
                while waited <= self.max_wait_s and self._meets_any(key, m, s, r, keys, starts, ends):
                    s += self.wait_step_s
                    waited += self.wait_step_s
                keys[r].append(key)
                starts[r].append(s)
                ends[r].append(s + m.duration)
                s += m.duration + (self._dwell[t] if at_pose else 0.0)
            out.append(float(line.finish(t, r, s)))
            last[r] = t
        return out

    # ------------------------------------------------------------------ helpers
    def _meets_any(self, key, m: _Motion, s: float, r: int, keys, starts, ends) -> bool:
        e = s + m.duration
        for b in range(len(keys)):
            if b == r:
                continue
            i = bisect.bisect_right(ends[b], s)  # the first of b's motions still under way at s
            while i < len(keys[b]) and starts[b][i] < e:
                if self._meets_at(key, m, s, keys[b][i], starts[b][i], ends[b][i]):
                    return True
                i += 1
        return False

    def _meets_at(self, key, m: _Motion, s: float, other, s2: float, e2: float) -> bool:
        hit = self._meets_table(key, other)
        if hit is None:
            return False
        K = self.samples
        ta = s + m.duration * np.arange(K) / (K - 1)
        inside = (ta >= s2) & (ta <= e2)
        if not inside.any():
            return False
        jb = np.clip(np.rint((ta[inside] - s2) / max(e2 - s2, 1e-9) * (K - 1)).astype(int), 0, K - 1)
        return bool(hit[np.flatnonzero(inside), jb].any())

    def _meets_table(self, ka, kb):
        """(K, K) whether sample i of motion ka meets sample j of motion kb (None: never)."""
        key = (ka, kb)
        if key not in self._meets:
            a, b = self._motion(ka), self._motion(kb)
            d = np.linalg.norm(a.centres[:, None, :, None, :] - b.centres[None, :, None, :, :], axis=-1)
            hit = (d < a.radii[None, None, :, None] + b.radii[None, None, None, :]).any(axis=(2, 3))
            self._meets[key] = hit if hit.any() else None
            self._meets[(kb, ka)] = None if self._meets[key] is None else hit.T
        return self._meets[key]

    def _motion(self, key) -> _Motion:
        """Motion `key` = (arm, from task (-1: rest), to task, k): k = 0 from the end of the
        first task to the start of the second's chain (`TaskGoal.chain`); k >= 1 within the
        task, chain configuration k-1 to k."""
        if key not in self._motions:
            r, p, t, k = key
            problem = self.problem
            arm = problem.scenario.scene.arms[r]
            goal = problem.reach.goals[(t, r)]
            confs = goal.chain()[0]
            if k == 0:
                qa = arm.rest if p < 0 else problem.reach.goals[(p, r)].chain()[0][-1]
                qb, carry = confs[0], None
            else:
                held = carrying(goal)[k - 1]
                qa, qb, carry = confs[k - 1], confs[k], _carry(problem, t, r, goal) if held else None
            path = self._timing[r].path(qa, qb, carry)  # as the plain estimate times it
            duration = float(path_times(path, arm.limits)[-1])
            c, rad = problem.checker.model.arm_spheres(r, arm.fk(_spread(path, self.samples)))
            self._motions[key] = _Motion(duration, c, rad)
        return self._motions[key]


def _spread(path: np.ndarray, k: int) -> np.ndarray:
    """(k, n) points evenly spread along a polyline (by joint-space length)."""
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    if cum[-1] < 1e-12:
        return np.repeat(path[:1], k, axis=0)
    s = np.linspace(0.0, cum[-1], k)
    i = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    f = ((s - cum[i]) / np.maximum(seg[i], 1e-12))[:, None]
    return path[i] + f * (path[i + 1] - path[i])
