"""Straight joint-space motions of one arm, sampled by joint angle, against the others held
at given configurations: the untimed check the examples and the collision benchmark use.

The planners check timed motions among moving arms instead (`core.collision.worlds`).
"""
from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from core.collision.checker import CollisionChecker
from core.collision.edges import edges_free


def motion_free(checker: CollisionChecker, arm: int, q_from: np.ndarray, q_to: np.ndarray, *,
                resolution_rad: float = 0.02,
                others: Sequence[np.ndarray] | Callable[[np.ndarray], Sequence[np.ndarray]] | None = None,
                object_poses: np.ndarray | None = None, holder: np.ndarray | None = None) -> bool:
    """True if the straight joint-space motion q_from -> q_to of one arm is collision-free.

    The motion is sampled so no joint moves more than `resolution_rad` between samples;
    q_from itself is not checked (the caller has). `others` is either fixed configurations
    or a function of the motion fractions s (K,) returning (K, n_r) per arm.
    """
    q, _, s = motion_samples(q_from, q_to, resolution_rad)
    o = others(s) if callable(others) else others
    return not bool(np.any(checker.check_arm(arm, q, o, object_poses=object_poses, holder=holder)))


def motions_free(checker: CollisionChecker, arm: int, q_from: np.ndarray, q_to: np.ndarray, *,
                 resolution_rad: float = 0.02, others: Sequence[np.ndarray] | None = None) -> np.ndarray:
    """Many straight motions of one arm in one batched call.

    Args:
        q_from, q_to: (E, n) motion endpoints; q_from itself is not checked.
        others: per arm, fixed (n_r,) configurations of the other arms (None: at rest).
    Returns:
        (E,) bool, True where the motion is collision-free.
    """
    q, edge, _ = motion_samples(q_from, q_to, resolution_rad)
    return edges_free(edge, len(np.atleast_2d(q_from)), lambda i: ~checker.check_arm(arm, q[i], others))


def motion_samples(q_from, q_to, resolution_rad):
    """Samples of straight motions so no joint moves more than `resolution_rad` between them.

    Args:
        q_from, q_to: (n,) or (E, n) endpoints; the start itself is not sampled.
    Returns:
        q (K, n) samples, edge (K,) index of each sample's motion, s (K,) fraction along it.
    """
    q_from, q_to = np.atleast_2d(np.asarray(q_from, float)), np.atleast_2d(np.asarray(q_to, float))
    steps = np.maximum(1, np.ceil(np.max(np.abs(q_to - q_from), axis=1) / resolution_rad - 1e-9).astype(np.int64))
    edge = np.repeat(np.arange(len(steps)), steps)
    k = np.arange(len(edge)) - np.repeat(np.cumsum(steps) - steps, steps) + 1
    s = k / steps[edge]
    return q_from[edge] + s[:, None] * (q_to[edge] - q_from[edge]), edge, s
