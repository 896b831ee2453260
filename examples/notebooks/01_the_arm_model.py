# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 1. The arm model: URDF, forward kinematics, collision shapes and spheres
#
# **What this shows.** A robot arm is a URDF: a chain of links joined by joints. Forward
# kinematics (FK) turns a joint configuration into the pose of every link; each link carries
# collision shapes (here cylinders and spheres; meshes become convex hulls). The collision
# checker works in two levels: a cheap *broad phase* of spheres that cover every shape, and
# the exact *narrow phase* (FCL) only where the spheres overlap. Below, the same two arms
# free and in contact with the table, side by side.
#
# **Change and re-run:** the scenario (`"grid-4"`, `"bin-2"`), the leaning angle `LEAN_RAD`
# (at about 1.2 rad the pen clears the table), or `SHOW_SPHERES = False` to see the exact
# shapes alone.

# %%
import numpy as np
import plotly.io as pio
from plotly.subplots import make_subplots

from app.views import scene_traces
from core.collision.checker import CollisionChecker
from core.collision.joint_motions import motion_free
from core.collision.model import CollisionModel
from core.io import scenario
from core.planning.ik import TaskSolver

pio.renderers.default = "plotly_mimetype+notebook"  # interactive in JupyterLab, and in exported HTML
SCENARIO, LEAN_RAD, SHOW_SPHERES = "grid-2", 1.6, True

# %% [markdown]
# ## The model: joints, limits, links

# %%
sc = scenario.load(SCENARIO)
left = sc.scene.arms[0]
print(f"{len(sc.scene.arms)} arms; {left.name}: {left.model.dof} joints {left.model.joint_names}")
print(f"  velocity limits [rad/s]:       {np.round(left.velocity_limits, 2)}")
print(f"  acceleration limits [rad/s^2]: {np.round(left.acceleration_limits, 1)}")
print(f"  links: {', '.join(left.model.link_names)}")

# %% [markdown]
# ## Forward kinematics: a configuration gives every link's pose
#
# `arm.fk(q)` returns one 4x4 world pose per link, for one configuration or a whole batch
# at once (the planner checks thousands of states per call).

# %%
rest = sc.scene.rest_configurations()
poses = left.fk(rest[0])
print("link poses:", poses.shape, "; pen tip at rest:", np.round(left.tcp_pose(rest[0])[:3, 3], 3), "m")
batch = left.fk(np.random.default_rng(0).uniform(left.model.lower, left.model.upper, (1000, left.model.dof)))
print("a batch of 1000 configurations:", batch.shape)

# %% [markdown]
# ## Free and colliding, side by side
#
# Leaning the left arm's shoulder (joint 2) forward drives its forearm into the table. The
# checker names every contact; the links in contact are drawn red, the covering spheres
# translucent.

# %%
model = CollisionModel.from_scene(sc.scene)
checker = CollisionChecker(sc.scene)
print(f"{len(model.sphere_radius)} covering spheres, radius {model.sphere_radius.min() * 100:.1f}-"
      f"{model.sphere_radius.max() * 100:.1f} cm")
print("both arms at rest:", checker.check_configuration(rest) or "no contact")
leaning = rest[0].copy()
leaning[1] = LEAN_RAD
lean = [leaning] + rest[1:]
contacts = checker.check_configuration(lean)
for c in contacts:
    print("leaning forward:", c)

fig = make_subplots(rows=1, cols=2, specs=[[{"type": "scene"}, {"type": "scene"}]],
                    subplot_titles=("at rest: free", f"leaning forward: {len(contacts)} contacts"))
for col, (q, hot) in enumerate([(rest, ()), (lean, {c.a for c in contacts} | {c.b for c in contacts})], start=1):
    for tr in scene_traces(sc.scene, q, spheres=model if SHOW_SPHERES else None, highlight=hot):
        fig.add_trace(tr.update(showlegend=col == 1), row=1, col=col)
fig.update_scenes(aspectmode="data", camera=dict(eye=dict(x=0.1, y=-2.1, z=1.2)))
fig.update_layout(height=520, margin=dict(l=0, r=0, t=40, b=0))
fig.show()

# %% [markdown]
# ## From a task to a joint goal: inverse kinematics
#
# A dot is a point on the table; each arm needs a configuration that puts its pen tip there,
# pointing down. IK (damped least squares from several seeds) finds one per arm that reaches,
# and an *approach pose* right above it: the arm arrives there, goes straight down to the
# dot and back up. Touching the paper is allowed only on that short way down and up (a
# designed contact); everywhere else the pen keeps its clearance like any other part.

# %%
solver = TaskSolver(sc.scene, seed=0)
dot = sc.tasks[5]
for a, arm in enumerate(sc.scene.arms):
    goal = solver.solve(dot, a, 5)
    tip = arm.tcp_pose(goal.configurations[0])[:3, 3]
    print(f"{arm.name} reaches {dot.name} at {np.round(dot.point, 3)}: pen tip at {np.round(tip, 4)}")
goal = solver.solve(dot, 0, 5)
above = left.tcp_pose(goal.approaches[0])[:3, 3] - dot.point
print(f"approach pose: pen tip {above[2] * 1000:.0f} mm above the dot")
print("rest -> approach pose motion is free:",
      motion_free(checker, 0, rest[0], goal.approaches[0], resolution_rad=0.02))
