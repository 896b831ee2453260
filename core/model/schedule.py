"""A plan as a temporal plan graph: each arm's trajectory cut into a chain of nodes, and
cross-arm edges that order the arms where their motions could meet.

Semantics. Arm i passes its nodes 0, 1, ... in order and follows its planned trajectory
between two of them, at whatever pace its controller keeps; it may stop at a node. Segment k
of arm i is its motion from node k to node k+1 (the last segment: standing at the last node
for good). An edge (j, m) -> (i, k) holds arm i at node k until arm j has arrived at node m:
arm i does not start segment k before arm j has finished segment m-1.

Why the edges keep the arms apart. The graph is built (`core.execution.graph`) so that for
every two segments, one of each of two arms, that could come nearer than `clearance_m` while
both are anywhere inside them, one is ordered before the other through the edges and the
chains. An execution that honours the edges therefore never has two arms inside such a pair
of segments at the same time, and every other pair of segments was proven apart over all of
its positions, whatever the timing. `core.verify.schedule` checks that from the file.

Why no arm waits forever. With events A(i, k) (arm i arrives at node k) and L(i, k) (it
leaves node k), the chains give A(i, k) -> L(i, k) -> A(i, k+1) and each edge (j, m) -> (i, k)
gives A(j, m) -> L(i, k). Executions honouring the edges exist, and none can get stuck, exactly
when this event graph has no cycle (`Schedule.knowledge` finds one if there is). A graph built
from a timed plan has every edge pointing forward in the plan's own time, so it never does.
"""
from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from core.model.errors import CoreError

SCHEMA = "multi-arm-plan-graph/1"


