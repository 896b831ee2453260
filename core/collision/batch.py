"""What the collision checks take and give: a batch of world states, the pairs a call may
leave unchecked, the colliding pairs named, and the pairs that come near with their
distances."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

Exempt = frozenset
"""A set of geometry pairs (i, j), i < j (indices into `CollisionModel.geoms`) left unchecked:
the pairs of designed contacts in force (`CollisionChecker.exempt_pairs`)."""


NO_EXEMPT: frozenset = frozenset()


@dataclass(frozen=True)
class Contact:
    """One colliding pair in one state of a batch."""

    state: int
    kind: str
    """One of `KINDS`."""
    a: str
    """'robot:link' or object/obstacle name."""
    b: str
    distance_m: float | None = None
    """How far apart they are when that is more than zero but less than the clearance."""

    def __str__(self) -> str:
        if self.distance_m is not None and self.distance_m > 0:
            return f"{self.kind} pair {self.a} and {self.b} {self.distance_m * 1000:.1f} mm apart, within the clearance"
        return f"{self.kind} collision between {self.a} and {self.b}"


@dataclass(frozen=True)
class NearPairs:
    """The pairs of a batch nearer than a margin, with their exact distances (FCL); every
    other pair is at least the margin apart."""

    state: np.ndarray
    """(P,) state of the batch."""
    a: np.ndarray
    """(P,) first geometry (index into `CollisionModel.geoms`)."""
    b: np.ndarray
    """(P,) second geometry (a < b)."""
    distance: np.ndarray
    """(P,) a lower bound on the distance [m] (below 0: the covers overlap, which proves nothing)."""
    required: np.ndarray
    """(P,) the clearance the pair must keep [m] (0 for links of one arm)."""
    contact: np.ndarray
    """(P,) bool: proven in contact (spheres inside both shapes overlap)."""


@dataclass(frozen=True)
class WorldBatch:
    """B world states: every arm's configuration and every object's pose and holder."""

    q: tuple[np.ndarray, ...]
    """Per arm, (B, n_r) joint positions."""
    object_poses: np.ndarray | None = None
    """(B, M, 4, 4) object poses; None means every object at its initial pose."""
    holder: np.ndarray | None = None
    """(B, M) index of the arm holding each object, -1 when it rests; None means all rest."""
    link_poses: tuple[np.ndarray, ...] | None = None
    """Per arm, (B, L_r, 4, 4) its link poses at q, when the caller has them already (to
    pose a carried object, say); None: the checker computes them."""

    @property
    def size(self) -> int:
        return int(self.q[0].shape[0])

    def poses(self, scene) -> list[np.ndarray]:
        """Per arm of `scene`, (B, L_r, 4, 4) link poses at q."""
        if self.link_poses is not None:
            return list(self.link_poses)
        return arms_fk(scene.arms, self.q)


def arms_fk(arms, qs) -> list[np.ndarray]:
    """Per arm, (B, L_r, 4, 4) link poses at qs[r] (B, n_r): where the arms have as many
    links, views of one (R, B, L, 4, 4) array (`stacked`), which the broad phase reads as it
    is instead of copying the arms' poses together."""
    B = {len(q) for q in qs}
    L = {len(a.model.link_names) for a in arms}
    if len(arms) < 2 or len(B) != 1 or len(L) != 1:
        return [arm.fk(q) for arm, q in zip(arms, qs)]
    out = np.empty((len(arms), B.pop(), L.pop(), 4, 4))
    for r, (arm, q) in enumerate(zip(arms, qs)):
        arm.fk(q, out=out[r])
    return list(out)


def stacked(link_poses) -> np.ndarray | None:
    """The (R, B, L, 4, 4) array that per-arm link poses (B, L, 4, 4) are the views of, in
    order (`arms_fk`), or None."""
    base = link_poses[0].base
    if base is None or base.ndim != 5 or base.shape != (len(link_poses),) + link_poses[0].shape:
        return None
    if not base.flags.c_contiguous:
        return None
    step = base.strides[0]
    start = base.__array_interface__["data"][0]
    ok = all(P.base is base and P.__array_interface__["data"][0] == start + r * step
             for r, P in enumerate(link_poses))
    return base if ok else None


CHUNK_STATES = 512
"""States per internal batch: small enough that the dense first level stays in the CPU
cache (`benchmarks/bench_collision.py` times batches of both sizes)."""


def _chunks(batch: WorldBatch):
    """(offset, sub-batch) slices of at most CHUNK_STATES states."""
    n = batch.size
    if n <= CHUNK_STATES:
        yield 0, batch
        return
    for lo in range(0, n, CHUNK_STATES):
        sl = slice(lo, lo + CHUNK_STATES)
        yield lo, WorldBatch(tuple(q[sl] for q in batch.q),
                             None if batch.object_poses is None else batch.object_poses[sl],
                             None if batch.holder is None else batch.holder[sl],
                             None if batch.link_poses is None else tuple(p[sl] for p in batch.link_poses))
