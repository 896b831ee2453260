"""Per-joint bounds on how far an arm's collision geometry moves per unit of each joint.

Motion checks step by these Cartesian bounds so that a thin wall cannot slip between two
checked instants, and the certified checks (`core.collision.certify`) take a shape's path
bound from them.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from core.model.collision_shapes import bounding_radius
from core.model.fk_kernel import PRISMATIC

if TYPE_CHECKING:
    from core.model.robot_model import RobotModel


def sampled_lever_arms(model: RobotModel) -> np.ndarray:
    """(n,) per joint, an upper bound on how far [m] any collision geometry moves per unit
    of that joint, ||dx|| <= sum_j lever_arms[j] |dq_j|: the farthest geometry below each
    joint over 514 configurations (zero, mid-range and 512 seeded samples), plus 5%."""
    n = model.dof
    rng = np.random.default_rng(0)
    Q = np.vstack([np.zeros(n), (model.lower + model.upper) / 2, rng.uniform(model.lower, model.upper, (512, n))])
    P = model.fk(Q)  # (S, L, 4, 4)
    L = len(model.link_names)
    reach = np.zeros(n)
    centres, radii, links = [], [], []
    for sh in model.shapes:
        centres.append(sh.origin[:3, 3])
        radii.append(bounding_radius(sh))
        links.append(sh.link)
    if not links:
        return np.ones(n)
    C = np.array(centres)
    PL = P[:, links]  # (S, G, 4, 4)
    pts = (PL[..., :3, :3] @ C[None, :, :, None])[..., 0] + PL[..., :3, 3]  # (S, G, 3)
    descends = np.zeros((L, L), bool)  # descends[a, b]: link b is a or below a
    for b in range(L):
        a = b
        while a >= 0:
            descends[a, b] = True
            a = model.parent[a]
    for l in range(1, L):
        j = model.joint_source[l]
        if j < 0:
            continue
        mult = abs(model.joint_multiplier[l])
        below = np.array([descends[l, g] for g in links])
        if not below.any():
            continue
        if model.joint_type[l] == PRISMATIC:
            reach[j] += mult
            continue
        d = np.linalg.norm(pts[:, below] - P[:, l][:, None, :3, 3], axis=2) + np.array(radii)[below]
        reach[j] += mult * float(d.max())
    return reach * 1.05


def lever_column(model: RobotModel, link: int, radius: float) -> np.ndarray:
    """(n,) per joint, a bound [m] valid in every configuration on how far any point
    within `radius` of link `link`'s origin moves per unit of that joint.

    A revolute joint moves a point at most its distance from the joint's axis per radian,
    and that distance is at most the point's distance from the joint's origin, which the
    triangle inequality bounds by the joint offsets between the two links (prismatic
    joints in between counted at their farthest travel) plus `radius`; a prismatic joint
    moves every point below it by at most its own travel. Summed over mimic joints. The
    certified motion checks rely on this holding everywhere, so it is computed, not
    sampled."""
    out = np.zeros(model.dof)
    below = 0.0  # offsets from the current joint's origin down to `link`
    i = link
    while i > 0:
        j = model.joint_source[i]
        if j >= 0:
            mult = abs(float(model.joint_multiplier[i]))
            out[j] += mult * (1.0 if model.joint_type[i] == PRISMATIC else below + radius)
        below += float(np.linalg.norm(model.joint_origin[i][:3, 3]))
        if model.joint_type[i] == PRISMATIC:
            below += float(max(abs(model.lower[j]), abs(model.upper[j]))) * abs(float(model.joint_multiplier[i]))
        i = int(model.parent[i])
    return out