@dataclass(frozen=True)
class Schedule:
    """Node chains (one per arm) and cross-arm edges; see the module docstring."""

    arms: tuple[str, ...]
    joints: tuple[tuple[str, ...], ...]
    """Per arm, its joint names (the URDF's, as in the CSV)."""
    times: tuple[np.ndarray, ...]
    """Per arm, (K_i,) increasing times of its nodes on the plan's clock [s]; the first is 0."""
    positions: tuple[np.ndarray, ...]
    """Per arm, (K_i, n_i) joint positions at its nodes [rad]."""
    edges: np.ndarray
    """(E, 4) int: source arm, source node, target arm, target node. The target arm waits at
    its target node until the source arm has arrived at its source node."""
    clearance_m: float
    """What every execution honouring the edges keeps between the arms (and what they carry)."""
    resolution_s: float
    """The longest segment [s]: where arms come near, segments are split finer."""

    @property
    def n_nodes(self) -> int:
        return int(sum(len(t) for t in self.times))

    def knowledge(self) -> tuple[list[np.ndarray] | None, list[tuple[int, int]]]:
        """Per arm, (K_i, R) int: for each node k, the latest node of every arm known to be
        arrived at whenever arm i leaves node k (-1: none; its own column is k), through the
        edges and the chains, transitively. Or (None, cycle): leave events (arm, node) that
        wait for each other, when the event graph has a cycle."""
        R = len(self.arms)
        K = [len(t) for t in self.times]
        incoming: dict[tuple[int, int], list[tuple[int, int]]] = {}
        for sa, sn, ta, tn in self.edges.tolist():
            incoming.setdefault((ta, tn), []).append((sa, sn))
        # leave event (i, k) depends on leave (i, k-1) and, per edge (j, m), on leave (j, m-1)
        deps: dict[tuple[int, int], list[tuple[int, int]]] = {}
        users: dict[tuple[int, int], list[tuple[int, int]]] = {}
        for i in range(R):
            for k in range(K[i]):
                d = [(i, k - 1)] if k > 0 else []
                d += [(j, m - 1) for j, m in incoming.get((i, k), []) if m > 0]
                deps[(i, k)] = d
                for x in d:
                    users.setdefault(x, []).append((i, k))
        missing = {e: len(d) for e, d in deps.items()}
        ready = [e for e, n in missing.items() if n == 0]
        V = [np.full((K[i], R), -1, np.int64) for i in range(R)]
        done = 0
        while ready:
            i, k = ready.pop()
            done += 1
            v = V[i][k - 1].copy() if k > 0 else np.full(R, -1, np.int64)
            v[i] = k
            for j, m in incoming.get((i, k), []):
                if m > 0:
                    v = np.maximum(v, V[j][m - 1])
                v[j] = max(v[j], m)
            V[i][k] = v
            for u in users.get((i, k), []):
                missing[u] -= 1
                if missing[u] == 0:
                    ready.append(u)
        if done < len(deps):
            stuck = sorted(e for e, n in missing.items() if n > 0)
            return None, _a_cycle(stuck, deps)
        return V, []

    def to_dict(self) -> dict:
        return {
            "schema": SCHEMA,
            "semantics": "each arm passes its nodes in order, following its trajectory in plan.json between "
                         "two; an edge holds the 'to' arm at its node until the 'from' arm has arrived at its "
                         "node. Every execution honouring the edges keeps clearance_m between the arms.",
            "clearance_m": self.clearance_m,
            "resolution_s": self.resolution_s,
            "arms": [{"name": name, "joints": list(joints),
                      "nodes": [{"t": float(t), "q": [float(x) for x in q]} for t, q in zip(times, pos)]}
                     for name, joints, times, pos in zip(self.arms, self.joints, self.times, self.positions)],
            "edges": [{"from": {"arm": self.arms[sa], "node": sn}, "to": {"arm": self.arms[ta], "node": tn}}
                      for sa, sn, ta, tn in self.edges.tolist()],
        }

    def write(self, path: str) -> None:
        with open(path, "w") as f:
            json.dump(self.to_dict(), f, indent=1)

    @staticmethod
    def from_dict(data: dict, where: str = "schedule.json") -> Schedule:
        """The schedule in `data` (as `to_dict` writes it); a `CoreError` naming the field that is wrong."""
        try:
            if data.get("schema") != SCHEMA:
                raise CoreError(f"{where}: schema is {data.get('schema')!r}, expected {SCHEMA!r}")
            arms = tuple(str(a["name"]) for a in data["arms"])
            index = {a: r for r, a in enumerate(arms)}
            times = tuple(np.array([n["t"] for n in a["nodes"]], float) for a in data["arms"])
            positions = tuple(np.array([n["q"] for n in a["nodes"]], float) for a in data["arms"])
            edges = []
            for e, edge in enumerate(data["edges"]):
                src, dst = edge["from"], edge["to"]
                for end in (src, dst):
                    if end["arm"] not in index:
                        raise CoreError(f"{where}: edge {e} names arm {end['arm']!r}, not one of {list(arms)}")
                    r = index[end["arm"]]
                    if not 0 <= int(end["node"]) < len(times[r]):
                        raise CoreError(f"{where}: edge {e}: arm {end['arm']} has no node {end['node']}")
                edges.append((index[src["arm"]], int(src["node"]), index[dst["arm"]], int(dst["node"])))
            for r, t in enumerate(times):
                if len(t) == 0 or np.any(np.diff(t) <= 0):
                    raise CoreError(f"{where}: arm {arms[r]}: node times must be increasing")
            return Schedule(arms, tuple(tuple(a.get("joints", ())) for a in data["arms"]), times, positions,
                            np.array(edges, np.int64).reshape(-1, 4), float(data["clearance_m"]),
                            float(data["resolution_s"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise CoreError(f"{where}: not a plan graph ({type(exc).__name__}: {exc})") from exc

    @staticmethod
    def read(path: str) -> Schedule:
        try:
            with open(path) as f:
                data = json.load(f)
        except (OSError, ValueError) as exc:
            raise CoreError(f"cannot read {path}: {exc}") from exc
        return Schedule.from_dict(data, path)


def segments_ordered(after_j: np.ndarray, after_i: np.ndarray, k0, k1, b0, b1):
    """Whether every pair of segments k0..k1-1 of arm i and b0..b1-1 of arm j is ordered, given
    per segment of each arm the latest node of the other arm known to be reached when it starts
    (`after_j` (K_i - 1,) and `after_i` (K_j - 1,); -1: none). Arm j's segment b is over before
    arm i's segment k starts when j has reached node b + 1 by then, and the other way round; an
    arm's last segment is never over (it stays there). The first segment of a range waits the
    longest, so it decides for the range. Scalars or arrays (C,) of cells alike."""
    last_i, last_j = len(after_j) - 1, len(after_i) - 1
    return ((b1 - 1 < last_j) & (after_j[k0] >= b1)) | ((k1 - 1 < last_i) & (after_i[b0] >= k1))


def _a_cycle(stuck: list[tuple[int, int]], deps) -> list[tuple[int, int]]:
    """Leave events on one cycle among `stuck` (every one of them waits for another)."""
    left = set(stuck)
    e, seen = stuck[0], []
    while e not in seen:
        seen.append(e)
        e = next(d for d in deps[e] if d in left)
    return seen[seen.index(e):]
