"""Certified motion checks: a proof that a timed motion keeps the clearance over continuous
time, not only at the instants looked at.

Conservative advancement. At an instant t_k the distance d_k of every pair that comes near
is bounded from below (`CollisionChecker.distances`: sphere covers contain the shapes) and,
where that is not enough, known exactly (FCL, `CollisionChecker.pair_distances`). Between
t_k and t_{k+1} no point of a geometry travels farther than its path bound L: the sum over
its arm's joints of the joint's exact path length in that time (`Trajectory.variation`)
times a lever arm valid in every configuration (`RobotModel.lever_column`). Two geometries
therefore approach each other by at most L_ab = L_a + L_b, and at any instant t between,
having spent x of it,

    d(t) >= max(d_k - x, d_{k+1} - (L_ab - x)) >= (d_k + d_{k+1} - L_ab) / 2.

An interval is free for a pair when that bound is at least the clearance the pair must
keep; otherwise it is split at its middle, where the pair's exact distance is computed, and
both halves are checked again. The split converges wherever the pair keeps more than the
clearance (L shrinks with the interval); an interval still undecided below `MIN_SPLIT_S`
fails. Nothing depends on where the first instants fall: they only decide how much
splitting is needed.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.collision.checker import NO_EXEMPT, CollisionChecker, Exempt, WorldBatch

MIN_SPLIT_S = 1e-6
"""Intervals are not split below this [s]; one still undecided there fails."""
MAX_ROUNDS = 40
"""Halvings per interval at most (an interval of a second reaches 1e-12 s)."""


@dataclass(frozen=True)
class Certificate:
    """The outcome of a certified check."""

    ok: bool
    """True when every interval was proven to keep every pair's clearance."""
    time_s: float | None = None
    """Where it failed: the instant at which a pair is nearer than its clearance, or the
    start of an interval that could not be decided."""
    pair: tuple[int, int] | None = None
    """The geometries (indices into `CollisionModel.geoms`) that failed it."""
    distance_m: float | None = None
    """Their distance then (at most 0: in contact)."""
    instants: int = 0
    exact: int = 0
    """FCL distance queries made."""


