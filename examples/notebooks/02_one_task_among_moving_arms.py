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
# # 2. One task among moving arms: planning in space *and time*
#
# **What this shows.** The sequential planner adds one (task, arm) pair at a time; every arm
# planned before is a *moving* obstacle with a known trajectory. So the question is not only
# *where* the arm may go but *when*: the space-time planner may wait. Here the right arm
# hovers over the middle dot until `HOLD_UNTIL_S`; the left arm gets the same dot, waits
# until it is free, goes down to it from its approach pose and back up, and escapes to its
# rest pose. The plot shows the clearance between
# the two arms over time and how far the left arm has got: the flat stretch is the wait.
# Every motion is a jerk-limited move within the arm's limits, and an independent verifier
# checks the result.
#
# **Change and re-run:** `HOLD_UNTIL_S` (the wait grows with it), the dot `DOT` (a dot far
# from the right arm needs no wait at all), the seed.

# %%
import html

import numpy as np
import plotly.graph_objects as go
import plotly.io as pio
from IPython.display import HTML, display
from plotly.subplots import make_subplots

from core.collision.checker import CollisionChecker
from core.collision.model import CollisionModel
from core.io import scenario
from core.io.animation import animation_html
from core.model.plan import Plan
from core.model.timing import min_duration, rest_to_rest
from core.motion.static_paths import StaticPaths
from core.planning.ik import TaskSolver
from core.planning.task_planner import plan_task
from core.verify.verifier import verify

pio.renderers.default = "plotly_mimetype+notebook"
HOLD_UNTIL_S, DOT, SEED = 2.5, 5, 0

# %% [markdown]
# ## The obstacle: the right arm's trajectory, fixed
# Rest, to the dot's approach pose (1 cm above it) as quickly as its limits allow, hold,
# back to rest.

# %%
sc = scenario.load("grid-2")
scene = sc.scene
checker = CollisionChecker(scene)
solver = TaskSolver(scene, seed=SEED)
dot = sc.tasks[DOT]
right = scene.arms[1]
q_dot = solver.solve(dot, 1, DOT).approaches[0]
d = float(min_duration(q_dot - right.rest, right.limits))
busy = rest_to_rest(np.array([0.0, d, HOLD_UNTIL_S, HOLD_UNTIL_S + d]),
                    np.vstack([right.rest, q_dot, q_dot, right.rest]), right.limits)
plan = Plan.initial(scene).with_arm(1, busy)
print(f"right arm hovers over the dot from {d:.2f} s to {HOLD_UNTIL_S:.2f} s, back at rest at "
      f"{HOLD_UNTIL_S + d:.2f} s")

# %% [markdown]
# ## The left arm: one (task, robot) pair planned against that moving obstacle

# %%
out = plan_task(plan, checker, dot, solver.solve(dot, 0, DOT), 0, rng=np.random.default_rng(SEED),
                paths=StaticPaths(scene, seed=SEED))
touch = dict(out.record.events)["touch"]
print(f"left arm touches {dot.name} at {touch:.2f} s, back at rest at {out.plan.trajectories[0].end_time:.2f} s")
print(f"planning took {out.stats.seconds:.2f} s ({out.stats.direct} of {out.stats.motions} motions direct, "
      f"fallback: {out.stats.fallback})")
print(verify(out.plan, [dot]).summary())

# %% [markdown]
# ## The wait, visible
# Clearance: the smallest gap between the two arms' covering spheres (a lower bound on the
# true distance). Progress: how far the left arm's pen tip is from where it started, against
# the dot's distance. While the right arm hovers over the dot the left arm stands still.

# %%
model = CollisionModel.from_scene(scene)
t = np.linspace(0.0, out.plan.end_time, 400)
q = out.plan.configurations_at(t)  # per arm (T, n)
(ca, ra), (cb, rb) = (model.arm_spheres(r, scene.arms[r].fk(q[r])) for r in (0, 1))  # (T, S_r, 3), (S_r,)
gap = (np.linalg.norm(ca[:, :, None] - cb[:, None], axis=-1) - ra[:, None] - rb[None]).min(axis=(1, 2))
tip = scene.arms[0].tcp_pose(q[0])[:, :3, 3]
progress = np.linalg.norm(tip - tip[0], axis=1) / np.linalg.norm(dot.point - tip[0])

fig = make_subplots(specs=[[{"secondary_y": True}]])
fig.add_trace(go.Scatter(x=t, y=gap * 100, name="clearance between the arms [cm]"), secondary_y=False)
fig.add_trace(go.Scatter(x=t, y=progress, name="left pen tip: way to the dot", line=dict(dash="dot")),
              secondary_y=True)
fig.add_vrect(x0=d, x1=HOLD_UNTIL_S, fillcolor="#dd8452", opacity=0.12, line_width=0,
              annotation_text="right arm over the dot", annotation_position="top left")
fig.add_vline(x=touch, line=dict(color="#4c72b0", dash="dash"), annotation_text="left touches")
fig.update_yaxes(title_text="clearance [cm]", secondary_y=False)
fig.update_yaxes(title_text="way to the dot", secondary_y=True, range=[0, 1.5], tickvals=[0, 0.5, 1.0],
                 tickformat=".0%", showgrid=False)
fig.update_layout(xaxis_title="time [s]", template="plotly_white", height=380, margin=dict(t=30))
fig.show()
print(f"smallest clearance {gap.min() * 100:.1f} cm at t = {t[gap.argmin()]:.2f} s")

# %% [markdown]
# ## The plan in 3D
# The self-contained meshcat page `solve` also writes (`animation.html`), embedded: it works
# offline. Drag to turn, use the *Animations* menu to replay.

# %%
page = animation_html(out.plan, [dot])
display(HTML(f'<div><iframe srcdoc="{html.escape(page)}" width="100%" height="480" style="border:0"></iframe></div>'))
