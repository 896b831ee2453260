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
# # 7. Hundreds of dots: keep the arms apart, and the plan is its estimate
#
# **What this shows.** At a hundred dots and more, local moves on a sequence get nowhere in
# minutes; a good start decides. The estimate (collisions ignored) is exact where the arms
# keep apart and blind where they meet, so the start that matters is one where they *keep
# apart*: every arm sweeps its own region of the table, all in the same direction. The same
# split swept towards each other plans far above its estimate; greedy is in between. The
# figure shows which arm does which dot and in which order; the table, estimate against plan.
#
# **Change and re-run:** `DOTS` (64, 128, 256), `WORD`, `WIDTH_M` (a narrower drawing
# crowds the arms).

# %%
import numpy as np
import pandas as pd
import plotly.graph_objects as go
import plotly.io as pio
import yaml

from core.io import authoring
from core.io.animation import ARM_COLOURS
from core.io.scenario import from_dict, resolve
from core.io.stipple import picture_dots, word_image
from core.search.baselines import greedy_sequence
from core.search.estimate import DurationTable, estimate
from core.search.sequence import Problem, evaluate
from core.search.sweep import crowding, merge_tours, sweep_starts, task_points

pio.renderers.default = "plotly_mimetype+notebook"
WORD, DOTS, WIDTH_M = "ROBOT", 96, 0.45

# %%
dots = picture_dots(word_image(WORD), DOTS, centre=(0.0, 0.35), width_m=WIDTH_M)
with open(resolve("grid-2")) as f:
    sc = from_dict(authoring.with_dots(yaml.safe_load(f), dots))
problem = Problem.build(sc, seed=0)
table = DurationTable.build(problem)
best = sweep_starts(problem, table, 1)[0]
print(f"{len(sc.tasks)} dots; best sweep: {best.name}: estimate {best.estimate_s:.2f} s, "
      f"crowding {best.crowding_s:.2f} s")

# %% [markdown]
# ## Who does which dot, in which order

# %%
points = task_points(problem)[:, 0]
fig = go.Figure()
for r, arm in enumerate(sc.scene.arms):
    order = [t for t, rr in best.sequence if rr == r]
    p = points[order]
    colour = f"#{ARM_COLOURS[r]:06x}"
    fig.add_trace(go.Scatter(x=p[:, 0], y=p[:, 1], mode="lines+markers", name=f"{arm.name}: {len(order)} dots",
                             line=dict(color=colour, width=1), marker=dict(size=6, color=colour)))
fig.update_layout(title="the sweep: each arm's dots joined in the order it draws them (left arm's base at x = -0.4 m, "
                        "right arm's at 0.4 m)", template="plotly_white",
                  xaxis_title="x [m]", yaxis_title="y [m]", yaxis_scaleanchor="x", height=420)
fig.show()

# %% [markdown]
# ## Estimate against plan
# The same split swept towards each other: take each arm's order and reverse the right
# arm's, so both arms end at their shared border at the same time.

# %%
tours = {r: [t for t, rr in best.sequence if rr == r] for r in range(2)}
right = int(np.mean(points[tours[0], 0]) < 0)  # the arm whose region is on the right
towards = merge_tours(table, {r: tours[r][::-1] if r == right else tours[r] for r in tours})
bases = np.array([a.base[:2, 3] for a in sc.scene.arms])
rows = []
for name, seq in (("sweep, same direction", best.sequence), ("same split, towards each other", towards),
                  ("greedy", greedy_sequence(problem))):
    ev = evaluate(problem, seq)
    rows.append({"start": name, "estimate [s]": round(estimate(table, seq), 2),
                 "crowding [s]": round(crowding(problem, table, seq, task_points(problem), bases), 2),
                 "planned [s]": round(ev.makespan, 2), "planning [s]": round(ev.seconds, 1)})
print(f"sweep planned at {rows[0]['planned [s]']:.2f} s against greedy's {rows[2]['planned [s]']:.2f} s")
pd.DataFrame(rows).set_index("start")
