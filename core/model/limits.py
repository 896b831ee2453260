"""Joint limits a plan must respect: position (from the URDF), velocity, acceleration, jerk.

URDFs carry position and velocity limits only. Acceleration and jerk limits come, per
joint, from a MoveIt-style `joint_limits` mapping (inline in the scenario file or a YAML
file it names): `max_velocity`, `max_acceleration`, `max_jerk`, each switched on by its
`has_*_limits` flag when that is given, overriding or adding to what the URDF says. The
built-in Panda-like arms ship their datasheet values (`assets/arm/panda_joint_limits.yaml`).
A joint with no given acceleration or jerk limit gets a conservative default derived from
its velocity limit: full speed within `DEFAULT_SECONDS_TO_FULL_SPEED`, full acceleration
within `DEFAULT_SECONDS_TO_FULL_ACCELERATION`. Which of these applied is recorded per
joint, so the outputs can say which limits a plan was made for.
"""
from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from core.model.errors import CoreError

DEFAULT_SECONDS_TO_FULL_SPEED = 0.5
"""Default acceleration limit = velocity limit / this [1/s] (e.g. 3.15 rad/s -> 6.3 rad/s^2)."""
DEFAULT_SECONDS_TO_FULL_ACCELERATION = 0.1
"""Default jerk limit = acceleration limit / this [1/s]."""

_KEYS = {"has_velocity_limits", "max_velocity", "has_acceleration_limits", "max_acceleration",
         "has_jerk_limits", "max_jerk", "has_position_limits", "has_effort_limits", "max_effort"}
"""Accepted per joint; position limits come from the URDF, efforts do not bound a kinematic plan."""


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits of one arm (already scaled by the arm's velocity scale)."""

    velocity: np.ndarray
    """(n,) [rad/s or m/s]."""
    acceleration: np.ndarray
    """(n,) [rad/s^2 or m/s^2]."""
    jerk: np.ndarray
    """(n,) [rad/s^3 or m/s^3]."""
    sources: tuple[tuple[str, str, str], ...] = ()
    """Per joint (velocity, acceleration, jerk) origin: 'urdf', 'scenario', 'default' or a file."""

    def __post_init__(self):
        for name in ("velocity", "acceleration", "jerk"):
            x = np.asarray(getattr(self, name), float)
            if x.ndim != 1 or not np.all(np.isfinite(x)) or not np.all(x > 0):
                raise CoreError(f"joint {name} limits must be finite and positive, got {x}")
            object.__setattr__(self, name, x)
        if not (len(self.velocity) == len(self.acceleration) == len(self.jerk)):
            raise CoreError("velocity, acceleration and jerk limits need one value per joint")

    @property
    def dof(self) -> int:
        return len(self.velocity)

    def scaled(self, factor: float) -> JointLimits:
        """Every limit times `factor` (a slower arm: velocity, acceleration and jerk alike)."""
        return JointLimits(self.velocity * factor, self.acceleration * factor, self.jerk * factor, self.sources)

    def describe(self, joint_names: tuple[str, ...]) -> list[dict]:
        """Per joint: its limits and where each came from (for summary.json and the app)."""
        out = []
        for j, name in enumerate(joint_names):
            src = self.sources[j] if j < len(self.sources) else ("", "", "")
            out.append({"joint": name, "velocity": float(self.velocity[j]), "acceleration": float(self.acceleration[j]),
                        "jerk": float(self.jerk[j]), "velocity_source": src[0], "acceleration_source": src[1],
                        "jerk_source": src[2]})
        return out


def read_limits_file(path: str) -> Mapping[str, Any]:
    """The per-joint mapping of a MoveIt `joint_limits.yaml` (its top-level `joint_limits`)."""
    import yaml

    try:
        with open(path) as f:
            data = yaml.safe_load(f)
    except OSError as exc:
        raise CoreError(f"cannot read joint limits file {path}: {exc}") from exc
    except yaml.YAMLError as exc:
        raise CoreError(f"joint limits file {path} is not valid YAML: {exc}") from exc
    if not isinstance(data, dict) or not isinstance(data.get("joint_limits"), dict):
        raise CoreError(f"joint limits file {path}: expected a top-level 'joint_limits' mapping of joint names")
    return data["joint_limits"]


def build_limits(joint_names: tuple[str, ...], urdf_velocity: np.ndarray, given: Mapping[str, Any] | None = None,
                 *, source: str = "scenario", scale: float = 1.0) -> JointLimits:
    """Limits of one arm: the URDF's velocities, overridden or completed by `given` (a
    MoveIt-style per-joint mapping), defaults for what is still missing, times `scale`.

    Raises:
        CoreError naming the joint and key of the first bad entry.
    """
    n = len(joint_names)
    vel = np.asarray(urdf_velocity, float).copy()
    acc = np.full(n, np.nan)
    jerk = np.full(n, np.nan)
    src = [["urdf", "default", "default"] for _ in range(n)]
    given = given or {}
    if not isinstance(given, Mapping):
        raise CoreError(f"joint limits: expected a mapping of joint names, got {type(given).__name__}")
    for name, entry in given.items():
        if name not in joint_names:
            raise CoreError(f"joint limits: no joint '{name}'; joints: {', '.join(joint_names)}")
        if not isinstance(entry, Mapping):
            raise CoreError(f"joint limits: '{name}' must be a mapping such as {{max_acceleration: 10}}")
        extra = sorted(set(entry) - _KEYS)
        if extra:
            raise CoreError(f"joint limits: '{name}' has unknown key(s) {', '.join(map(str, extra))}; "
                            "allowed: max_velocity, max_acceleration, max_jerk and their has_*_limits flags")
        j = joint_names.index(name)
        for k, (arr, key) in enumerate(((vel, "velocity"), (acc, "acceleration"), (jerk, "jerk"))):
            flag = entry.get(f"has_{key}_limits", True)
            if not isinstance(flag, bool):
                raise CoreError(f"joint limits: '{name}'.has_{key}_limits must be true or false")
            if f"max_{key}" not in entry or not flag:
                continue
            val = entry[f"max_{key}"]
            if isinstance(val, bool) or not isinstance(val, (int, float)) or not np.isfinite(val) or val <= 0:
                raise CoreError(f"joint limits: '{name}'.max_{key} must be a positive number, got {val!r}")
            arr[j] = float(val)
            src[j][k] = source
    missing_a = np.isnan(acc)
    acc[missing_a] = vel[missing_a] / DEFAULT_SECONDS_TO_FULL_SPEED
    missing_j = np.isnan(jerk)
    jerk[missing_j] = acc[missing_j] / DEFAULT_SECONDS_TO_FULL_ACCELERATION
    lim = JointLimits(vel, acc, jerk, tuple(tuple(s) for s in src))
    return lim.scaled(scale) if scale != 1.0 else lim


def resolve_limits_entry(value: Any, base_dir: str) -> tuple[Mapping[str, Any], str]:
    """A scenario's `joint_limits` value (a mapping, or the path of a MoveIt YAML file) ->
    (per-joint mapping, source label)."""
    if isinstance(value, str):
        path = value if os.path.isabs(value) else os.path.join(base_dir, value)
        if not os.path.isfile(path):
            raise CoreError(f"joint limits file not found: {path}")
        return read_limits_file(path), os.path.basename(path)
    if isinstance(value, Mapping):
        return value, "scenario"
    raise CoreError(f"expected a mapping of joint names or the path of a joint_limits.yaml, got {type(value).__name__}")
