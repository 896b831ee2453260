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
# # 6. From a picture to a drawing: stipple, plan, export the CSV a controller runs
#
# **What this shows.** The app's pipeline without the app. A word (or any image) becomes
# dots by weighted Voronoi stippling: more dots where the picture is dark, evenly spread.
# The dots go into a copy of the grid-2 scenario (a scenario is plain data), `solve` plans
# and verifies it, and `write` exports `trajectories.csv`: one row every 10 ms, what a
# joint position controller consumes. Differencing that file at its own rate gives the
# velocity, acceleration and jerk a real arm would see; the last plot holds them against the
# arm's limits (1.0 = the limit).
#
# **Change and re-run:** `WORD`, `DOTS` (the app handles hundreds), `BUDGET_S`, `RATE_HZ`
# (1000 is what a Panda's joint position interface takes).

# %%
import html
import os

import numpy as np
import pandas as pd
import plotly.graph_objects as go
import plotly.io as pio
import yaml
from IPython.display import HTML, display

from app.views import table_view
from core import SolveSettings, solve
from core.io import authoring
from core.io.animation import animation_html
from core.io.scenario import from_dict, resolve
from core.io.stipple import darkness, fit, stipple, word_image

pio.renderers.default = "plotly_mimetype+notebook"
WORD, DOTS, BUDGET_S, RATE_HZ, SEED = "HI", 14, 10, 100.0, 0
OUT = os.path.join("..", "out", f"word-{WORD}")  # examples/out/word-HI, next to these notebooks

# %% [markdown]
# ## The picture becomes dots on the table

# %%
picture = darkness(word_image(WORD))                   # (H, W) ink density in [0, 1]
unit = stipple(picture, DOTS, seed=SEED)               # dots in the unit square
height, width = picture.shape
dots = fit(unit, centre=(0.0, 0.35), width_m=0.3, aspect=width / height)  # metres on the table
with open(resolve("grid-2")) as f:
    data = yaml.safe_load(f)
data = authoring.with_dots(data, dots)
data["name"] = f"word-{WORD}"
sc = from_dict(data)
print(f"'{WORD}' as {len(sc.tasks)} dots, x {dots[:, 0].min():.2f}..{dots[:, 0].max():.2f} m, "
      f"y {dots[:, 1].min():.2f}..{dots[:, 1].max():.2f} m")
table_view(sc, height=420).show()

# %% [markdown]
# ## Planned, verified, written

# %%
result = solve(sc, SolveSettings(time_limit_s=BUDGET_S, seed=SEED, out_dir=OUT, rate_hz=RATE_HZ,
                                 csv_columns=("position", "velocity", "acceleration"), png=False))
files = result.files
def seconds(x):  # a baseline the budget had no room for is None
    return "skipped" if x is None else f"{x:.2f} s"


print(f"makespan {result.makespan:.2f} s (greedy {seconds(result.greedy_makespan)}, single arm "
      f"{seconds(result.single_arm_makespan)}, lower bound {result.lower_bound:.2f} s), verified: {result.report.ok}")
if result.notes:
    print("notes:", "; ".join(result.notes))
print("written:", ", ".join(sorted(os.path.basename(f) for f in files)))

# %% [markdown]
# ## The CSV as a controller sees it
# Positions differenced at the file's own rate, against each joint's limits.

# %%
csv = pd.read_csv(os.path.join(OUT, "trajectories.csv"))
print(f"trajectories.csv: {len(csv)} rows x {csv.shape[1]} columns; first columns: {', '.join(csv.columns[:4])}")
dt = 1.0 / RATE_HZ
fig = go.Figure()
worst = {}
for arm in sc.scene.arms:
    q = csv[[f"{arm.name}/{j}" for j in arm.model.joint_names]].to_numpy()
    v, a = np.diff(q, axis=0) / dt, np.diff(q, 2, axis=0) / dt**2
    j = np.diff(q, 3, axis=0) / dt**3
    for name, x, lim in (("velocity", v, arm.velocity_limits), ("acceleration", a, arm.acceleration_limits),
                         ("jerk", j, arm.jerk_limits)):
        ratio = np.abs(x) / lim  # (T', n)
        worst[arm.name, name] = float(ratio.max())
        fig.add_trace(go.Scatter(x=csv["time"].to_numpy()[: len(ratio)], y=ratio.max(axis=1),
                                 name=f"{arm.name}: {name}", mode="lines"))
fig.add_hline(y=1.0, line=dict(color="#d62728", dash="dash"), annotation_text="limit")
fig.update_layout(title="largest |joint value| / limit over the joints, from the CSV", xaxis_title="time [s]",
                  yaxis_title="fraction of the limit", template="plotly_white", height=400)
fig.show()
print("peak fraction of the limit:", {f"{k[0]} {k[1]}": round(w, 3) for k, w in worst.items()})
print("within 1.02x of every limit:", max(worst.values()) <= 1.02)

# %% [markdown]
# ## Watch it

# %%
page = animation_html(result.plan, sc.tasks)
display(HTML(f'<div><iframe srcdoc="{html.escape(page)}" width="100%" height="480" style="border:0"></iframe></div>'))
