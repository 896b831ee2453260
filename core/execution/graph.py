"""The temporal plan graph of a timed plan (`core.model.schedule`): node chains cut from each
arm's trajectory, and the edges that order every pair of segments that could meet.

Each arm's chain has a node every `resolution_s` of its trajectory, at every task's start and
finish, and where it picks or places. Then, for every two arms, the segment pairs that are not
proven apart whatever their timing (`core.verify.sweeps.segment_conflicts`, the verifier's
own certified bounds) are ordered as the timed plan has them: if arm j's segment is over
before arm i's starts there, arm i waits at the start of its segment until arm j has arrived
at the end of its own, and the other way round. A conflicting pair that overlaps in the plan's
time (the arms pass near each other at once, or one follows the other closely) cannot be
ordered at that resolution: both segments are split at their middle and the pairs checked
again, until every conflict is ordered. This ends because the plan keeps its clearance at
every instant and the graph asks for `slack_m` less: as segments shrink, their bounds approach
the distance at the same instant. The user's precedence between tasks of different arms adds
an edge from the finish of the one to the start of the other. Redundant edges (implied by
others through the chains) are dropped last.

Every edge points forward in the plan's time (its source node is no later than its target
node), so the graph has no cycle and the timed plan is one of its executions.
"""
from __future__ import annotations

from functools import partial

import numpy as np

from core.model.errors import CoreError
from core.model.plan import Plan
from core.model.schedule import Schedule, segments_ordered
from core.verify.sweeps import SegmentBounds, segment_conflicts

RESOLUTION_S = 0.05
"""The longest segment of a chain [s] (finer where arms come near)."""
SLACK_M = 0.001
"""The graph keeps the plan's clearance less this [m]: what lets the splitting end."""
MIN_SEGMENT_S = 1e-4
CELL_ORDER_S = 0.25
"""Stretches up to this long [s] that the plan's time orders are ordered by one edge, not
pair by pair."""
MAX_ROUNDS = 14
TIME_TOL_S = 1e-9


def build_schedule(plan: Plan, clearance_m: float, precedence: tuple[tuple[str, str], ...] = (), *,
                   resolution_s: float = RESOLUTION_S, slack_m: float = SLACK_M) -> Schedule:
    """The plan graph of `plan`, keeping `clearance_m - slack_m` (at least 0) between the arms
    in every execution that honours it. `precedence`: (task, task) names, the first done
    before the second starts. A `CoreError` says which arms could not be ordered, and where."""
    need = max(clearance_m - slack_m, 0.0)
    R = len(plan.scene.arms)
    sb = SegmentBounds(plan)
    times = [_nodes(plan, r, resolution_s) for r in range(R)]
    edges: set[tuple[int, float, int, float]] = set()  # (arm, arrival time, arm, leave time)
    for _ in range(MAX_ROUNDS):
        extra = [set() for _ in range(R)]
        for i in range(R):
            for j in range(i + 1, R):
                ti, tj = times[i], times[j]
                lasts = (len(ti) - 2, len(tj) - 2)
                known = _ordering(times, edges, i, j)
                def orderable(k, b, ti=ti, tj=tj, known=known):
                    """Ordered already, or by the plan's time: the capsules' bound is enough."""
                    return _ordered(k, b, *known) or any(_in_time_order(ti, tj, k, k + 1, b, b + 1))

                skip = partial(segments_ordered, *known)
                settle = _short_and_ordered(ti, tj, i, j, edges)
                cells = [((ti[c.k], ti[c.k + 1], c.k == lasts[0]), (tj[c.b], tj[c.b + 1], c.b == lasts[1]), c)
                         for c in segment_conflicts(sb, i, j, ti, tj, need, ordered=orderable, skip=skip,
                                                    settle=settle)
                         if not _ordered(c.k, c.b, *known)]
                _refine(sb, i, j, cells, need, edges, extra, plan)
        if not any(extra):  # every conflict ordered where it was found: the next round would find them all so
            break
        times = [np.unique(np.concatenate([t, sorted(x)])) for t, x in zip(times, extra)]
    else:
        raise CoreError("no plan graph: its conflicts were still being ordered after "
                        f"{MAX_ROUNDS} rounds")
    index = [{float(x): n for n, x in enumerate(t)} for t in times]
    node_edges = [(a, index[a][ta], b, index[b][tb]) for a, ta, b, tb in edges]
    node_edges += _precedence_edges(plan, times, precedence)
    arms = plan.scene.arms
    schedule = Schedule(tuple(a.name for a in arms), tuple(tuple(a.model.joint_names) for a in arms),
                        tuple(times), tuple(tr.at(t) for tr, t in zip(plan.trajectories, times)),
                        np.unique(np.array(node_edges, np.int64).reshape(-1, 4), axis=0), need, resolution_s)
    return reduced(schedule)


