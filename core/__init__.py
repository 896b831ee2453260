"""Multi-arm task allocation and space-time planning: the library behind the app and CLI.

Data flows one way: scenario file -> Scene + Tasks -> IK goals -> (search ->) planner -> Plan
-> verifier. Smoothing (CasADi) lives in `core.motion.smoothing`, the OMPL comparison planners in
`core.motion.ompl_bridge`; both are imported on use.
"""
from core.collision.checker import CollisionChecker, Contact, WorldBatch
from core.collision.worlds import PlanWorld, SoloWorld
from core.io.scenario import Scenario, builtin_names, load
from core.model.collision_shapes import CollisionShape
from core.model.errors import CoreError, ScenarioError, UnreachableError, URDFError
from core.model.plan import Carry, ObjectTrack, Plan, TaskRecord
from core.model.robot_model import RobotModel
from core.model.scene import Arm, Box, Scene
from core.model.tasks import PickPlace, Stipple, Task, ToolTarget
from core.model.trajectory import Trajectory
from core.motion.direct import Candidates
from core.motion.planner import plan_motion
from core.motion.query import GoalRegion, SpaceTimeQuery, SpaceTimeResult
from core.motion.space_time import SpaceTimeChecker
from core.motion.static_paths import StaticPaths
from core.motion.strrt import STRRTSettings, STRRTStar
from core.planning.ik import TaskGoal, TaskSolver
from core.planning.reachability import Reachability, analyse
from core.planning.task_planner import PlannerSettings, PlanningError, TaskOutcome, TaskStats, plan_task
from core.verify.verifier import VerificationReport, Violation, verify

__all__ = [
    "Arm", "Box", "Candidates", "Carry", "CollisionChecker", "CollisionShape", "Contact", "CoreError",
    "GoalRegion", "ObjectTrack", "PickPlace", "Plan", "PlanWorld", "SoloWorld", "PlannerSettings", "PlanningError",
    "Reachability", "RobotModel", "STRRTSettings", "STRRTStar", "Scenario", "ScenarioError", "Scene",
    "SpaceTimeChecker", "SpaceTimeQuery", "SpaceTimeResult", "StaticPaths", "Stipple", "Task", "TaskGoal",
    "TaskOutcome", "TaskRecord", "TaskSolver", "TaskStats", "ToolTarget", "Trajectory", "URDFError",
    "UnreachableError", "VerificationReport", "Violation", "WorldBatch", "analyse", "builtin_names", "load",
    "plan_motion", "plan_task", "verify",
]
