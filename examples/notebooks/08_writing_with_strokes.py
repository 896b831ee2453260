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
# # 8. Writing with strokes: a word in a single-line font, shared by two pens
#
# **What this shows.** A stroke is a line the pen tip follows on the paper, pen down, from
# one end to the other. Text in a Hershey font is already made of such lines: one per pen
# movement. The word goes into a copy of the grid-2 scenario as strokes, `solve` decides
# which arm draws which stroke, in which order and in which direction, and verifies that
# every stroke is drawn whole with the tip within 1 mm of its line. Here we check that claim
# ourselves from the plan, then watch the ink being laid down.
#
# **Change and re-run:** `WORD`, `WIDTH_M`, `FONT` (`futural`, `scripts`, `timesr`, ...),
# `BUDGET_S`.

# %%
import html

import numpy as np
import yaml
from IPython.display import HTML, display

from app.views import table_view
from core import SolveSettings, solve
from core.io.animation import animation_html
from core.io.scenario import from_dict, resolve
from core.io.stroke_sources import text_strokes
from core.model.polyline import drawn_along

WORD, WIDTH_M, FONT, BUDGET_S, SEED = "HELLO", 0.4, "futural", 10, 0

# %% [markdown]
# ## The word becomes strokes on the table

# %%
lines = text_strokes(WORD, width_m=WIDTH_M, centre=(0.0, 0.3), font=FONT)
with open(resolve("grid-2")) as f:
    data = yaml.safe_load(f)
data.pop("tasks")
data["strokes"] = [ln.tolist() for ln in lines]
data["name"] = f"write-{WORD}"
sc = from_dict(data)
total = sum(t.length_m for t in sc.tasks)
print(f"'{WORD}' as {len(sc.tasks)} strokes, {total:.2f} m of line; at "
      f"{sc.tasks[0].draw_speed:g} m/s that is {total / sc.tasks[0].draw_speed:.1f} s of drawing")
table_view(sc, height=420).show()

# %% [markdown]
# ## Who draws what
# The lower bound cannot beat the drawing itself: half of it per arm at best.

# %%
result = solve(sc, SolveSettings(time_limit_s=BUDGET_S, seed=SEED, png=False))
def seconds(x):  # a baseline the budget had no room for is None
    return "skipped" if x is None else f"{x:.2f} s"


print(f"makespan {result.makespan:.2f} s (greedy {seconds(result.greedy_makespan)}, single arm "
      f"{seconds(result.single_arm_makespan)}, lower bound {result.lower_bound:.2f} s), verified: {result.report.ok}")
for rec in sorted(result.plan.tasks, key=lambda r: r.start_s):
    (_, t0), (_, t1) = rec.events
    print(f"  {rec.robot:5s} {rec.task:9s} pen down {t0:5.2f} s, up {t1:5.2f} s")

# %% [markdown]
# ## Checking the claim from the plan
# Between touch-down and lift, sample the pen tip every millisecond and measure how far it is
# from its line, and how much of the line it covered.

# %%
worst = 0.0
for task in sc.tasks:
    rec = next(r for r in result.plan.tasks if r.task == task.name)
    r = sc.scene.arm_index(rec.robot)
    (_, t0), (_, t1) = rec.events
    ts = np.arange(t0, t1, 0.001)
    tip = sc.scene.arms[r].tcp_pose(result.plan.configurations_at(ts)[r])[:, :3, 3]
    line, dist, along = drawn_along(tip, task.directions())
    worst = max(worst, float(dist.max()))
    assert along[-1] >= task.length_m - 1e-3, task.name
print(f"tip within {worst * 1000:.2f} mm of its line on every stroke, each drawn end to end")

# %% [markdown]
# ## Watch the ink
# Grey lines are the strokes asked for; black ink appears where a pen has drawn.

# %%
page = animation_html(result.plan, sc.tasks)
display(HTML(f'<div><iframe srcdoc="{html.escape(page)}" width="100%" height="480" style="border:0"></iframe></div>'))
