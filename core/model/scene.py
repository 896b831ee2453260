"""What stands on the table: arms with their base poses, rest poses and joint limits, static
boxes, and movable objects. Pure data; collision and planning read it, nothing writes it back."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.model.errors import CoreError
from core.model.limits import JointLimits, build_limits
from core.model.robot_model import RobotModel


@dataclass(frozen=True)
class Box:
    """An oriented box: a static obstacle (table, bin wall) or a movable object (cube)."""

    name: str
    size: np.ndarray
    """(3,) full extents [m]."""
    pose: np.ndarray
    """(4, 4) pose of the box centre in the world (for objects: the initial pose)."""


@dataclass(frozen=True)
class Arm:
    """One robot of the scene: a model placed in the world."""

    name: str
    model: RobotModel
    base: np.ndarray
    """(4, 4) pose of the model's root link in the world."""
    rest: np.ndarray
    """(n,) rest configuration that blocks no other robot's tasks."""
    tcp_link: int
    """Index of the tool-centre-point link (pen tip or grasp centre)."""
    touch_links: tuple[int, ...] = ()
    """Links allowed to touch an object this arm holds (hand and fingers)."""
    velocity_scale: float = 1.0
    """Factor (0, 1] on every joint limit (velocity, acceleration, jerk)."""
    limits: JointLimits | None = None
    """The limits plans for this arm must respect, velocity scale applied; None: the URDF's
    velocities with the documented conservative defaults (`core.model.limits`)."""

    def __post_init__(self):
        if self.limits is None:
            object.__setattr__(self, "limits", build_limits(self.model.joint_names, self.model.velocity,
                                                            scale=self.velocity_scale))
        elif self.limits.dof != self.model.dof:
            raise CoreError(f"arm '{self.name}': {self.limits.dof} joint limits for {self.model.dof} joints")

    @property
    def velocity_limits(self) -> np.ndarray:
        """(n,) usable joint speed [rad/s]."""
        return self.limits.velocity

    @property
    def acceleration_limits(self) -> np.ndarray:
        """(n,) usable joint acceleration [rad/s^2]."""
        return self.limits.acceleration

    @property
    def jerk_limits(self) -> np.ndarray:
        """(n,) usable joint jerk [rad/s^3]."""
        return self.limits.jerk

    def fk(self, q: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """(..., L, 4, 4) world link poses (into `out`, see `RobotModel.fk`)."""
        return self.model.fk(q, self.base, out)

    def tcp_pose(self, q: np.ndarray) -> np.ndarray:
        """(..., 4, 4) world pose of the tool centre point."""
        return self.fk(q)[..., self.tcp_link, :, :]


@dataclass(frozen=True)
class Scene:
    arms: tuple[Arm, ...]
    obstacles: tuple[Box, ...] = ()
    objects: tuple[Box, ...] = ()

    def arm_index(self, name: str) -> int:
        for i, a in enumerate(self.arms):
            if a.name == name:
                return i
        raise CoreError(f"no robot named '{name}'; robots: {', '.join(a.name for a in self.arms)}")

    def object_index(self, name: str) -> int:
        for i, o in enumerate(self.objects):
            if o.name == name:
                return i
        raise CoreError(f"no object named '{name}'; objects: {', '.join(o.name for o in self.objects) or 'none'}")

    def rest_configurations(self) -> list[np.ndarray]:
        return [a.rest for a in self.arms]
