"""Load a scenario, put the arms in poses, ask the collision checker what touches what,
and turn a dot into a joint goal with IK.

    .venv/bin/python examples/01_load_arm_and_check_collisions.py
"""
import numpy as np

from core.collision.checker import CollisionChecker
from core.collision.joint_motions import motion_free
from core.io import scenario
from core.planning.ik import TaskSolver

sc = scenario.load("grid-2")  # two pens, 16 dots between them
left, right = sc.scene.arms
print(f"{left.name}: {left.model.dof} joints {left.model.joint_names}")
print(f"  velocity limits [rad/s]: {left.velocity_limits}")

checker = CollisionChecker(sc.scene)
rest = sc.scene.rest_configurations()
print("both arms at rest:", checker.check_configuration(rest) or "no contact")

# lean the left arm's shoulder forward until it hits the table
leaning = rest[0].copy()
leaning[1] = 1.6
for contact in checker.check_configuration([leaning, rest[1]]):
    print("leaning forward:", contact)

# the pen goal for the middle dot, for each arm
solver = TaskSolver(sc.scene, seed=0)
dot = sc.tasks[5]
for a, arm in enumerate(sc.scene.arms):
    goal = solver.solve(dot, a, 5)
    tip = arm.tcp_pose(goal.configurations[0])[:3, 3]
    print(f"{arm.name} reaches {dot.name} at {np.round(dot.point, 3)}: pen tip at {np.round(tip, 4)}")

# a straight joint motion from rest to that goal, checked every 0.02 rad
q_goal = solver.solve(dot, 0, 5).configurations[0]
print("rest -> goal motion is free:", motion_free(checker, 0, rest[0], q_goal, resolution_rad=0.02))
