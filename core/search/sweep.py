"""Geometry-informed starts: every arm sweeps its own region of the table, all in the same
direction, so the arms stay apart for the whole plan.

The estimate (`core.search.estimate`) ignores collisions, so minimizing it alone (a random
start polished on it, or a min-max routing of the duration table) happily sends two arms to
neighbouring dots at the same moment, and such a routing plans far above its estimate. What
keeps the planner's makespan at its estimate is separation. Here the tasks are split into
one contiguous region per arm (slabs across an axis of the table, or sectors around the
tasks' centre, the arms in the order of their bases), the split balanced on the estimate,
and each arm visits its region in bands that advance the same way for every arm: when an arm
reaches the border it shares with the next one, that one has long moved on, and the plan
comes out at its estimate. Sweeping towards each other or apart on the same split plans far
worse, which is why candidates are ranked by the estimate plus the time two arms spend near
each other (`crowding`), not by the estimate alone. Teams of fewer arms are tried too: four
arms around one drawing crowd each other in every split, two of them do not.
"""
from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from core.search.estimate import DurationTable, estimate
from core.search.sequence import Pair, Problem
from core.search.timeline import INDEPENDENT, FinishRule

NEAR_M = 0.12
"""Two arms whose reach lines (base to task, on the table plane) come closer than this
while both work are counted as crowding each other."""
CROWDED_SHARE = 0.15
"""A start whose crowding exceeds this share of its estimate is not worth planning: the
arms cannot keep apart that way (four arms around one drawing; a drawing smaller than the
arms' spacing), and its plan is far above its estimate."""
AXES_DEG = (0.0, 45.0, 90.0, 135.0)
TIE_M = 0.01
"""Bases closer than this along a slab axis are level on it (`Sweep.variant`)."""


@dataclass(frozen=True)
class Sweep:
    """One structured start: the sequence, its estimate and how long arms crowd each other."""

    sequence: tuple[Pair, ...]
    estimate_s: float
    crowding_s: float
    name: str
    variant: bool = False
    """Another order of arms level along the slab axis (`Sweep.variant`)."""

    @property
    def score(self) -> float:
        """Estimate plus crowding: a crowded moment usually costs one arm a wait that long."""
        return self.estimate_s + self.crowding_s


def sweep_starts(problem: Problem, table: DurationTable, count: int = 2,
                 crowded_share: float | None = CROWDED_SHARE, ties: bool = False) -> list[Sweep]:
    """The `count` best structured starts by score (`choose` over `every_sweep`)."""
    return choose(every_sweep(problem, table), count, crowded_share, ties)


def every_sweep(problem: Problem, table: DurationTable) -> tuple[Sweep, ...]:
    """Every structured start, in the order they are made: per team of arms, per way of
    cutting the table (level orders included), both directions; none when there is one arm,
    too few tasks, or a start would break the user's precedence. A search makes them once."""
    if problem.n_robots < 2 or problem.n_tasks < 2 * problem.n_robots:
        return ()
    points = task_points(problem)
    bases = np.array([a.base[:2, 3] for a in problem.scenario.scene.arms])
    reach = np.isfinite(table.first)  # (R, N)
    out = []
    for arms in _teams(problem.n_robots):
        if not reach[list(arms)].any(axis=0).all():
            continue
        team = f"arms {'+'.join(problem.scenario.scene.arms[r].name for r in arms)}: "
        for name, u, v, order, variant in _families(points.mean(axis=1), bases[list(arms)]):
            for direction in (1.0, -1.0):
                sw = _sweep(problem, table, points, bases, u, v, tuple(arms[k] for k in order), direction,
                            f"{team}{name}, sweep {direction:+.0f}")
                if sw is not None and problem.feasible(sw.sequence):
                    out.append(replace(sw, variant=variant))
    return tuple(out)


def choose(sweeps: Sequence[Sweep], count: int = 2, crowded_share: float | None = CROWDED_SHARE,
           ties: bool = False) -> list[Sweep]:
    """The `count` best of `sweeps` by score, each sequence once, leaving out crowded ones
    (crowding over `crowded_share` of the estimate; None keeps them) and, unless `ties`, the
    level-order variants."""
    found: dict[tuple, Sweep] = {}
    for sw in sweeps:
        if (ties or not sw.variant) and (crowded_share is None or sw.crowding_s <= crowded_share * sw.estimate_s):
            found.setdefault(sw.sequence, sw)
    return sorted(found.values(), key=lambda s: (s.score, s.name))[:max(count, 0)]


def _teams(n_robots: int) -> list[tuple[int, ...]]:
    """Every set of at least two arms: with four arms around one drawing the uncrowded way
    may leave some of them at rest (the rest pose blocks nobody)."""
    return [t for k in range(n_robots, 1, -1) for t in itertools.combinations(range(n_robots), k)]


