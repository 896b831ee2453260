"""A plan re-timed as early as its plan graph allows, with every wait at rest.

Each arm's trajectory is cut at the instants it is at rest into rigid pieces (its motions,
kept as planned; a designed contact, from the tool leaving its approach pose to its return
there, stays one piece) and the rests between them, where it stands still and may wait. The
re-timed plan runs every piece as planned and shifts it as early as the graph's edges allow,
shortening the rests to what the edges ask and nothing else: no arm ever stops mid-motion, so
the result is executable as it stands, within the same limits.

Why it is safe. The re-timed plan is an execution of the graph: each arm passes its nodes in
order along its own trajectory (a rest's nodes all stand at one configuration, passed while
it stands there), and no arm leaves a node before the nodes its edges name are reached. So it
keeps the graph's clearance (`core.model.schedule`). The earliest such times are the least
solution of "a piece starts after the one before it ends, and a node is left no earlier than
its edges allow", found by raising every start to what its constraints ask until none
changes; the plan's own times are a solution, so the result is never later than the plan.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.model.plan import Plan
from core.model.schedule import Schedule
from core.model.trajectory import Trajectory

TIME_TOL_S = 1e-7
MAX_SWEEPS = 10_000


@dataclass(frozen=True)
class Pieces:
    """One arm's rigid pieces, (P,) each: planned start and end [s]."""

    starts: np.ndarray
    ends: np.ndarray


def pieces(plan: Plan, r: int) -> Pieces:
    """Arm r's motions between rests, a designed contact kept whole (rests outside contacts
    are where it may wait)."""
    tr = plan.trajectories[r]
    rk = tr.rest_knots()
    name = plan.scene.arms[r].name
    spans = [(c.t0, c.t1) for rec in plan.tasks if rec.robot == name for c in rec.contacts]
    starts, ends = [], []
    for a, b in zip(rk[:-1], rk[1:]):
        t0, t1 = float(tr.times[a]), float(tr.times[b])
        moves = b > a + 1 or not np.allclose(tr.positions[a], tr.positions[b], atol=1e-12, rtol=0)
        inside = any(s0 - TIME_TOL_S <= t0 and t1 <= s1 + TIME_TOL_S for s0, s1 in spans)
        if not (moves or inside):
            continue  # a rest: the arm may wait here
        if ends and abs(ends[-1] - t0) <= TIME_TOL_S and any(s0 + TIME_TOL_S < t0 < s1 - TIME_TOL_S
                                                             for s0, s1 in spans):
            ends[-1] = t1  # within a contact: no wait between the two
        else:
            starts.append(t0)
            ends.append(t1)
    return Pieces(np.array(starts, float), np.array(ends, float))


def _locate(ps: Pieces, x: float) -> tuple[int, float | None]:
    """Where planned instant x lies: (p, offset) strictly inside piece p, else (p, None) at
    the rest before piece p (p = P: after the last piece)."""
    p = int(np.searchsorted(ps.ends, x - TIME_TOL_S))
    if p < len(ps.starts) and ps.starts[p] + TIME_TOL_S < x < ps.ends[p] - TIME_TOL_S:
        return p, float(x - ps.starts[p])
    return int(np.searchsorted(ps.ends, x + TIME_TOL_S, side="right")), None