def _nodes(plan: Plan, r: int, resolution_s: float) -> np.ndarray:
    """Node times of arm r: a grid over its trajectory (at least one segment) and every
    instant its tasks begin, end, pick or place."""
    tr = plan.trajectories[r]
    end = max(tr.end_time, 2 * MIN_SEGMENT_S)  # an arm that never moves: one segment, where it stays
    n = max(int(np.ceil(end / resolution_s - 1e-9)), 1)
    name = plan.scene.arms[r].name
    marks = [x for rec in plan.tasks if rec.robot == name for x in (rec.start_s, rec.finish_s)]
    marks += [x for track in plan.objects for c in track.carries if c.arm == r for x in (c.t_pick, c.t_place)]
    t = np.unique(np.concatenate([np.linspace(0.0, end, n + 1), np.clip(np.array(marks, float), 0.0, end)]))
    keep = np.concatenate([[True], np.diff(t) > 1e-6])
    keep[-1] = True
    t = t[keep]
    return t if np.diff(t).min(initial=1.0) > 1e-6 else np.delete(t, -2)


def _ordering(times, edges, i: int, j: int):
    """What orders segments of arms i and j so far: per segment of each, the arrival the
    other must have made (through direct edges only; the rounds close the rest)."""
    ti, tj = times[i], times[j]
    need_j = np.full(len(ti) - 1, -1)  # segment k of i starts after j arrived at node need_j[k]
    need_i = np.full(len(tj) - 1, -1)
    for a, ta, b, tb in edges:
        if (a, b) == (j, i):
            k = int(np.searchsorted(ti, tb - TIME_TOL_S))
            m = int(np.searchsorted(tj, ta - TIME_TOL_S))
            need_j[k:] = np.maximum(need_j[k:], m)
        elif (a, b) == (i, j):
            k = int(np.searchsorted(tj, tb - TIME_TOL_S))
            m = int(np.searchsorted(ti, ta - TIME_TOL_S))
            need_i[k:] = np.maximum(need_i[k:], m)
    return need_j, need_i


def _ordered(k: int, b: int, need_j: np.ndarray, need_i: np.ndarray) -> bool:
    """Whether segments k of arm i and b of arm j are ordered by the edges so far."""
    return bool(segments_ordered(need_j, need_i, k, k + 1, b, b + 1))


def _in_time_order(ti, tj, k0, k1, b0, b1):
    """(arm j's segments b0..b1-1 all over before arm i's k0.. start, arm i's k0..k1-1 all over
    before arm j's b0.. start) in the plan's own time; an arm's last segment is never over.
    Scalars or arrays of cells alike."""
    j_first = (b1 - 1 < len(tj) - 2) & (tj[b1] <= ti[k0] + TIME_TOL_S)
    i_first = (k1 - 1 < len(ti) - 2) & (ti[k1] <= tj[b0] + TIME_TOL_S)
    return j_first, i_first


def _short_and_ordered(ti, tj, i, j, edges):
    """Cells at most `CELL_ORDER_S` long on both sides that the plan's time orders as a whole:
    one edge orders them all (an arm may wait a little longer than a finer graph would ask)."""
    def settle(k0, k1, b0, b1):
        short = (ti[k1] - ti[k0] <= CELL_ORDER_S) & (tj[b1] - tj[b0] <= CELL_ORDER_S)
        j_first, i_first = _in_time_order(ti, tj, k0, k1, b0, b1)
        j_first, i_first = short & j_first, short & ~j_first & i_first
        for c in np.flatnonzero(j_first):
            edges.add((j, float(tj[b1[c]]), i, float(ti[k0[c]])))
        for c in np.flatnonzero(i_first):
            edges.add((i, float(ti[k1[c]]), j, float(tj[b0[c]])))
        return j_first | i_first
    return settle