def task_points(problem: Problem) -> np.ndarray:
    """(N, 2, 2) where each task is on the table, twice: the dot, or the object's pick and
    place positions."""
    return np.array([t.table_points() for t in problem.scenario.tasks])


def _families(points: np.ndarray, bases: np.ndarray):
    """(name, sweep coordinate u (N,), band coordinate v (N,), arm order, variant) per way
    of cutting the table: slabs across each axis, and sectors around the tasks' centre.
    Variants are every other order of the arms whose bases are level along the axis (within
    `TIE_M`): which of them takes the slab further along is otherwise decided by the other
    coordinate, and the arms are not mirror images of each other
    (`SearchSettings.sweep_probes`)."""
    for deg in AXES_DEG:
        d = np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])
        n = np.array([-d[1], d[0]])
        order = tuple(int(r) for r in np.lexsort((bases @ n, bases @ d)))
        for k, o in enumerate(_level_orders(order, bases @ d)):
            yield f"slabs across {deg:.0f} deg" + (f" (order {k + 1})" if k else ""), points @ d, points @ n, o, k > 0
    c = points.mean(axis=0)
    ang = np.arctan2(*(points - c).T[::-1])
    base_ang = np.arctan2(*(bases - c).T[::-1])
    cut = _widest_gap(ang)  # sectors unrolled where the tasks leave the widest angular gap
    u = np.mod(ang - cut, 2 * math.pi)
    order = tuple(int(r) for r in np.argsort(np.mod(base_ang - cut, 2 * math.pi)))
    yield "sectors", u, np.linalg.norm(points - c, axis=1), order, False


def _level_orders(order: tuple[int, ...], along: np.ndarray) -> list[tuple[int, ...]]:
    """`order` first, then every order that permutes only the arms level along the axis."""
    groups: list[list[int]] = []
    for r in order:
        if groups and abs(along[r] - along[groups[-1][0]]) <= TIE_M:
            groups[-1].append(r)
        else:
            groups.append([r])
    out = [tuple(sum(p, [])) for p in itertools.product(*(
        [list(x) for x in itertools.permutations(g)] for g in groups))]
    return [order] + [o for o in out if o != order]


def _widest_gap(angles: np.ndarray) -> float:
    a = np.sort(angles)
    gaps = np.diff(np.concatenate([a, [a[0] + 2 * math.pi]]))
    k = int(np.argmax(gaps))
    return float(a[k] + gaps[k] / 2)


def _sweep(problem, table, points, bases, u, v, arm_order, direction, name) -> Sweep | None:
    """Split the tasks (sorted by u) into contiguous regions, one per arm in `arm_order`,
    balanced on each arm's estimated tour; each region visited in bands along u, advancing
    in `direction`, snaking along v."""
    by_u = np.argsort(u, kind="stable")
    R, N = len(arm_order), len(u)

    def tours(cuts):
        return {r: _bands(by_u[cuts[k]: cuts[k + 1]], u, v, direction) for k, r in enumerate(arm_order)}

    def ends(ts):
        return [_tour_end(table, r, ts[r]) for r in arm_order]

    cuts = [round(N * k / R) for k in range(R + 1)]
    ts = tours(cuts)
    times = ends(ts)
    for _ in range(4 * N):  # move one task across a border of the slowest region, while that helps
        k = int(np.argmax(times))
        moved = False
        for j in sorted((k - 1, k + 1), key=lambda j: times[j] if 0 <= j < R else math.inf):
            if not 0 <= j < R or cuts[k + 1] - cuts[k] <= 1:
                continue
            c = list(cuts)
            c[k if j < k else k + 1] += 1 if j < k else -1
            t2 = tours(c)
            e2 = ends(t2)
            if max(e2) < max(times) - 1e-9:
                cuts, ts, times, moved = c, t2, e2, True
                break
        if not moved:
            break
    if not math.isfinite(max(times)):
        return None
    seq = merge_tours(table, ts)
    if len(seq) != N:
        return None
    return Sweep(seq, estimate(table, seq), crowding(problem, table, seq, points, bases), name)


def probed_score(table: DurationTable, sweep: Sweep, prefix_makespan: float, n: int) -> float:
    """The sweep's estimate, scaled by how much later than estimated its first `n` pairs
    finished when planned (`evaluate(upto=n)`; inf if they could not be). Neither the
    estimate nor `crowding` sees how the arms' links meet: between grid-4's pens three arms
    whose sweeps score alike can plan to makespans more than twice apart, and their first
    fifth planned already tells them apart."""
    est = estimate(table, sweep.sequence[:n])
    if not math.isfinite(prefix_makespan) or est <= 0:
        return math.inf
    return sweep.estimate_s * max(prefix_makespan / est, 1.0)


