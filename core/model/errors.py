"""One exception family for the whole project, so callers can catch `CoreError`.

Every message says *what* failed and *where* (file, field, task or robot), because the
user must be able to fix the input without reading a traceback.
"""
from __future__ import annotations


class CoreError(Exception):
    """Base class of every error `core` raises on purpose."""


class URDFError(CoreError):
    """A URDF could not be read or uses a feature the planner cannot handle."""


class ScenarioError(CoreError):
    """A scenario file is malformed; the message names the file, the field and the reason."""

    def __init__(self, source: str, field: str, reason: str):
        self.source = source
        self.field = field
        self.reason = reason
        super().__init__(f"{source}: field '{field}': {reason}")


class TaskError(CoreError):
    """Something went wrong with one (task, robot) pair; names both and says why."""

    template = "task '{task}' on robot '{robot}': {reason}"

    def __init__(self, task: str, robot: str, reason: str):
        self.task = task
        self.robot = robot
        self.reason = reason
        super().__init__(self.template.format(task=task, robot=robot, reason=reason))


class UnreachableError(TaskError):
    """IK found no valid configuration of a robot for a task."""

    template = "task '{task}' is unreachable by robot '{robot}': {reason}"


class PlanningError(TaskError):
    """A (task, robot) pair that could not be planned, with the reason."""