@dataclass(frozen=True)
class Retimed:
    """New start times of every arm's pieces and what they make of the plan."""

    pieces: tuple[Pieces, ...]
    starts: tuple[np.ndarray, ...]
    """Per arm, (P_r,) new start of each piece [s]."""
    arrivals: tuple[np.ndarray, ...]
    """Per arm, (K_r,) when it arrives at each node of the graph [s]."""
    leaves: tuple[np.ndarray, ...]
    """Per arm, (K_r,) when it leaves each node [s]: at a rest, when its next piece starts
    (inf: it stays)."""

    def time(self, r: int, t: float | np.ndarray, *, leave: bool = False) -> np.ndarray:
        """Arm r's planned instant(s) t on the new clock: inside a piece, shifted with it; at
        a rest (or a piece's end or start), from the arrival there on, at most to when it
        leaves; with `leave`, an instant at a rest is when the arm leaves it (a departure:
        a task's start, a contact's first instant)."""
        t = np.atleast_1d(np.asarray(t, float))
        ps, S = self.pieces[r], self.starts[r]
        out = np.empty(len(t))
        for n, x in enumerate(t):
            p, offset = _locate(ps, float(x))
            if offset is not None:
                out[n] = S[p] + offset
                continue
            arrived = S[p - 1] + ps.ends[p - 1] - ps.starts[p - 1] if p > 0 else 0.0
            since = x - (ps.ends[p - 1] if p > 0 else 0.0)
            leaves = S[p] if p < len(S) else np.inf
            out[n] = leaves if leave and p < len(S) else min(arrived + max(since, 0.0), leaves)
        return out

    def trajectory(self, plan: Plan, r: int) -> Trajectory:
        tr, ps, S = plan.trajectories[r], self.pieces[r], self.starts[r]
        out = Trajectory.hold(tr.start, 0.0)
        for s, e, new in zip(ps.starts, ps.ends, S):
            part = tr.since(float(s)).until(float(e))
            out = out.then(part.shifted(new - s))
        return out

    def plan(self, plan: Plan) -> Plan:
        """`plan` with its trajectories, task records and carries on the new clock."""
        trajectories = tuple(self.trajectory(plan, r) for r in range(len(plan.trajectories)))
        return plan.on_clock(lambda r, x, leave: float(self.time(r, x, leave=leave)[0]), trajectories)


def earliest(plan: Plan, schedule: Schedule) -> Retimed | None:
    """The earliest starts of every arm's pieces that honour `schedule` (built from `plan`),
    or None if they did not settle (which a graph built from the plan cannot cause)."""
    R = len(plan.trajectories)
    ps = [pieces(plan, r) for r in range(R)]
    where = [[_locate(ps[r], float(x)) for x in schedule.times[r]] for r in range(R)]
    incoming: list[dict[int, list[tuple[int, int]]]] = [{} for _ in range(R)]
    for sa, sn, ta, tn in schedule.edges.tolist():
        incoming[ta].setdefault(tn, []).append((sa, sn))
    S = [np.zeros(len(ps[r].starts)) for r in range(R)]  # raised from zero to the least solution
    A = [np.zeros(len(schedule.times[r])) for r in range(R)]  # arrival at each node, on the new clock
    for _ in range(MAX_SWEEPS):
        changed = 0.0
        for r in range(R):
            P, dur = len(ps[r].starts), ps[r].ends - ps[r].starts
            held = {k: max(A[j][m] for j, m in src) for k, src in incoming[r].items()}
            k, K = 0, len(schedule.times[r])
            for p in range(P + 1):
                now = S[r][p - 1] + dur[p - 1] if p > 0 else 0.0  # arrived at the rest before piece p
                need = now
                while k < K and where[r][k][0] == p and where[r][k][1] is None:
                    A[r][k] = need  # passed while standing, once the nodes before it were left
                    need = max(need, held.get(k, 0.0))
                    k += 1
                if p == P:
                    break
                inner = []
                while k < K and where[r][k][0] == p and where[r][k][1] is not None:
                    inner.append((k, where[r][k][1]))
                    k += 1
                for kk, off in inner:
                    need = max(need, held.get(kk, 0.0) - off)
                changed = max(changed, need - S[r][p])
                S[r][p] = max(S[r][p], need)
                for kk, off in inner:
                    A[r][kk] = S[r][p] + off
        if changed <= 1e-12:
            leaves = []
            for r in range(R):
                Sx = np.append(S[r], np.inf)
                leaves.append(np.array([A[r][k] if off is not None else Sx[p] for k, (p, off) in enumerate(where[r])]))
            return Retimed(tuple(ps), tuple(S), tuple(A), tuple(leaves))
    return None
