"""Plan one task for one arm while another arm is in the way, then check the result.

The right arm goes to the middle dot and stays there for two seconds. The left arm gets
the same dot: the space-time planner has it wait until the dot is free, then reach it,
then escape back to its rest pose; every motion is a jerk-limited move from rest to rest
within the arm's limits. The independent verifier samples the plan every 5 ms and checks
velocity, acceleration and jerk every millisecond.

    .venv/bin/python examples/02_plan_one_task_among_moving_arms.py
"""
import numpy as np

from core.collision.checker import CollisionChecker
from core.io import scenario
from core.model.plan import Plan
from core.model.timing import min_duration, rest_to_rest
from core.motion.static_paths import StaticPaths
from core.planning.ik import TaskSolver
from core.planning.task_planner import plan_task
from core.verify.verifier import verify

sc = scenario.load("grid-2")
scene = sc.scene
checker = CollisionChecker(scene)
solver = TaskSolver(scene, seed=0)
dot = sc.tasks[5]

# the right arm: rest -> dot as quickly as its limits allow, hold until t = 2.5 s, back to rest
right = scene.arms[1]
q_dot = solver.solve(dot, 1, 5).configurations[0]
d = float(min_duration(q_dot - right.rest, right.limits))
busy = rest_to_rest(np.array([0.0, d, 2.5, 2.5 + d]), np.vstack([right.rest, q_dot, q_dot, right.rest]), right.limits)
plan = Plan.initial(scene).with_arm(1, busy)
print(f"right arm holds the dot from {d:.2f} s to 2.50 s, back at rest at {2.5 + d:.2f} s")

# the left arm: one (task, robot) pair planned against that moving obstacle
out = plan_task(plan, checker, dot, solver.solve(dot, 0, 5), 0, rng=np.random.default_rng(0),
                paths=StaticPaths(scene, seed=0))
touch = dict(out.record.events)["touch"]
print(f"left arm touches {dot.name} at {touch:.2f} s, back at rest at {out.plan.trajectories[0].end_time:.2f} s")
print(f"planning took {out.stats.seconds:.2f} s ({out.stats.direct} of {out.stats.motions} motions direct, "
      f"fallback: {out.stats.fallback})")

report = verify(out.plan, [dot])
print(report.summary())

# a small timeline: how far the two pen tips are apart over time
t = np.linspace(0.0, out.plan.end_time, 12)
q = out.plan.configurations_at(t)
tips = [scene.arms[r].tcp_pose(q[r])[:, :3, 3] for r in range(2)]
for ti, gap in zip(t, np.linalg.norm(tips[0] - tips[1], axis=1)):
    print(f"  t={ti:5.2f} s  pen tips {gap * 100:5.1f} cm apart")