def _refine(sb, i, j, cells, need, edges, extra, plan) -> None:
    """Order conflicts of two stretches each (cells [(stretch of arm i, stretch of arm j,
    the conflict)], a stretch (start, end, extended: the arm's last one, which it never
    leaves)): as the plan's time has them, or, where they overlap in it, by halves, those
    halves that still conflict ordered the same way. All cells of one depth are bounded in
    one batch."""
    work = [(wi, wj, c, 0) for wi, wj, c in cells]
    while work:
        split = []
        for (a0, a1, xi), (b0, b1, xj), conflict, depth in work:
            if not xj and b1 <= a0 + TIME_TOL_S:
                edges.add((j, float(b1), i, float(a0)))
                continue
            if not xi and a1 <= b0 + TIME_TOL_S:
                edges.add((i, float(a1), j, float(b0)))
                continue
            halves_i = _halves(a0, a1, xi)
            halves_j = _halves(b0, b1, xj)
            if (len(halves_i) == 1 and len(halves_j) == 1) or depth > 40:
                names = plan.scene.arms
                raise CoreError(f"no plan graph: {names[i].name} and {names[j].name} pass within "
                                f"{max(conflict.bound_m, 0) * 1000:.1f} mm near t={a0:.3f} s ({conflict.pair[0]} / "
                                f"{conflict.pair[1]}), too near to order at {need * 1000:g} mm")
            if len(halves_i) == 2:
                extra[i].add(float(halves_i[0][1]))
            if len(halves_j) == 2:
                extra[j].add(float(halves_j[0][1]))
            split += [(hi, hj, conflict, depth + 1) for hi in halves_i for hj in halves_j]
        if not split:
            return
        arr = np.array([[hi[0], hi[1], hj[0], hj[1]] for hi, hj, _, _ in split])
        margin = sb.bounds(i, j, arr[:, 0], arr[:, 1], arr[:, 2], arr[:, 3], need, exact=True)[0]
        work = [cell for cell, m in zip(split, margin) if m < 0]


def _halves(t0: float, t1: float, extended: bool):
    if t1 - t0 <= 2 * MIN_SEGMENT_S:
        return [(t0, t1, extended)]
    mid = (t0 + t1) / 2
    return [(t0, mid, False), (mid, t1, extended)]


def _precedence_edges(plan: Plan, times, precedence) -> list[tuple[int, int, int, int]]:
    records = {rec.task: rec for rec in plan.tasks}
    index = {a.name: r for r, a in enumerate(plan.scene.arms)}
    out = []
    for first, then in precedence:
        a, b = records.get(first), records.get(then)
        if a is None or b is None or a.robot == b.robot:
            continue  # one arm keeps its own order
        ra, rb = index[a.robot], index[b.robot]
        src = int(np.searchsorted(times[ra], a.finish_s - 1e-6))
        dst = int(np.searchsorted(times[rb], b.start_s + 1e-6) - 1)
        if dst >= 0:
            out.append((ra, min(src, len(times[ra]) - 1), rb, dst))
    return out


def reduced(schedule: Schedule) -> Schedule:
    """The same graph without the edges the others imply (through the chains, transitively)."""
    V, cycle = schedule.knowledge()
    if V is None:
        raise CoreError(f"the plan graph has a cycle: {cycle}")
    R = len(schedule.arms)
    incoming: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for sa, sn, ta, tn in schedule.edges.tolist():
        incoming.setdefault((ta, tn), []).append((sa, sn))
    def known(j, m):
        """What arm j having reached node m implies: its own m, and all it knew on leaving m - 1."""
        v = V[j][m - 1].copy() if m > 0 else np.full(R, -1, np.int64)
        v[j] = max(v[j], m)
        return v

    keep = []
    for (i, k), sources in incoming.items():
        base = V[i][k - 1].copy() if k > 0 else np.full(R, -1, np.int64)
        mine = {s: known(*s) for s in set(sources)}
        left = sorted(mine, key=lambda s: s[1])
        for s in list(left):
            others = [mine[o] for o in left if o != s]
            implied = max([base[s[0]]] + [int(v[s[0]]) for v in others])
            if s[1] <= implied:
                left.remove(s)
        keep += [(sa, sn, i, k) for sa, sn in left]
    edges = np.array(sorted(keep), np.int64).reshape(-1, 4)
    return Schedule(schedule.arms, schedule.joints, schedule.times, schedule.positions, edges,
                    schedule.clearance_m, schedule.resolution_s)
