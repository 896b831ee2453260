"""The two kinds of work an arm can be given, and the tool poses they ask for.

A task does not know which arm will do it; `ik.solve_task` turns it into joint goals for one arm.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.model.transforms import rot_z

GRASP_DEPTH_M = 0.02
"""How far below an object's top face the grasp centre sits (fingers hold the top part)."""


@dataclass(frozen=True)
class ToolTarget:
    """A tool-centre-point target: position, and either a full orientation or only the tool
    axis (tool z pointing down) with the rotation about it left free."""

    position: np.ndarray
    """(3,) world position [m]."""
    rotation: np.ndarray
    """(3, 3) desired world orientation of the TCP frame."""
    free_yaw: bool = False
    """True: only the TCP z axis must match `rotation[:, 2]`."""


@dataclass(frozen=True)
class Stipple:
    """Touch the pen tip to a dot on the paper, pen perpendicular to the paper."""

    name: str
    point: np.ndarray
    """(3,) world position of the dot [m]."""
    dwell_s: float = 0.0
    """Time the pen stays on the paper [s]."""

    def targets(self) -> list[list[ToolTarget]]:
        """Alternatives, each a list of poses to reach in order (here: one pose)."""
        down = np.diag([1.0, -1.0, -1.0])  # tool z along world -z
        return [[ToolTarget(np.asarray(self.point, float), down, free_yaw=True)]]


@dataclass(frozen=True)
class PickPlace:
    """Grasp an object from above, carry it, release it at its goal pose."""

    name: str
    object: str
    """Name of the object in the scene."""
    start: np.ndarray
    """(4, 4) object pose before the task."""
    goal: np.ndarray
    """(4, 4) object pose after the task."""
    size: np.ndarray
    """(3,) object extents [m] (decides where the fingers close)."""
    dwell_s: float = 0.0
    """Time spent at the pick and again at the place (closing / opening the gripper) [s]."""

    def targets(self) -> list[list[ToolTarget]]:
        """Four grasp alternatives (fingers closing across one pair of faces, two ways each);
        each gives a pick pose and the place pose that keeps the same grasp."""
        out = []
        top_offset = np.array([0.0, 0.0, self.size[2] / 2 - min(GRASP_DEPTH_M, self.size[2] / 2)])
        down = np.diag([1.0, -1.0, -1.0])
        for k in range(4):
            grasp_in_object = np.eye(4)
            grasp_in_object[:3, :3] = rot_z(k * np.pi / 2) @ down
            grasp_in_object[:3, 3] = top_offset
            pick = self.start @ grasp_in_object
            place = self.goal @ grasp_in_object
            out.append([ToolTarget(pick[:3, 3], pick[:3, :3]), ToolTarget(place[:3, 3], place[:3, :3])])
        return out

    def grasp_in_tcp(self, alternative: int) -> np.ndarray:
        """(4, 4) object pose in the TCP frame while carried, for a grasp alternative."""
        from core.model.transforms import invert

        pick_tcp = np.eye(4)
        t = self.targets()[alternative][0]
        pick_tcp[:3, :3], pick_tcp[:3, 3] = t.rotation, t.position
        return invert(pick_tcp) @ self.start


Task = Stipple | PickPlace
