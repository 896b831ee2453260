"""What stands on the table: arms with their base poses and rest poses, static boxes, and
movable objects. Pure data; collision and planning read it, nothing writes it back."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import CoreError
from .robot_model import RobotModel


PANDA_ACCELERATION_LIMITS = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])
"""Franka Panda joint acceleration limits [rad/s^2] (datasheet); URDFs carry none."""
DEFAULT_ACCELERATION = 10.0
"""Acceleration limit [rad/s^2] for joints of arms other than 7-joint Panda-like ones."""


def rest_to_rest_duration(dq: np.ndarray, v_max: np.ndarray, a_max: np.ndarray | None) -> np.ndarray:
    """Shortest time [s] to move each joint by |dq| (..., n) from rest to rest under the
    velocity (and, if given, acceleration) limits, for the slowest joint: (...,)."""
    d = np.abs(dq)
    if a_max is None:
        return np.max(d / v_max, axis=-1)
    ramp = v_max**2 / a_max
    t = np.where(d >= ramp, d / v_max + v_max / a_max, 2.0 * np.sqrt(d / a_max))
    return np.max(t, axis=-1)


def path_durations(path: np.ndarray, v_max: np.ndarray, a_max: np.ndarray | None) -> np.ndarray:
    """(K-1,) segment durations [s] for following a joint path (K, n) without stopping at
    its waypoints: full speed for the slowest joint, plus, with acceleration limits, one
    speed-up at the start and one slow-down at the end (exact for a single segment)."""
    dur = np.max(np.abs(np.diff(path, axis=0)) / v_max, axis=1)
    if a_max is None:
        return dur
    if len(dur) == 1:
        return np.atleast_1d(rest_to_rest_duration(path[1] - path[0], v_max, a_max))
    ramp = float(np.max(v_max / a_max))
    dur = dur.copy()
    dur[0] += ramp / 2
    dur[-1] += ramp / 2
    return dur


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
    """Factor on the URDF velocity limits (0, 1]."""

    @property
    def velocity_limits(self) -> np.ndarray:
        """(n,) usable joint speed [rad/s]."""
        return self.model.velocity * self.velocity_scale

    @property
    def acceleration_limits(self) -> np.ndarray:
        """(n,) usable joint acceleration [rad/s^2] (scaled like the velocities)."""
        n = self.model.dof
        base = PANDA_ACCELERATION_LIMITS if n == 7 else np.full(n, DEFAULT_ACCELERATION)
        return base * self.velocity_scale

    def fk(self, q: np.ndarray) -> np.ndarray:
        """(..., L, 4, 4) world link poses."""
        return self.model.fk(q, self.base)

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
