"""Starts in which the arms take turns where their workspaces overlap.

A sweep (`core.search.sweep`) keeps the arms apart by giving each its own region. Four arms
around one drawing cannot all keep apart that way: every split into four regions puts two
arms side by side somewhere, the plain estimate calls that free, and the planner then makes
one of them wait at nearly every task (such splits planned to several times their
estimate). Here each arm keeps a sweep's order of tasks, for a tour that hangs together,
but the timing is simulated with where every arm is: list scheduling over the estimate's
durations, in which an arm about to set off waits, takes another of its next few tasks, or
takes one of a neighbour's last ones, whenever its move or its task would meet another arm
where that arm is or moves at the time. Two arms meet when their covering spheres, at the
task's poses or along the straight joint motion between tasks, come within `MARGIN_M` (a
motion the planner lifts over the scene differs from the straight one by centimetres). An
arm with nothing left it can do goes back to rest, as its escape does.

The scheduled makespan is an estimate with the waits in it, so starts are ranked by it, and
the best one is polished on it. The sequence handed to the planner is in the order the
pairs set off (by finish time under the serial rule). The planner follows such a schedule
in free order, with each arm held where it finished for a while before its escape
(`PlannerSettings.escape_hover_s`): a serial rule, or escapes that set off at once, leave the
pairs planned in between a different world than the one scheduled.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from core.collision.kernels import spheres_meet
from core.model.budget import Deadline
from core.search.estimate import DurationTable
from core.search.sequence import Pair, Problem
from core.search.sweep import Sweep

MARGIN_M = 0.02
"""Covering spheres of two arms nearer than this meet (the planner's clearance and its
motions' departures from the straight line fit in it)."""
STEP_RAD = 0.15
"""Motions are sampled at most this far apart in any joint [rad]."""
WINDOWS = (4, 12)
"""How many of its next tasks an arm may choose from; each start is scheduled with each."""
POLISH_TRIES = 300
"""Moves tried by `polish` on the best schedule (a few milliseconds each once the arms'
footprints are made: seconds on 128 dots and four arms)."""
POLISH_SHARE = 0.15
"""At most this share of the time a search has left goes to polishing."""
REST = -1


@dataclass(frozen=True)
class Turns:
    """One scheduled start: the sequence, its scheduled makespan and the sweep it came from."""

    sequence: tuple[Pair, ...]
    makespan_s: float
    name: str
    times: tuple[tuple[float, float], ...] = ()
    """Per pair of `sequence`, when its arm sets off for it and when it is done, as scheduled."""
    tours: tuple[tuple[int, tuple[int, ...]], ...] = ()
    """(arm, its tasks in the order it prefers) it was scheduled from."""
    window: int = 4


@dataclass(frozen=True)
class _Print:
    """Where an arm is, as spheres: centres (K, 3), radii (K,), and the box (2, 3) they fill
    (lowest and highest corner)."""

    centres: np.ndarray
    radii: np.ndarray
    box: np.ndarray


class Footprints:
    """The covering spheres of each arm at each task (its chain's poses and the moves
    between them) and along each motion from one task (or rest) to the next, made when first
    asked for, and whether two of them meet. A footprint is named by an int: `task_id(j)`
    or `move_id(p, j)` (j or p `REST` for the rest pose), the same for every arm."""

    def __init__(self, problem: Problem, margin_m: float = MARGIN_M):
        self.problem, self.margin = problem, float(margin_m)
        self._n = problem.n_tasks + 1
        self._ids = self._n * (self._n + 1)  # task ids, then move ids
        self._prints: dict[tuple[int, int], _Print] = {}
        self._meets: dict[int, bool] = {}

    def task_id(self, j: int) -> int:
        return j + 1

    def move_id(self, p: int, j: int) -> int:
        return self._n * (p + 2) + j + 1

    def meet(self, a: int, ka: int, b: int, kb: int) -> bool:
        """Whether footprint `ka` of arm a meets footprint `kb` of arm b."""
        m = self._ids
        key = (a * m + ka) * (self.problem.n_robots * m) + b * m + kb
        hit = self._meets.get(key)
        if hit is None:
            fa, fb = self.footprint(a, ka), self.footprint(b, kb)
            hit = bool(spheres_meet(fa.centres, fa.radii, fa.box, fb.centres, fb.radii, fb.box, self.margin))
            self._meets[key] = hit
            self._meets[(b * m + kb) * (self.problem.n_robots * m) + a * m + ka] = hit
        return hit

    def footprint(self, r: int, k: int) -> _Print:
        """Footprint `k` of arm r, made when first asked for."""
        got = self._prints.get((r, k))
        if got is None:
            goals = self.problem.reach.goals
            if k < self._n:  # a task (or the rest pose)
                j = k - 1
                confs = np.stack(goals[(j, r)].chain()[0]) if j != REST else self._rest(r)[None]
            else:  # a move from the end of task p (or rest) to the start of task j (or rest)
                p, j = k // self._n - 2, k % self._n - 1
                qa = self._rest(r) if p == REST else goals[(p, r)].chain()[0][-1]
                qb = self._rest(r) if j == REST else goals[(j, r)].chain()[0][0]
                confs = np.vstack([qa, qb])
            got = self._prints[(r, k)] = self._spheres(r, _sampled(confs))
        return got

    def _rest(self, r: int) -> np.ndarray:
        return self.problem.scenario.scene.arms[r].rest

    def _spheres(self, r: int, q: np.ndarray) -> _Print:
        arm = self.problem.scenario.scene.arms[r]
        c, rad = self.problem.checker.model.arm_spheres(r, arm.fk(q))  # (K, S, 3), (S,)
        c = np.ascontiguousarray(c.reshape(-1, 3))
        rad = np.ascontiguousarray(np.tile(rad, len(q)))
        return _Print(c, rad, np.stack([(c - rad[:, None]).min(axis=0), (c + rad[:, None]).max(axis=0)]))


def _sampled(path: np.ndarray) -> np.ndarray:
    """(K, n) the polyline `path` (P, n) with points inserted so that no joint moves more
    than `STEP_RAD` between neighbours."""
    out = [path[:1]]
    for a, b in zip(path[:-1], path[1:]):
        k = max(1, math.ceil(float(np.max(np.abs(b - a))) / STEP_RAD))
        out.append(a + (b - a) * (np.arange(1, k + 1) / k)[:, None])
    return np.vstack(out)


def turn_starts(problem: Problem, table: DurationTable, sweeps: tuple[Sweep, ...], count: int,
                prints: Footprints | None = None, *, rng: np.random.Generator | None = None,
                polish_tries: int = POLISH_TRIES, deadline: Deadline = Deadline()) -> list[Turns]:
    """The `count` best schedules by makespan, each sequence once: every sweep of the whole
    team (every arm that reaches a task; smaller teams are the sweeps' own business)
    scheduled with each of `WINDOWS`, the best of them then polished (`polish`, with `rng`;
    not without one). None with fewer than three arms: two that keep apart need no turns.

    Args:
        deadline: the polish stops after `POLISH_SHARE` of the time it leaves (it tries all
            its moves when unbounded, so a run with an evaluation budget is reproducible)."""
    prints = prints or Footprints(problem)
    team = {r for r in range(problem.n_robots) if np.isfinite(table.first[r]).any()}
    found: dict[tuple[Pair, ...], Turns] = {}
    for sw in sweeps:
        tours: dict[int, list[int]] = {}
        for j, r in sw.sequence:
            tours.setdefault(r, []).append(j)
        if len(tours) < 3 or set(tours) != team:
            continue
        for w in WINDOWS:
            t = schedule(problem, table, tours, prints, window=w, name=f"{sw.name}, turns of {w}")
            if t is not None and problem.feasible(t.sequence):
                found.setdefault(t.sequence, t)
    best = sorted(found.values(), key=lambda t: (t.makespan_s, t.name))[:max(count, 0)]
    if best and rng is not None and polish_tries > 0:
        until = Deadline.after(POLISH_SHARE * deadline.left()) if deadline.bounded else Deadline()
        better = polish(problem, table, best[0], prints, rng, polish_tries, until)
        best = sorted({t.sequence: t for t in [better] + best}.values(), key=lambda t: t.makespan_s)[:count]
    return best


def polish(problem: Problem, table: DurationTable, start: Turns, prints: Footprints, rng: np.random.Generator,
           tries: int, until: Deadline = Deadline()) -> Turns:
    """Descent over the arms' tours with the scheduled makespan as the cost: `tries` random
    moves (a task to another arm that reaches it, a task elsewhere in its tour, a stretch of
    a tour reversed), each kept when its schedule ends sooner and every arm still has a
    task (the team stays whole); fewer if `until` passes first."""
    tours = {r: list(ids) for r, ids in start.tours}
    arms = sorted(tours)
    best = start
    for _ in range(tries):
        if until.passed():
            break
        new = {r: list(ids) for r, ids in tours.items()}
        a = arms[int(rng.integers(len(arms)))]
        kind = int(rng.integers(3))
        if not new[a]:
            continue
        if kind == 0:
            b = arms[int(rng.integers(len(arms)))]
            j = new[a].pop(int(rng.integers(len(new[a]))))
            if not math.isfinite(table.first[b, j]) or not new[a]:
                continue
            new[b].insert(int(rng.integers(len(new[b]) + 1)), j)
        elif kind == 1:
            j = new[a].pop(int(rng.integers(len(new[a]))))
            new[a].insert(int(rng.integers(len(new[a]) + 1)), j)
        else:
            i, k = sorted(int(x) for x in rng.integers(len(new[a]), size=2))
            new[a][i:k + 1] = new[a][i:k + 1][::-1]
        t = schedule(problem, table, new, prints, window=start.window, name=start.name)
        if t is not None and t.makespan_s < best.makespan_s - 1e-9 and problem.feasible(t.sequence):
            best, tours = t, new
    if best is not start:
        best = replace(best, name=f"{start.name}, polished")
    return best


def schedule(problem: Problem, table: DurationTable, tours: dict[int, list[int]], prints: Footprints, *,
             window: int = 4, steal_s: float = 0.3, retreat_s: float = 0.6, name: str = "") -> Turns | None:
    """List scheduling of the arms' `tours` (arm -> its tasks, in the order it prefers) with
    the arms waiting for each other (see the module docstring): the arm free soonest takes,
    of the next `window` tasks of its tour, the one it can finish soonest without meeting
    another arm; when none is free to take, a neighbour's last `window` ones (at `steal_s`
    more); else it waits for the next arm to finish, or, when no arm can go on, goes back to
    rest (`retreat_s`). None when the precedence or the reach leave a task undone."""
    arms = sorted(tours)
    every = {j for r in arms for j in tours[r]}
    left = set(every)
    free = dict.fromkeys(arms, 0.0)
    at = dict.fromkeys(arms, REST)
    occ: dict[int, list[list]] = {r: [[prints.task_id(REST), 0.0, math.inf]] for r in arms}  # [footprint, t0, t1]
    idle: set[int] = set()
    done: list[tuple[float, float, int, int]] = []  # (start, finish, task, arm)
    stalls = 0
    while left:
        active = [r for r in arms if r not in idle]
        if not active:
            return None
        r = min(active, key=lambda a: (free[a], a))
        t, p = free[r], at[r]
        taken = every - left
        ready = {j for j in left if problem.ready(j, taken)} if problem.precedence else None

        best: list = []  # [(finish + extra, start, duration, task)]: the best option so far

        def consider(ids, extra):
            """The options among `ids`, quickest first, until none can beat the best."""
            durs = [(table.first[r, j] if p == REST else table.step[r, p, j], j) for j in ids
                    if ready is None or j in ready]
            for d, j in sorted(durs):
                if not math.isfinite(d) or (best and t + d + extra >= best[0][0]):
                    break
                s = _earliest(prints, occ, r, p, j, t, d)
                if math.isfinite(s) and (not best or s + d + extra < best[0][0]):
                    best[:] = [(s + d + extra, s, d, j)]

        consider([j for j in tours[r] if j in left][:window], 0.0)
        if not best:
            for b in arms:
                if b != r:
                    consider([j for j in reversed(tours[b]) if j in left][:window], steal_s)
        if best:
            _, s, d, j = best[0]
            occ[r][-1][2] = s + d
            occ[r].append([prints.move_id(p, j), s, s + d])
            occ[r].append([prints.task_id(j), s, math.inf])
            free[r], at[r] = s + d, j
            left.discard(j)
            done.append((s, s + d, j, r))
            stalls = 0
            continue
        mine = any(math.isfinite(table.first[r, j] if p == REST else table.step[r, p, j]) for j in left)
        later = [free[b] for b in active if b != r and free[b] > t]
        if mine and later and stalls <= 2 * len(active):
            stalls += 1
            free[r] = min(later) + 1e-6
            continue
        stalls = 0
        if p != REST:  # back to rest: nothing to do here, or every arm waits for another
            occ[r][-1][2] = t + retreat_s
            occ[r].append([prints.move_id(p, REST), t, t + retreat_s])
            occ[r].append([prints.task_id(REST), t, math.inf])
            at[r] = REST
        free[r] = t + retreat_s
        if not mine:
            idle.add(r)
    key = (lambda e: (e[1], e[0])) if problem.serial else (lambda e: (e[0], e[1]))
    done.sort(key=key)
    return Turns(tuple((j, r) for _, _, j, r in done), max(f for _, f, _, _ in done), name,
                 tuple((a, f) for a, f, _, _ in done), tuple((r, tuple(tours[r])) for r in arms), window)


def _earliest(prints: Footprints, occ, r: int, p: int, j: int, t: float, d: float) -> float:
    """When, from `t` on, arm r may set off from p for task j (a move and task of `d` s)
    without meeting what the other arms occupy then (inf: an arm stays in the way)."""
    s = t
    mine = (prints.move_id(p, j), prints.task_id(j))
    changed = True
    while changed:
        changed = False
        for b, spans in occ.items():
            if b == r:
                continue
            for k in range(len(spans) - 1, -1, -1):
                fp, t0, t1 = spans[k]
                if t1 <= s:
                    break  # an arm's spans end in order: the earlier ones are over too
                # the move overlaps [t0, t1) while it lasts; the task from s on, for good
                if (t0 < s + d and prints.meet(r, mine[0], b, fp)) or prints.meet(r, mine[1], b, fp):
                    if math.isinf(t1):
                        return math.inf
                    s, changed = t1, True
    return s