def merge_tours(table: DurationTable, tours: dict[int, list[int]]) -> tuple[Pair, ...]:
    """One sequence from each arm's own order of tasks: the pairs by their estimated finish
    times, each arm on its own (so the sequence's estimate is the longest tour)."""
    finishes = [(f, j, r) for r, order in tours.items() for f, j in zip(_tour_times(table, r, order), order)]
    return tuple((int(j), int(r)) for _, j, r in sorted(finishes))


def _bands(ids: np.ndarray, u: np.ndarray, v: np.ndarray, direction: float) -> list[int]:
    """Tasks `ids` in bands across u (about sqrt(n / 2) of them), the bands in `direction`,
    each band run along v, alternately up and down."""
    if len(ids) == 0:
        return []
    uu, vv = u[ids] * direction, v[ids]
    n_bands = max(1, round(math.sqrt(len(ids) / 2)))
    lo, hi = uu.min(), uu.max()
    band = np.minimum(((uu - lo) / max(hi - lo, 1e-12) * n_bands).astype(int), n_bands - 1)
    out: list[int] = []
    for b in range(n_bands):
        sel = np.flatnonzero(band == b)
        sel = sel[np.argsort(vv[sel] * (1 if b % 2 == 0 else -1), kind="stable")]
        out += [int(ids[s]) for s in sel]
    return out


def _tour_end(table: DurationTable, r: int, order: list[int]) -> float:
    times = _tour_times(table, r, order)
    return float(times[-1]) if len(times) else 0.0


def _tour_times(table: DurationTable, r: int, order: list[int]) -> np.ndarray:
    """(len(order),) estimated finish times of arm r doing `order` on its own."""
    return _pair_times(table, [(j, r) for j in order], INDEPENDENT)[1]


def _pair_times(table: DurationTable, seq, rule: FinishRule) -> tuple[np.ndarray, np.ndarray]:
    """(len(seq),) twice: when each pair's arm sets off for it and when it finishes, by the
    estimate's durations under `rule`."""
    R = table.first.shape[0]
    line = rule.timeline(R)
    start, finish, last = np.zeros(len(seq)), np.zeros(len(seq)), [-1] * R
    for k, (j, r) in enumerate(seq):
        d = table.first[r, j] if last[r] < 0 else table.step[r, last[r], j]
        start[k] = line.free[r]
        finish[k] = line.finish(j, r, line.free[r] + d)
        last[r] = j
    return start, finish


def crowding(problem: Problem, table: DurationTable, seq: tuple[Pair, ...], points: np.ndarray,
             bases: np.ndarray, near_m: float = NEAR_M) -> float:
    """Seconds during which two arms, by the estimate's timeline, work on tasks whose reach
    lines (from the arm's base to the task's points (N, 2, 2) on the table plane) pass within
    `near_m` of each other; summed over pairs of arms."""
    start, finish = _pair_times(table, seq, table.rule)
    arms = np.array([r for _, r in seq])
    a = bases[arms]
    b = points[[j for j, _ in seq]]  # (len, 2, 2)
    overlap = np.minimum(finish[:, None], finish[None, :]) - np.maximum(start[:, None], start[None, :])
    cand = np.argwhere((overlap > 0) & (arms[:, None] < arms[None, :]))
    if len(cand) == 0:
        return 0.0
    i, k = cand[:, 0], cand[:, 1]
    dist = np.minimum.reduce([_segment_distance(a[i], b[i, x], a[k], b[k, y]) for x in (0, 1) for y in (0, 1)])
    return float(overlap[i, k][dist < near_m].sum())


def _segment_distance(p0, p1, q0, q1) -> np.ndarray:
    """(E,) distances between 2D segments p0-p1 and q0-q1 (E, 2) (0 where they cross)."""
    def cross(a, b):
        return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]

    def point_seg(p, a, b):
        ab = b - a
        t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18), 0, 1)
        return np.linalg.norm(a + t[:, None] * ab - p, axis=1)

    r, s = p1 - p0, q1 - q0
    den = cross(r, s)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = cross(q0 - p0, s) / den
        w = cross(q0 - p0, r) / den
    crossing = (np.abs(den) > 1e-12) & (t >= 0) & (t <= 1) & (w >= 0) & (w <= 1)
    d = np.minimum.reduce([point_seg(p0, q0, q1), point_seg(p1, q0, q1), point_seg(q0, p0, p1), point_seg(q1, p0, p1)])
    return np.where(crossing, 0.0, d)