class CertifiedMotion:
    """What a certified check asks of a motion: the world at given instants, and how far each
    geometry may travel between two of them. Subclasses: `core.collision.worlds`."""

    def states(self, t: np.ndarray) -> WorldBatch:  # pragma: no cover - interface
        raise NotImplementedError

    def path_bounds(self, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        """(I, G) per interval [t0[i], t1[i]] and geometry, a bound on how far any point of
        the geometry travels [m] (0 for what does not move)."""
        raise NotImplementedError


def certify(checker: CollisionChecker, motion: CertifiedMotion, times: np.ndarray, *, focus: int | None,
            exempt: Exempt = NO_EXEMPT) -> Certificate:
    """Prove the motion keeps `checker.clearance_m` between every pair (links of one arm:
    apart) over [times[0], times[-1]], the pairs in `exempt` aside; with `focus`, only the
    pairs involving that arm or what it holds (the others are the planner's done work).

    Args:
        times: (T,) increasing instants to start from: at least the ends, and every instant
            at which an object changes hands (the motion's carries are constant in between).
    """
    T = np.unique(np.asarray(times, float))
    batch = motion.states(T)
    L = motion.path_bounds(T[:-1], T[1:]) if len(T) > 1 else np.zeros((0, len(checker.model.geoms)))
    # a pair at least `within` apart at both ends of an interval keeps the clearance in it:
    # (2 within - L_ab) / 2 >= clearance, as L_ab <= 2 max L
    within = checker.clearance_m + (float(L.max()) if L.size else 0.0) + 1e-4
    near = checker.distances(batch, within_m=within, focus=focus, exempt=exempt)
    exact = 0
    # instants with a proven contact need no further work
    bad = near.contact
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        return Certificate(False, float(T[near.state[k]]), (int(near.a[k]), int(near.b[k])), -1.0, len(T), exact)
    G = len(checker.model.geoms)
    n = len(T)
    key = near.a * G + near.b
    # every (interval, pair) with the pair near at one of its ends, as one code key * n + interval
    code = key * n + near.state
    iv = np.unique(np.concatenate([code[near.state < n - 1], code[near.state > 0] - 1]))
    if not len(iv):
        return Certificate(True, instants=n)
    order = np.argsort(code)
    sorted_code = code[order]
    d = near.distance.copy()
    is_exact = np.zeros(len(d), bool)

    def entry(c: np.ndarray) -> np.ndarray:
        """Index into `near` of each code (-1: the pair was not near then)."""
        pos = np.minimum(np.searchsorted(sorted_code, c), len(sorted_code) - 1)
        return np.where(sorted_code[pos] == c, order[pos], -1)

    e0, e1 = entry(iv), entry(iv + 1)
    k_iv, i_iv = iv // n, iv % n
    a_iv, b_iv = k_iv // G, k_iv % G
    lab = L[i_iv, a_iv] + L[i_iv, b_iv]
    req = near.required[np.where(e0 >= 0, e0, e1)]

    def ends():
        return np.where(e0 >= 0, d[np.maximum(e0, 0)], within), np.where(e1 >= 0, d[np.maximum(e1, 0)], within)

    # first pass: the sphere-cover bounds; where they do not decide, the exact distances
    d0, d1 = ends()
    undecided = (d0 + d1 - lab) / 2 < req
    if not undecided.any():
        return Certificate(True, instants=n)
    idx = np.unique(np.concatenate([e0[undecided], e1[undecided]]))
    idx = idx[idx >= 0]
    exact = len(idx)
    d[idx] = checker.pair_distances(batch, near.state[idx], near.a[idx], near.b[idx])
    is_exact[idx] = True
    worst = idx[np.argmin(d[idx] - near.required[idx])] if len(idx) else -1
    if worst >= 0 and d[worst] < near.required[worst]:
        return Certificate(False, float(T[near.state[worst]]), (int(near.a[worst]), int(near.b[worst])),
                           float(d[worst]), n, exact)
    d0, d1 = ends()
    undecided &= (d0 + d1 - lab) / 2 < req
    work = [(float(T[i]), float(T[i + 1]), float(x0), float(x1), int(k), float(lb))
            for i, x0, x1, k, lb in zip(i_iv[undecided], d0[undecided], d1[undecided], k_iv[undecided],
                                        lab[undecided])]
    required = {int(k): float(r) for k, r in zip(k_iv[undecided], req[undecided])}
    instants = n
    for _ in range(MAX_ROUNDS):
        if not work:
            return Certificate(True, instants=instants, exact=exact)
        t0 = np.array([w[0] for w in work])
        t1 = np.array([w[1] for w in work])
        if np.any(t1 - t0 < MIN_SPLIT_S):
            w = work[int(np.argmin(t1 - t0))]
            return Certificate(False, float(w[0]), divmod(w[4], G), min(w[2], w[3]), instants, exact)
        mid = (t0 + t1) / 2
        mb = motion.states(mid)
        keys = np.array([w[4] for w in work])
        a, b = keys // G, keys % G
        dm = checker.pair_distances(mb, np.arange(len(work)), a, b)
        exact += len(work)
        instants += len(work)
        req = np.array([required[int(k)] for k in keys])
        if np.any(dm < req):
            j = int(np.argmin(dm - req))
            return Certificate(False, float(mid[j]), (int(a[j]), int(b[j])), float(dm[j]), instants, exact)
        La = motion.path_bounds(np.concatenate([t0, mid]), np.concatenate([mid, t1]))
        n = len(work)
        nxt = []
        for j, (lo_t, hi_t, d0, d1, k, _lab) in enumerate(work):
            ga, gb = int(a[j]), int(b[j])
            for (s0, s1, e0, e1), lab in (((lo_t, mid[j], d0, dm[j]), La[j, ga] + La[j, gb]),
                                          ((mid[j], hi_t, dm[j], d1), La[n + j, ga] + La[n + j, gb])):
                if (e0 + e1 - lab) / 2 < req[j]:
                    nxt.append((float(s0), float(s1), float(e0), float(e1), k, float(lab)))
        work = nxt
    w = work[0]
    return Certificate(False, float(w[0]), divmod(w[4], G), min(w[2], w[3]), instants, exact)


def initial_times(motion: CertifiedMotion, t0: float, t1: float, breaks: np.ndarray, step_m: float) -> np.ndarray:
    """Instants to start a certified check of [t0, t1] from: the ends, every break inside
    (knots, hand-overs), and as many evenly spaced ones between two breaks as keep every
    geometry's path bound within `step_m` (far pairs are then decided at once)."""
    b = np.asarray(breaks, float)
    edges = np.unique(np.concatenate([[t0, t1], b[(b > t0) & (b < t1)]]))
    if len(edges) < 2:
        return edges
    L = motion.path_bounds(edges[:-1], edges[1:]).max(axis=1)
    n = np.maximum(1, np.ceil(L / step_m)).astype(int)
    rep = np.repeat(np.arange(len(n)), n)
    k = np.arange(len(rep)) - (np.cumsum(n) - n)[rep]
    inner = edges[:-1][rep] + (edges[1:] - edges[:-1])[rep] * k / n[rep]
    return np.append(inner, edges[-1])
