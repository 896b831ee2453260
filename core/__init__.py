"""Multi-arm task allocation and space-time planning: the library behind the app and CLI.

Data flows one way: scenario file -> Scene + Tasks -> IK goals -> (search -> planner -> Plan).
"""
from .collision import CollisionChecker, Contact, WorldBatch
from .errors import CoreError, ScenarioError, UnreachableError, URDFError
from .ik import TaskGoal, TaskSolver
from .reachability import Reachability, analyse
from .robot_model import CollisionShape, RobotModel
from .scenario import Scenario, builtin_names, load
from .scene import Arm, Box, Scene
from .tasks import PickPlace, Stipple, Task, ToolTarget

__all__ = [
    "Arm", "Box", "CollisionChecker", "CollisionShape", "Contact", "CoreError", "PickPlace", "Reachability",
    "RobotModel", "Scenario", "ScenarioError", "Scene", "Stipple", "Task", "TaskGoal", "TaskSolver", "ToolTarget",
    "URDFError", "UnreachableError", "WorldBatch", "analyse", "builtin_names", "load",
]
