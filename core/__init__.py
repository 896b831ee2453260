"""Multi-arm task allocation and space-time planning: the library behind the app and CLI.

Data flows one way: scenario file -> Scene + Tasks -> IK goals -> (search ->) planner -> Plan
-> verifier. Smoothing (CasADi) lives in `core.smoothing`, the OMPL comparison planners in
`core.ompl_bridge`; both are imported on use.
"""
from .collision import CollisionChecker, Contact, WorldBatch
from .errors import CoreError, ScenarioError, UnreachableError, URDFError
from .ik import TaskGoal, TaskSolver
from .plan import Carry, ObjectTrack, Plan, TaskRecord
from .reachability import Reachability, analyse
from .robot_model import CollisionShape, RobotModel
from .scenario import Scenario, builtin_names, load
from .scene import Arm, Box, Scene
from .space_time import PlanWorld, SpaceTimeChecker
from .static_paths import StaticPaths
from .strrt import SpaceTimeQuery, SpaceTimeResult, STRRTSettings, STRRTStar
from .task_planner import PlannerSettings, PlanningError, TaskOutcome, TaskStats, plan_task
from .tasks import PickPlace, Stipple, Task, ToolTarget
from .trajectory import Trajectory
from .verify import VerificationReport, Violation, verify

__all__ = [
    "Arm", "Box", "Carry", "CollisionChecker", "CollisionShape", "Contact", "CoreError", "ObjectTrack", "PickPlace",
    "Plan", "PlanWorld", "PlannerSettings", "PlanningError", "Reachability", "RobotModel", "STRRTSettings", "STRRTStar",
    "Scenario", "ScenarioError", "Scene", "SpaceTimeChecker", "SpaceTimeQuery", "SpaceTimeResult", "StaticPaths",
    "Stipple", "Task", "TaskGoal", "TaskOutcome", "TaskRecord", "TaskSolver", "TaskStats", "ToolTarget", "Trajectory",
    "URDFError", "UnreachableError", "VerificationReport", "Violation", "WorldBatch", "analyse", "builtin_names",
    "load", "plan_task", "verify",
]
